#!/usr/bin/env bash
# Installs the dependencies (Debian packages) and builds BDRL into build/ (or $BDRL_BUILD_DIR).
# Extra CMake arguments: BDRL_CMAKE_ARGS="-DBDRL_SANITIZE=ON -DBDRL_NATIVE=OFF"; only some
# targets: BDRL_TARGETS="bdrl-agent bdrl-sim".
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
"$root/scripts/install-deps.sh"
# shellcheck disable=SC2086
mkdir -p "$build"
cmake -S "$root" -B "$build" ${BDRL_CMAKE_ARGS:-} > "$build/configure.log" 2>&1 || {
  cat "$build/configure.log"; exit 1; }
# shellcheck disable=SC2086
cmake --build "$build" -j "$(nproc)" ${BDRL_TARGETS:+--target $BDRL_TARGETS}
