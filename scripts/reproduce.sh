#!/usr/bin/env bash
# Reproduces the paper's experiments: {ddpg, td3, sac, ppo} x {plain, bayes} x the four Fetch
# tasks x seeds, each a whole run under bdrl-launch on its own LCM port (so parallel runs never
# meet), as many at once as there are cores; then 300 deterministic test episodes of the SAC runs
# (bdrl-agent --resume <run> --eval N) and the report: results/table2.md (Table II, ours beside
# the paper's), results/fig4_<task>_<algo>.png (return per episode, mean +- std over seeds) and
# results/fig5_success.png (SAC vs SAC+Bayes). Finished runs (summary.json) are skipped and a run
# stopped midway continues from its last checkpoint, so it resumes where it stopped. The report
# covers what finished; the exit status is 1 when a run or one of its tests did not.
#   scripts/reproduce.sh [--algos "ddpg td3 sac ppo"] [--variants "plain bayes"]
#     [--tasks "FetchReach FetchPush FetchPickAndPlace FetchSlide"] [--seeds "1 2 3"]
#     [--episodes 3000] [--eval-episodes 300] [--eval-algos sac] [--jobs N]
#     [--config configs/learning_ebp.yaml] [--out runs/reproduce] [--results results]
#     [--set key=value ...] [--no-build] [--report-only] [--archive docs/data/grid]
# --archive DIR copies what the report reads of every finished run into DIR (small enough to
# commit; scripts/archive_runs.py), so a grid outlives the machine that ran it.
# On a Slurm cluster: --slurm [--partition P] [--time-limit T] [--cpus-per-run N] [--wait]
# submits the unfinished runs as one job array (one bdrl-launch per array task, each on its own
# LCM port with ttl=0) and the report as a job that starts when the array has ended; --jobs N
# then caps how many array tasks run at once, and --wait waits for the report (README "The grid
# on a Slurm cluster").
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
algos="ddpg td3 sac ppo"; variants="plain bayes"; seeds="1 2 3"; episodes=3000
tasks="FetchReach FetchPush FetchPickAndPlace FetchSlide"; eval_episodes=300; eval_algos="sac"
jobs=$(nproc); config="$root/configs/learning_ebp.yaml"; out="$root/runs/reproduce"
results="$root/results"; extra=(); do_build=1; report_only=0; port=${BDRL_PORT_BASE:-7800}
slurm=0; partition=""; time_limit=""; cpus_per_run=2; wait_slurm=0; throttle=""
slurm_task=""; grid_file=""; archive=""
while [ $# -gt 0 ]; do
  case "$1" in
    --algos) algos="$2"; shift 2 ;;
    --variants) variants="$2"; shift 2 ;;
    --tasks) tasks="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --episodes) episodes="$2"; shift 2 ;;
    --eval-episodes) eval_episodes="$2"; shift 2 ;;
    --eval-algos) eval_algos="$2"; shift 2 ;;
    --jobs) jobs="$2"; throttle="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --results) results="$2"; shift 2 ;;
    --set) extra+=(--set "$2"); shift 2 ;;
    --no-build) do_build=0; shift ;;
    --report-only) report_only=1; shift ;;
    --archive) archive="$2"; shift 2 ;;
    --slurm) slurm=1; shift ;;
    --partition) partition="$2"; shift 2 ;;
    --time-limit) time_limit="$2"; shift 2 ;;
    --cpus-per-run) cpus_per_run="$2"; shift 2 ;;
    --wait) wait_slurm=1; shift ;;
    --slurm-task) slurm_task="$2"; shift 2 ;;  # internal: the array task's index in --grid-file
    --grid-file) grid_file="$2"; shift 2 ;;
    -h|--help) sed -n '2,21p' "$0"; exit 0 ;;
    *) echo "reproduce.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
