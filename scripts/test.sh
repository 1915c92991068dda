#!/usr/bin/env bash
# Builds BDRL and runs the whole test suite (unit, physics, multi-process in private network
# namespaces). Arguments go to ctest, e.g. scripts/test.sh -R sim_server.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
"$root/scripts/build.sh"
cd "$build"
ctest --output-on-failure -j "$(nproc)" --timeout 900 "$@"
# The libFuzzer harnesses (clang, ASan + UBSan), a bounded run each; BDRL_FUZZ_SECONDS=0 skips
# them (and ctest arguments, which select a part of the suite, do too).
fuzz_seconds="${BDRL_FUZZ_SECONDS:-15}"
if [ "$fuzz_seconds" != 0 ] && [ $# -eq 0 ]; then
  "$root/scripts/fuzz.sh" --seconds "$fuzz_seconds"
fi
