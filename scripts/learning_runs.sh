#!/usr/bin/env bash
# Learning runs (not in CI): SAC+HER and DDPG+HER on Push and PickAndPlace, 3000 episodes each,
# for a list of seeds, as a grid of scripts/reproduce.sh (every run under bdrl-launch, plain
# variant, no test evaluations); then prints the table for docs/results.md. Finished runs
# (summary.json present) are skipped, so the runs can span several sittings.
#   scripts/learning_runs.sh [--seeds "1 2"] [--episodes 3000] [--jobs 2]
#                            [--tasks "FetchPush FetchPickAndPlace"] [--algos "sac ddpg"]
#                            [--config configs/learning_her.yaml] [--set key=value ...]
#                            [--out runs/learning]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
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
# A failed run (reproduce.sh exits 1) still gets the table of the others, then the status.
rc=0
"$root/scripts/reproduce.sh" --algos "$algos" --variants plain --tasks "$tasks" --seeds "$seeds" \
  --episodes "$episodes" --jobs "$jobs" --config "$config" --out "$out" --eval-algos "" \
  --results "$out/results" "${extra[@]}" >&2 || rc=$?
# The table goes to stdout; paste it into docs/results.md beside the analysis there.
python3 "$root/scripts/learning_report.py" "$out"
exit "$rc"