if [ "$do_build" = 1 ]; then "$root/scripts/build.sh" > /dev/null; fi
need_multicast() {  # where runs start: LCM's udpm provider needs a route for its group
  if ! ip route get 239.255.76.67 > /dev/null 2>&1; then
    echo "reproduce.sh: LCM needs a multicast route on $(hostname): sudo ip route add 224.0.0.0/4 dev lo" >&2
    echo "  (or run it in a namespace: unshare -n sh -c 'ip link set lo up; ip route add 224.0.0.0/4 dev lo; $0 ...')" >&2
    exit 1
  fi
}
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
  local k
  for k in $(tests_of "$algo" "$4"); do
    eval_run "$name" "$k" || { echo "FAILED evaluation of $name: no run name (see $log)"; return 0; }
    test_once "$eval_name" "${eval_args[@]}"
  done
}

# A run's test evaluations: none unless its algorithm is in --eval-algos; 0, through the
# selector (plain runs: the policy), whatever the run's own bayes_eval; for a Bayes run also 1,
# its policy alone (the selector not asked). Both are reported.
tests_of() {  # algo variant
  case " $eval_algos " in *" $1 "*) ;; *) return 0 ;; esac
  if [ "$2" = bayes ]; then echo "0 1"; else echo 0; fi
}

eval_run() {  # run-name k -> eval_name and eval_args of the run's k-th test evaluation
  eval_args=(--resume "$out/$1" --eval "$eval_episodes" --set runs_dir="$out")
  local tag="eval$eval_episodes"
  if [ "$2" = 1 ]; then
    eval_args+=(--set bayes_eval=policy); tag+=policy
  else
    eval_args+=(--set bayes_eval=selector)
  fi
  eval_name=$("$launch" --print-run-name --run-tag "$tag" "${eval_args[@]}" 2> /dev/null)
}

tested() {  # eval-run-name: its evaluation.csv holds a result
  [ -s "$out/$1/evaluation.csv" ] && [ "$(wc -l < "$out/$1/evaluation.csv")" -ge 2 ]
}

finished() {  # run-name algo variant: trained, and every test evaluation of it done
  [ -f "$out/$1/summary.json" ] || return 1
  local k
  for k in $(tests_of "$2" "$3"); do
    eval_run "$1" "$k" && tested "$eval_name" || return 1
  done
}

test_once() {  # eval-run-name launch-args...: one test evaluation, unless it is there already
  local eval_name=$1; shift
  if ! tested "$eval_name"; then
    rm -rf "${out:?}/$eval_name"
    "$launch" --no-dashboard --no-render --lcm-url "$(url "$p")" --run-name "$eval_name" \
      --cpus "$cpus" --progress 60 "$@" >> "$log" 2>&1 ||
      echo "FAILED evaluation of $name (see $log)"
  fi
}

# One array task of a --slurm grid: the cell on line K+1 of the grid file, then its evaluations.
# Exits non-zero when the run or one of its tests did not finish, so Slurm records it as failed.
if [ -n "$slurm_task" ]; then
  need_multicast
  line=$(sed -n "$((slurm_task + 1))p" "$grid_file")
  read -r task algo v seed p <<< "$line"
  if [ -z "${p:-}" ]; then
    echo "reproduce.sh: --slurm-task $slurm_task: no such line in $grid_file" >&2; exit 2
  fi
  jobs=1
  name=$(run_name_of "$task" "$algo" "$v" "$seed")
  echo "reproduce.sh: array task $slurm_task on $(hostname): $name, LCM port $p"
  run_one "$name" "$task" "$algo" "$v" "$seed" "$p" ""
  if ! finished "$name" "$algo" "$v"; then
    echo "reproduce.sh: $name or its tests did not finish (see $out/$name.log)" >&2; exit 1
  fi
  exit 0
fi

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

