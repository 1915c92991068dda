#!/usr/bin/env bash
# Builds and runs a benchmark program inside a private network namespace (its LCM cases need
# multicast on loopback). Usage: scripts/bench.sh sim [google-benchmark flags].
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
area="${1:?usage: scripts/bench.sh <sim|nn|...> [flags]}"
shift
"$root/scripts/build.sh" > /dev/null
exec "$root/tests/netns_run.sh" "$build/bench/bdrl-bench-$area" "$@"
