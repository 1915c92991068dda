#!/usr/bin/env bash
# Reproduces the paper's experiments: {ddpg, td3, sac, ppo} x {plain, bayes} x the four Fetch
# tasks x seeds, each a whole run under bdrl-launch on its own LCM port (so parallel runs never
# meet), as many at once as there are cores; then 300 deterministic test episodes of the SAC runs
# (bdrl-agent --resume <run> --eval N) and the report: results/table2.md (Table II, ours beside
# the paper's), results/fig4_<task>_<algo>.png (return per episode, mean +- std over seeds) and
# results/fig5_success.png (SAC vs SAC+Bayes). Finished runs (summary.json) are skipped and a run
# stopped midway continues from its last checkpoint, so it resumes where it stopped.
#   scripts/reproduce.sh [--algos "ddpg td3 sac ppo"] [--variants "plain bayes"]
#     [--tasks "FetchReach FetchPush FetchPickAndPlace FetchSlide"] [--seeds "1 2 3"]
#     [--episodes 3000] [--eval-episodes 300] [--eval-algos sac] [--jobs N]
#     [--config configs/learning_ebp.yaml] [--out runs/reproduce] [--results results]
#     [--set key=value ...] [--no-build] [--report-only]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
algos="ddpg td3 sac ppo"; variants="plain bayes"; seeds="1 2 3"; episodes=3000
tasks="FetchReach FetchPush FetchPickAndPlace FetchSlide"; eval_episodes=300; eval_algos="sac"
jobs=$(nproc); config="$root/configs/learning_ebp.yaml"; out="$root/runs/reproduce"
results="$root/results"; extra=(); do_build=1; report_only=0; port=${BDRL_PORT_BASE:-7800}
while [ $# -gt 0 ]; do
  case "$1" in
    --algos) algos="$2"; shift 2 ;;
    --variants) variants="$2"; shift 2 ;;
    --tasks) tasks="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --episodes) episodes="$2"; shift 2 ;;
    --eval-episodes) eval_episodes="$2"; shift 2 ;;
    --eval-algos) eval_algos="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --results) results="$2"; shift 2 ;;
    --set) extra+=(--set "$2"); shift 2 ;;
    --no-build) do_build=0; shift ;;
    --report-only) report_only=1; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "reproduce.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
if [ "$do_build" = 1 ]; then "$root/scripts/build.sh" > /dev/null; fi
if ! ip route get 239.255.76.67 > /dev/null 2>&1; then
  echo "reproduce.sh: LCM needs a multicast route: sudo ip route add 224.0.0.0/4 dev lo" >&2
  echo "  (or run it in a namespace: unshare -n sh -c 'ip link set lo up; ip route add 224.0.0.0/4 dev lo; $0 ...')" >&2
  exit 1
fi
mkdir -p "$out" "$results"
# shellcheck source=cpu_slots.sh
source "$root/scripts/cpu_slots.sh"
launch="$build/launcher/bdrl-launch"

url() { echo "udpm://239.255.76.67:$1?ttl=0&recv_buf_size=4194304"; }

cell_args() {  # task algo variant seed -> cell: the run's settings, as bdrl-launch takes them
  local bayes=off
  if [ "$3" = bayes ]; then bayes=on; fi
  cell=(--config "$config" --task "$1" --algo "$2" --bayes "$bayes" --seed "$4"
        --episodes "$episodes" --set runs_dir="$out" --set record_every=0 --set record_eval=false
        "${extra[@]}")
}

# Run names come from bdrl-launch, the one run-name format; without the time tag, so a second
# call finds the finished runs.
run_name_of() {  # task algo variant seed
  cell_args "$@"
  "$launch" --print-run-name --run-tag "" "${cell[@]}"
}

