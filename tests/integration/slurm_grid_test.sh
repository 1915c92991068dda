#!/usr/bin/env bash
# scripts/reproduce.sh --slurm on a real single-node Slurm cluster, started by this test in a
# temporary folder: munged with its own key and socket, slurmctld and slurmd as root, with no
# cgroups (proctrack/linuxproc, task/none) and no accounting database. A tiny grid (SAC on
# FetchReach, plain and Bayes, 4 episodes each, 2 test episodes) goes in as one job array plus
# a report job that waits for it; every run must finish in its own array task on its own LCM
# port, results/table2.md must hold the row, and a second submission must find every run done
# and submit the report alone.
# Usage (inside a network namespace with a multicast route: tests/netns_run.sh):
#   slurm_grid_test.sh <build dir> <source dir>
# Exit 77 (CTest: skipped) with the reason where Slurm or munge is not installed, the test is not
# root, namespaces are not permitted, or the daemons cannot start.
set -u
build=${1:?build dir}
src=${2:?source dir}
work=$(mktemp -d /tmp/bdrl-slurm.XXXXXX)
chmod 0700 "$work"
pids=()

skip() {
  echo "[  SKIPPED ] slurm grid: $*"
  exit 77
}
logs() {
  for f in "$work"/log/*.log "$work"/runs/slurm/*.out "$work"/runs/*.log; do
    [ -f "$f" ] && { echo "--- $f"; tail -25 "$f"; }
  done
}
fail() {
  echo "FAILED: $*"
  logs
  exit 1
}
cleanup() {
  [ -n "${SLURM_CONF:-}" ] && scancel --full -u root > /dev/null 2>&1
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null; done
  for p in "${pids[@]}"; do wait "$p" 2> /dev/null; done
  rm -rf "$work"
}
trap cleanup EXIT

wait_for() {  # seconds command...: polls the command until it succeeds or the time is up
  local limit=$1 t0
  shift
  t0=$(date +%s)
  until "$@" > /dev/null 2>&1; do
    [ $(( $(date +%s) - t0 )) -lt "$limit" ] || return 1
    sleep 0.5
  done
}

[ -z "${BDRL_NETNS_UNAVAILABLE:-}" ] || skip "$BDRL_NETNS_UNAVAILABLE"
[ "$(id -u)" = 0 ] || skip "slurmd must run as root (uid $(id -u))"
for c in munged munge unmunge slurmctld slurmd sbatch squeue sinfo scancel; do
  command -v "$c" > /dev/null || skip "$c not installed (Debian: slurmctld slurmd slurm-client munge)"
done

mkdir -p "$work"/{munge,log,state,spool,etc}
chmod 0700 "$work/munge"
head -c 1024 /dev/urandom > "$work/munge/munge.key"
chmod 0400 "$work/munge/munge.key"
socket="$work/munge/munge.socket"
# --force: munged refuses to run as root without it.
munged --foreground --force --key-file="$work/munge/munge.key" --socket="$socket" \
  --pid-file="$work/munge/munged.pid" --seed-file="$work/munge/seed" \
  --log-file="$work/log/munged.log" > "$work/log/munged.out.log" 2>&1 &
pids+=($!)
wait_for 30 bash -c "munge -n -S '$socket' | unmunge -S '$socket'" ||
  skip "munged did not start: $(tail -3 "$work/log/munged.log" "$work/log/munged.out.log" 2> /dev/null)"

# EnableIPv6 makes Slurm resolve with AF_UNSPEC: with AF_INET and AI_ADDRCONFIG, getaddrinfo
# finds no address in a namespace whose only IPv4 address is loopback.
host=$(hostname -s)
cpus=$(nproc)
cat > "$work/etc/slurm.conf" << EOF
ClusterName=bdrltest
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=${socket}
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmdParameters=config_overrides
CommunicationParameters=EnableIPv6
NodeName=bdrlnode NodeHostname=${host} NodeAddr=127.0.0.1 CPUs=${cpus} State=UNKNOWN
PartitionName=bdrl Nodes=bdrlnode Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/etc/slurm.conf"
slurmctld -D -i -f "$SLURM_CONF" > "$work/log/slurmctld.out.log" 2>&1 &
pids+=($!)
slurmd -D -N bdrlnode -f "$SLURM_CONF" > "$work/log/slurmd.out.log" 2>&1 &
pids+=($!)
node_idle() { [ "$(sinfo -h -n bdrlnode -o %T 2> /dev/null)" = idle ]; }
wait_for 60 node_idle ||
  skip "Slurm did not start: $(tail -3 "$work/log/slurmctld.log" "$work/log/slurmd.log" 2> /dev/null)"

grid=(--algos sac --variants "plain bayes" --tasks FetchReach --seeds 1 --episodes 4
      --eval-episodes 2 --set eval_episodes=2 --set eval_every=0
      --out "$work/runs" --results "$work/results")
BDRL_BUILD_DIR="$build" BDRL_PORT_BASE=7951 timeout 600 "$src/scripts/reproduce.sh" --no-build \
  --slurm --partition bdrl --cpus-per-run 1 --time-limit 10 --wait "${grid[@]}" \
  > "$work/log/submit1.log" 2>&1 || fail "reproduce.sh --slurm: exit $? ($(tail -5 "$work/log/submit1.log"))"
cat "$work/log/submit1.log"
grep -q "2 runs, 2 to run" "$work/log/submit1.log" || fail "the first submission did not submit both runs"

table="$work/results/table2.md"
[ -f "$table" ] || fail "no $table"
grep -q "| FetchReach |" "$table" || fail "table2.md has no FetchReach row"
for run in FetchReach__sac__1 FetchReach__sac_bayes__1; do
  [ -f "$work/runs/$run/summary.json" ] || fail "$run has no summary.json"
  [ -f "$work/runs/${run}__eval2/evaluation.csv" ] || fail "$run was not tested"
done
[ -f "$work/runs/FetchReach__sac_bayes__1__eval2policy/evaluation.csv" ] ||
  fail "the Bayes run's policy alone was not tested"
# Each run in its own array task, on its own port, on this node.
outs=("$work"/runs/slurm/bdrl-grid-*_*.out)
[ "${#outs[@]}" = 2 ] || fail "expected 2 array task logs, found ${#outs[@]}"
ports=$(cat "${outs[@]}" | sed -n 's/.*LCM port \([0-9]*\).*/\1/p' | sort -u | wc -l)
[ "$ports" = 2 ] || fail "the array tasks did not use two LCM ports"
grep -l "array task" "${outs[@]}" | xargs grep -q "on ${host}" || fail "no array task ran on ${host}"

# The same run folders and results as a local run: the plain cell run by reproduce.sh without
# Slurm gives the same episodes (columns episode..grasped_start but the wall time).
BDRL_BUILD_DIR="$build" BDRL_PORT_BASE=7961 timeout 300 "$src/scripts/reproduce.sh" --no-build \
  --algos sac --variants plain --tasks FetchReach --seeds 1 --episodes 4 --eval-episodes 2 \
  --set eval_episodes=2 --set eval_every=0 --out "$work/local/runs" --results "$work/local/results" \
  > "$work/log/local.log" 2>&1 || fail "local reproduce.sh: exit $? ($(tail -5 "$work/log/local.log"))"
same() {  # episodes.csv from task to bayes_replaced_noise, without wall_time_s
  cut -d, -f3-13,15-23 "$1"
}
diff <(same "$work/runs/FetchReach__sac__1/episodes.csv") \
  <(same "$work/local/runs/FetchReach__sac__1/episodes.csv") > "$work/log/diff.log" ||
  fail "the Slurm run and the local run differ: $(head -5 "$work/log/diff.log")"
[ "$(wc -l < "$work/runs/FetchReach__sac__1/episodes.csv")" -ge 5 ] || fail "too few episodes"

# Resumable: everything is done, so only the report is submitted and nothing trains again.
before=$(stat -c %Y "$work/runs/FetchReach__sac__1/summary.json")
BDRL_BUILD_DIR="$build" BDRL_PORT_BASE=7951 timeout 300 "$src/scripts/reproduce.sh" --no-build \
  --slurm --partition bdrl --time-limit 10 --wait "${grid[@]}" \
  > "$work/log/submit2.log" 2>&1 || fail "second reproduce.sh --slurm: exit $?"
cat "$work/log/submit2.log"
grep -q "2 runs, 0 to run" "$work/log/submit2.log" || fail "the second submission ran runs again"
grep -q "job array" "$work/log/submit2.log" && fail "the second submission submitted an array"
[ "$(stat -c %Y "$work/runs/FetchReach__sac__1/summary.json")" = "$before" ] ||
  fail "a finished run was trained again"
echo "PASSED: the grid ran as a Slurm job array and its report as a dependent job"
