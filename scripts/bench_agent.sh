#!/usr/bin/env bash
# Agent throughput benchmark (not in CI): env steps/s of bdrl-agent while training, same task,
# seed and budget, in two settings; prints both and the ratio. Runs in a private network
# namespace when root.
#   --compare bayes: Bayesian mechanism off vs on (target: on / off >= 0.7)
#   --compare video: no recording vs a video of every 10th episode with bdrl-render running
#                    (target: with / without >= 0.95)
#   --compare lockstep: Bayes on, the asynchronous service vs the lockstep one (the default)
#   scripts/bench_agent.sh [--compare bayes|video] [--task FetchReach] [--episodes 60] [--algo sac]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
task=FetchReach; episodes=60; algo=sac; compare=bayes
while [ $# -gt 0 ]; do
  case "$1" in
    --task) task="$2"; shift 2 ;;
    --episodes) episodes="$2"; shift 2 ;;
    --algo) algo="$2"; shift 2 ;;
    --compare) compare="$2"; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
if [ -z "${BDRL_BENCH_INSIDE:-}" ] && [ "$(id -u)" -eq 0 ]; then
  "$root/scripts/build.sh" > /dev/null
  exec unshare -n bash -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && \
    BDRL_BENCH_INSIDE=1 exec "$0" "$@"' "$0" --task "$task" --episodes "$episodes" --algo "$algo" --compare "$compare"
fi
out=$(mktemp -d)
trap 'kill $(jobs -p) 2> /dev/null || true; rm -rf "$out"' EXIT
"$build/sim_service/bdrl-sim" --task "$task" --envs 2 > "$out/sim.log" 2>&1 &
service=""
if [ "$compare" = bayes ]; then
  "$build/uncertainty_service/bdrl-uncertainty" --task "$task" --lockstep > "$out/bayes.log" 2>&1 &
  modes="off on"; label="Bayes"
  args() { echo "--bayes $1"; }
elif [ "$compare" = lockstep ]; then
  modes="off on"; label="lockstep"
  args() { [ "$1" = on ] && echo "--bayes on --set bayes_lockstep=true" ||
    echo "--bayes on --set bayes_lockstep=false"; }
else
  "$build/render_service/bdrl-render" --out-dir "$out/videos" > "$out/render.log" 2>&1 &
  modes="off on"; label="video every 10th episode"
  args() { [ "$1" = on ] && echo "--set record_every=5" || echo "--set record_every=0"; }
fi
for mode in $modes; do
  if [ "$compare" = lockstep ]; then  # a fresh service per mode, started in that mode
    if [ -n "$service" ]; then kill "$service"; wait "$service" 2> /dev/null || true; fi
    flag=""; if [ "$mode" = on ]; then flag=--lockstep; fi
    "$build/uncertainty_service/bdrl-uncertainty" --task "$task" $flag > "$out/bayes_$mode.log" 2>&1 &
    service=$!
  fi
  # shellcheck disable=SC2046
  "$build/agent_service/bdrl-agent" --config "$root/configs/sac_her_reach.yaml" --task "$task" \
    --algo "$algo" --episodes "$episodes" $(args "$mode") --set runs_dir="$out" \
    --set run_name="run_$mode" --set eval_episodes=2 > "$out/agent_$mode.log" 2>&1
done
rate() { python3 -c "import json;print(json.load(open('$out/run_$1/summary.json'))['env_steps_per_s'])"; }
off=$(rate off); on=$(rate on)
python3 -c "print(f'$task $algo, $episodes episodes, 2 envs: $label off {float($off):.1f} env steps/s, on {float($on):.1f} env steps/s, ratio {float($on)/float($off):.2f}')"
