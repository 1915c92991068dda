#!/usr/bin/env bash
# Builds BDRL and runs the whole test suite (unit, physics, multi-process in private network
# namespaces). Arguments go to ctest, e.g. scripts/test.sh -R sim_server.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
"$root/scripts/build.sh"
cd "$build"
ctest --output-on-failure -j "$(nproc)" --timeout 900 "$@"
