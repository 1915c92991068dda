#!/usr/bin/env bash
# Builds BDRL and runs the whole test suite (unit, physics, multi-process in private network
# namespaces). Arguments go to ctest, e.g. scripts/test.sh -R sim_server.
# The multi-process tests need `unshare -n` (tests/netns_run.sh); without it every one of them
# skips and no end-to-end test runs, so this script fails up front unless
# BDRL_ALLOW_NO_NETNS=1 accepts a run without them. Skipped tests are listed with their reasons
# at the end (ctest exits 0 with skips).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
if ! err=$(unshare -n true 2>&1); then
  if [ "${BDRL_ALLOW_NO_NETNS:-0}" != 1 ]; then
    echo "test.sh: cannot create a network namespace (unshare -n: ${err})." >&2
    echo "test.sh: every multi-process test would skip and no end-to-end test would run." >&2
    echo "test.sh: run as root or with user namespaces enabled, or set BDRL_ALLOW_NO_NETNS=1" \
      "to run the rest anyway." >&2
    exit 2
  fi
  echo "test.sh: no network namespace (${err}); BDRL_ALLOW_NO_NETNS=1: the multi-process" \
    "tests will be skipped." >&2
fi
"$root/scripts/install-deps.sh" --tests
"$root/scripts/build.sh"
cd "$build"
status=0
ctest --output-on-failure -j "$(nproc)" --timeout 900 "$@" || status=$?
# The reason of every skip (gtest_main.cc's "[ SKIP WHY ]" lines, two_hosts_veth's own).
if [ -f Testing/Temporary/LastTest.log ]; then
  skips=$(grep -E '^\[ SKIP WHY \]|^\[  SKIPPED \] two hosts' Testing/Temporary/LastTest.log || true)
  if [ -n "$skips" ]; then
    echo "Skipped, and why:"
    echo "$skips"
  fi
fi
# The libFuzzer harnesses (clang, ASan + UBSan): the earlier findings, then a fixed-seed run of a
# fixed number of inputs each, so a verdict is the same on every run of one commit; then, in the
# same sanitized build, the unit and multi-process tests of the receiving paths (fuzz.sh --tests).
# BDRL_FUZZ_SECONDS=0 skips both (and ctest arguments, which select a part of the suite, do too).
if [ "${BDRL_FUZZ_SECONDS:-}" != 0 ] && [ $# -eq 0 ]; then
  "$root/scripts/fuzz.sh" --ci --tests || status=1
fi
exit "$status"
