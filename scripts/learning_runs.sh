#!/usr/bin/env bash
# Learning runs of issue 3 (not in CI): SAC+HER and DDPG+HER on Push and PickAndPlace, 3000
# episodes each, for a list of seeds; then prints the table for docs/results.md. Finished runs
# (summary.json present) are skipped, so the runs can span several sittings. Each run gets its
# own LCM port, so parallel runs never see each other's traffic.
#   scripts/learning_runs.sh [--seeds "1 2"] [--episodes 3000] [--jobs 2]
#                            [--tasks "FetchPush FetchPickAndPlace"] [--algos "sac ddpg"]
#                            [--config configs/learning_her.yaml] [--set key=value ...]
#                            [--out runs/learning]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
seeds="1"; episodes=3000; jobs=$(nproc); tasks="FetchPush FetchPickAndPlace"; algos="sac ddpg"
out="$root/runs/learning"; extra=(); config="$root/configs/learning_her.yaml"
while [ $# -gt 0 ]; do
  case "$1" in
    --seeds) seeds="$2"; shift 2 ;;
    --episodes) episodes="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --tasks) tasks="$2"; shift 2 ;;
    --algos) algos="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --config) config="$2"; shift 2 ;;
    --set) extra+=(--set "$2"); shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
BDRL_TARGETS="bdrl-agent bdrl-sim" "$root/scripts/build.sh" > /dev/null
# shellcheck source=cpu_slots.sh
source "$root/scripts/cpu_slots.sh"
mkdir -p "$out"

run_one() {  # task algo seed port cpu (agent and sim share it)
  local task=$1 algo=$2 seed=$3 port=$4 cpu=$5 name="$1__$2_her__$3"
  local dir="$out/$name"
  [ -f "$dir/summary.json" ] && { echo "skip $name (finished)"; return 0; }
  mkdir -p "$dir"
  export LCM_DEFAULT_URL="udpm://239.255.76.67:$port?ttl=0&recv_buf_size=4194304"
  taskset -c "$cpu" "$build/sim_service/bdrl-sim" --task "$task" --envs 2 > "$dir/sim.log" 2>&1 &
  local sim=$!
  echo "start $name (port $port, CPU $cpu)"
  if taskset -c "$cpu" "$build/agent_service/bdrl-agent" --config "$config" \
      --task "$task" --algo "$algo" --seed "$seed" --episodes "$episodes" \
      --set runs_dir="$out" --set run_name="$name" "${extra[@]}" > "$dir/agent.log" 2>&1 &&
      [ -f "$dir/summary.json" ]; then
    echo "done  $name: $(cat "$dir/summary.json")"
  else
    echo "FAILED $name (see $dir/agent.log)"
  fi
  kill "$sim" 2> /dev/null; wait "$sim" 2> /dev/null || true
}

port=7700
for seed in $seeds; do
  for task in $tasks; do
    for algo in $algos; do
      slot_start "$jobs" run_one "$task" "$algo" "$seed" "$port"
      port=$((port + 1))
    done
  done
done
wait
# The table goes to stdout; paste it into docs/results.md beside the analysis there.
python3 "$root/scripts/learning_report.py" "$out"
