#!/usr/bin/env bash
# The main job. For now: bdrl-sim serving FetchReach plus a scripted client that solves it over
# LCM and prints its success rate. Arguments go to the client (e.g. --episodes 200).
# LCM traffic stays on this host (ttl=0). Without a multicast route, and as root, the run goes
# into a private network namespace with a loopback route instead.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
if [ -z "${BDRL_RUN_INSIDE:-}" ]; then
  "$root/scripts/build.sh"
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

"$build/sim_service/bdrl-sim" --task FetchReach --envs 4 &
sim_pid=$!
trap 'kill "$sim_pid" 2> /dev/null; wait "$sim_pid" 2> /dev/null || true' EXIT
"$build/sim_service/bdrl-demo-reach" --envs 4 --episodes 100 "$@"