# --slurm: the unfinished cells go to a job array, the report to a job that waits for it.
if [ "$slurm" = 1 ] && [ "$report_only" = 0 ]; then
  if ! command -v sbatch > /dev/null; then
    echo "reproduce.sh: --slurm needs Slurm's sbatch on PATH (Debian: slurm-client)" >&2; exit 2
  fi
  sdir="$out/slurm"
  mkdir -p "$sdir"
  stamp=$(date +%Y%m%d-%H%M%S)-$$
  grid_file="$sdir/grid-$stamp.txt"
  : > "$grid_file"
  pending=()
  for i in "${!grid[@]}"; do
    read -r _ algo v _ <<< "${grid[$i]}"
    if ! finished "${names[$i]}" "$algo" "$v"; then
      echo "${grid[$i]} $((port + i))" >> "$grid_file"
      pending+=("${names[$i]}")
    fi
  done
  # What every array task and the report share: the run settings, not the grid's axes.
  common=(--no-build --config "$config" --episodes "$episodes" --eval-episodes "$eval_episodes"
          --eval-algos "$eval_algos" --out "$out" --results "$results" "${extra[@]}")
  {
    echo '#!/usr/bin/env bash'
    printf 'exec %q --slurm-task "$SLURM_ARRAY_TASK_ID"' "$0"
    printf ' %q' --grid-file "$grid_file" "${common[@]}"
    echo
  } > "$sdir/grid-$stamp.sh"
  {
    echo '#!/usr/bin/env bash'
    printf 'exec %q' "$0"
    printf ' %q' --report-only "${common[@]}" ${archive:+--archive "$archive"}
    echo
  } > "$sdir/report-$stamp.sh"
  sb=(sbatch --parsable ${partition:+--partition="$partition"} ${time_limit:+--time="$time_limit"})
  array_id=""
  if [ ${#pending[@]} -gt 0 ]; then
    array_id=$("${sb[@]}" --job-name=bdrl-grid --array="0-$((${#pending[@]} - 1))${throttle:+%$throttle}" \
      --cpus-per-task="$cpus_per_run" --output="$sdir/%x-%A_%a.out" "$sdir/grid-$stamp.sh")
    array_id=${array_id%%;*}
  fi
  report_id=$("${sb[@]}" --job-name=bdrl-report ${array_id:+--dependency=afterany:$array_id} \
    --cpus-per-task=1 --output="$sdir/%x-%j.out" "$sdir/report-$stamp.sh")
  report_id=${report_id%%;*}
  echo "reproduce.sh: $total runs, ${#pending[@]} to run (grid $grid_file)"
  if [ -n "$array_id" ]; then echo "reproduce.sh: job array $array_id (bdrl-grid), logs in $sdir"; fi
  echo "reproduce.sh: report job $report_id (bdrl-report) writes $results/table2.md; squeue -j ${array_id:+$array_id,}$report_id"
  if [ "$wait_slurm" = 0 ]; then exit 0; fi
  skipped=$((total - ${#pending[@]}))
  last=0
  while [ -n "$(squeue -h -o %i -j "${array_id:+$array_id,}$report_id" 2> /dev/null)" ]; do
    sleep 5
    if [ $(( $(date +%s) - last )) -ge 30 ]; then progress; last=$(date +%s); fi
  done
  progress
  failed=0
  for n in "${names[@]}"; do
    if [ ! -f "$out/$n/summary.json" ]; then echo "FAILED $n (see $out/$n.log)"; failed=$((failed + 1)); fi
  done
  cat "$sdir/bdrl-report-$report_id.out" 2> /dev/null || true
  if [ "$failed" -gt 0 ] || [ ! -f "$results/table2.md" ]; then exit 1; fi
  exit 0
fi

if [ "$report_only" = 0 ]; then
  need_multicast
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
if [ -n "$archive" ]; then python3 "$root/scripts/archive_runs.py" --runs "$out" --into "$archive"; fi
report_rc=0
python3 "$root/scripts/reproduce_report.py" --runs "$out" --results "$results" \
  --eval-episodes "$eval_episodes" || report_rc=$?
# The report is drawn from what finished; a run or test that did not makes the exit status 1,
# as the Slurm path's does, so a script or a scheduler sees the failure.
if [ "$report_only" = 0 ]; then
  failed=0
  for i in "${!names[@]}"; do
    read -r _ algo variant _ <<< "${grid[$i]}"
    finished "${names[$i]}" "$algo" "$variant" || failed=$((failed + 1))
  done
  if [ "$failed" -gt 0 ]; then
    echo "reproduce.sh: $failed of $total runs or their tests did not finish (FAILED above);" \
      "the same command resumes them" >&2
    exit 1
  fi
fi
exit "$report_rc"