run_one() {  # name task algo variant seed port cpu (the run's agent and sim)
  local name=$1 algo=$3 p=$6 cpu=$7
  # One run at a time: bdrl-launch's own placement (--cpus auto); several: one CPU each.
  local cpus=auto
  if [ "$jobs" -gt 1 ]; then cpus=$cpu; fi
  cell_args "$2" "$3" "$4" "$5"
  local dir="$out/$name" log="$out/$name.log"
  if [ ! -f "$dir/summary.json" ]; then
    local start=("${cell[@]}")
    # A run stopped midway continues from its last checkpoint (bdrl-launch --resume).
    if [ -f "$dir/checkpoint.bnn" ] && [ -f "$dir/config.yaml" ]; then
      start=(--resume "$dir")
      echo "resuming $name from its checkpoint" >> "$log"
    else
      rm -rf "$dir"
    fi
    "$launch" --no-dashboard --no-render --lcm-url "$(url "$p")" --run-name "$name" \
      --cpus "$cpus" --progress 60 "${start[@]}" >> "$log" 2>&1 || {
        echo "FAILED $name (see $log)"; return 0; }
  fi
  case " $eval_algos " in *" $algo "*) ;; *) return 0 ;; esac
  local eval_args=(--resume "$dir" --eval "$eval_episodes" --set runs_dir="$out") eval_name
  eval_name=$("$launch" --print-run-name --run-tag "eval$eval_episodes" "${eval_args[@]}") || {
    echo "FAILED evaluation of $name: no run name (see $log)"; return 0; }
  test_once "$eval_name" "${eval_args[@]}"
  # A Bayes run is also tested by its policy alone (the selector not asked): both are reported.
  if [ "$4" = bayes ]; then
    eval_args+=(--set bayes_eval=policy)
    eval_name=$("$launch" --print-run-name --run-tag "eval${eval_episodes}policy" "${eval_args[@]}") || {
      echo "FAILED evaluation of $name: no run name (see $log)"; return 0; }
    test_once "$eval_name" "${eval_args[@]}"
  fi
}

test_once() {  # eval-run-name launch-args...: one test evaluation, unless it is there already
  local eval_name=$1; shift
  if [ ! -s "$out/$eval_name/evaluation.csv" ] || [ "$(wc -l < "$out/$eval_name/evaluation.csv")" -lt 2 ]; then
    rm -rf "${out:?}/$eval_name"
    "$launch" --no-dashboard --no-render --lcm-url "$(url "$p")" --run-name "$eval_name" \
      --cpus "$cpus" --progress 60 "$@" >> "$log" 2>&1 ||
      echo "FAILED evaluation of $name (see $log)"
  fi
}

grid=()
names=()
for seed in $seeds; do for task in $tasks; do for algo in $algos; do for v in $variants; do
  grid+=("$task $algo $v $seed")
  if [ "$report_only" = 0 ]; then
    name=$(run_name_of "$task" "$algo" "$v" "$seed") || {
      echo "reproduce.sh: bdrl-launch rejected the settings of $task $algo $v $seed" >&2; exit 2; }
    names+=("$name")
  fi
done; done; done; done
total=${#grid[@]}
started=$(date +%s)

progress() {  # prints done/total, the running runs' latest episode, an estimate of the time left
  local done=0 line="" i n dir eps running=0
  for i in "${!grid[@]}"; do
    n="${names[$i]}"
    dir="$out/$n"
    if [ -f "$dir/summary.json" ]; then done=$((done + 1))
    elif [ -f "$dir/episodes.csv" ]; then
      eps=$(awk -F, 'NR > 1 && $9 == 0 { e = $7 } END { print e + 1 }' "$dir/episodes.csv")
      line+=" $n:${eps}/$episodes"
      running=$((running + eps))
    fi
  done
  # Time left from the episodes trained since start (finished runs of this sitting and the
  # running runs' episodes) against the episodes still to train; evaluations not counted.
  local el=$(( $(date +%s) - started )) eta="?"
  local trained=$(( (done - skipped) * episodes + running ))
  local remaining=$(( (total - skipped) * episodes - trained ))
  if [ "$trained" -gt 0 ] && [ "$el" -gt 0 ]; then eta="$(( el * remaining / trained / 60 )) min"; fi
  echo "[$(date +%H:%M:%S)] $done of $total runs done, ETA $eta;${line:- starting}"
}

if [ "$report_only" = 0 ]; then
  skipped=0
  for n in "${names[@]}"; do
    if [ -f "$out/$n/summary.json" ]; then skipped=$((skipped + 1)); fi
  done
  echo "reproduce.sh: $total runs ($skipped finished already), $episodes episodes each, $jobs at once; logs in $out/<run>.log"
  last=0
  for i in "${!grid[@]}"; do
    while [ -z "$(slot_free "$jobs")" ]; do
      sleep 2
      if [ $(( $(date +%s) - last )) -ge 30 ]; then progress; last=$(date +%s); fi
    done
    # shellcheck disable=SC2086
    slot_start "$jobs" run_one "${names[$i]}" ${grid[$i]} "$port"
    port=$((port + 1))
  done
  while [ "$(jobs -rp | wc -l)" -gt 0 ]; do
    sleep 2
    if [ $(( $(date +%s) - last )) -ge 30 ]; then progress; last=$(date +%s); fi
  done
  wait
  progress
fi
python3 "$root/scripts/reproduce_report.py" --runs "$out" --results "$results" \
  --eval-episodes "$eval_episodes"
