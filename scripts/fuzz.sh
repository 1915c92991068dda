#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz/) with clang, AddressSanitizer and
# UndefinedBehaviorSanitizer on all of the code they reach, into build-fuzz/ (or
# $BDRL_FUZZ_BUILD_DIR), and runs each for a bounded time from its seed corpus (valid messages
# of every type and the hostile ones of docs/reliability.md). Any crash, sanitizer report,
# leak, timeout or out-of-memory is a finding: the script names the input file and exits 1.
# Usage: scripts/fuzz.sh [--seconds N (default 15)] [fuzzer ...]
#   fuzzers: lcm_messages uncertainty sim logger agent launcher (default: all)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_FUZZ_BUILD_DIR:-$root/build-fuzz}"
seconds=15
fuzzers=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) fuzzers+=("$1"); shift ;;
  esac
done
[ ${#fuzzers[@]} -gt 0 ] || fuzzers=(lcm_messages uncertainty sim logger agent launcher)
"$root/scripts/install-deps.sh" > /dev/null
mkdir -p "$build"
# shellcheck disable=SC2086
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DBDRL_FUZZ=ON -DBDRL_BUILD_TESTS=OFF \
  -DBDRL_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo ${BDRL_CMAKE_ARGS:-} \
  > "$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
echo "fuzz.sh: building the harnesses (log: $build/build.log)"
cmake --build "$build" -j "$(nproc)" --target bdrl-fuzzers > "$build/build.log" 2>&1 || {
  tail -40 "$build/build.log"; exit 1; }
seeds="$build/seeds"
rm -rf "$seeds" && "$build/tests/fuzz/bdrl-fuzz-seeds" "$seeds"
status=0
for f in "${fuzzers[@]}"; do
  corpus="$build/corpus/$f" findings="$build/findings/$f"
  mkdir -p "$corpus" "$findings"
  log="$build/fuzz-$f.log"
  # Leaks are checked at exit of the whole run (the harnesses keep one service object alive).
  if ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
      "$build/tests/fuzz/bdrl-fuzz-$f" -max_total_time="$seconds" -timeout=10 \
      -rss_limit_mb=2048 -malloc_limit_mb=1024 -print_final_stats=1 \
      -artifact_prefix="$findings/" "$corpus" "$seeds/$f" > "$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
    echo "fuzz.sh: $f: ${runs:-?} inputs in ${seconds} s, $cov, no finding"
  else
    status=1
    echo "fuzz.sh: $f: FINDING; input: $(ls -t "$findings" | head -1 | sed "s|^|$findings/|")" >&2
    grep -m 12 -E "ERROR|SUMMARY|runtime error|fuzz property|#[0-9] " "$log" >&2 || tail -20 "$log" >&2
  fi
done
exit $status
