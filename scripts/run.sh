#!/usr/bin/env bash
# The main job: installs what it needs, builds, then trains SAC + HER with the Bayesian
# mechanism on FetchReach through bdrl-launch (logger, sim, uncertainty, render, agent, and the
# dashboard on a terminal), 200 episodes, a video every 10th episode batch and of every
# evaluation episode; ends with a summary (success rate, where the log, CSVs, videos and plot
# are). Arguments go to bdrl-launch and from there to bdrl-agent, e.g.
#   scripts/run.sh --episodes 300 --seed 2 --set sac.tau=0.02 --no-dashboard
#   scripts/run.sh --demo [--episodes 200]   # the scripted FetchReach controller over LCM
# LCM traffic stays on this host (ttl=0). Without a multicast route, and as root, the run goes
# into a private network namespace with a loopback route instead.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
if [ -z "${BDRL_RUN_INSIDE:-}" ]; then
  # Only the main job's programs, quietly: one line here, the whole output in build/build.log
  # (the packages first, in the open, since apt or sudo may ask something).
  "$root/scripts/install-deps.sh"
  mkdir -p "$build"
  echo "run.sh: building the main job's programs (log: $build/build.log)"
  main_targets="bdrl-launch bdrl-agent bdrl-sim bdrl-uncertainty bdrl-logger bdrl-render \
bdrl-dashboard bdrl-demo-reach"
  if ! BDRL_TARGETS="${BDRL_TARGETS:-$main_targets}" "$root/scripts/build.sh" \
      > "$build/build.log" 2>&1; then
    tail -30 "$build/build.log" >&2
    echo "run.sh: the build failed; the whole log is $build/build.log" >&2
    exit 1
  fi
  if ! ip route get 239.255.76.67 > /dev/null 2>&1; then
    if [ "$(id -u)" -eq 0 ]; then
      echo "run.sh: no multicast route; running in a private network namespace"
      exec unshare -n bash -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && \
        BDRL_RUN_INSIDE=1 exec "$0" "$@"' "$0" "$@"
    fi
    echo "run.sh: LCM needs a multicast route: sudo ip route add 224.0.0.0/4 dev lo" >&2
    exit 1
  fi
fi
export LCM_DEFAULT_URL="${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304}"

if [ "${1:-}" = "--demo" ]; then
  shift
  "$build/sim_service/bdrl-sim" --task FetchReach --envs 4 &
  sim_pid=$!
  trap 'kill "$sim_pid" 2> /dev/null; wait "$sim_pid" 2> /dev/null || true' EXIT
  "$build/sim_service/bdrl-demo-reach" --envs 4 --episodes 100 "$@"
  exit 0
fi

cd "$root"
out=$(mktemp)
trap 'rm -f "$out"' EXIT
# Defaults, each only where the arguments do not give it (bdrl-agent takes a shortcut once).
# Two videos of each evaluation, not all ten: the renderer keeps up with training, so the run
# ends a few seconds after the agent (docs/performance.md, "The end of the main job").
defaults=(--set record_every=10 --set record_eval=true --set record_eval_episodes=2)
for opt in --config --bayes --episodes; do
  case " $* " in *" $opt "*) ;; *)
    case $opt in
      --config) defaults+=(--config configs/sac_her_reach.yaml) ;;
      --bayes) defaults+=(--bayes on) ;;
      --episodes) defaults+=(--episodes 200) ;;
    esac ;;
  esac
done
rc=0
"$build/launcher/bdrl-launch" --run-dir-file "$out" "${defaults[@]}" "$@" || rc=$?
run_dir=$(cat "$out")
[ -n "$run_dir" ] || exit "${rc:-1}"
echo
echo "== run $(basename "$run_dir")"
if [ -f "$run_dir/summary.json" ]; then
  python3 - "$run_dir/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"episodes {s['episodes']}, env steps {s['env_steps']}, {s['wall_s'] / 60:.1f} min")
print(f"success rate: {100 * s['eval_success']:.0f} % over {s['eval_episodes']} deterministic "
      f"episodes; last 100 training episodes {100 * s['success_last100']:.0f} %")
print(f"mean return: last 100 {s['mean_return_last100']:.2f}, all {s['mean_return_all']:.2f}")
PY
else
  echo "not finished (no summary.json); resume: build/agent_service/bdrl-agent --resume $run_dir"
fi
if [ -s "$run_dir/episodes.csv" ] && command -v gnuplot > /dev/null; then
  mkdir -p "$run_dir/plots"
  gnuplot -e "csv='$run_dir/episodes.csv'; out='$run_dir/plots/return.png'" \
    "$root/scripts/plot_run.gp" && echo "plot:    $run_dir/plots/return.png"
fi
echo "log:     $run_dir/log.lcmlog.00  (lcm-logplayer, or build/logger/bdrl-dashboard --log)"
echo "CSVs:    $run_dir/{episodes,training,evaluation,uncertainty}.csv"
echo "videos:  $run_dir/videos/ ($(find "$run_dir/videos" -maxdepth 1 -name "*.mp4" 2> /dev/null | wc -l) MP4 files, listed in videos/index.csv)"
echo "config:  $run_dir/config.yaml, checkpoint $run_dir/checkpoint.bnn, services' logs $run_dir/logs/"
exit "$rc"
