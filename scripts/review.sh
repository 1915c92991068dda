#!/usr/bin/env bash
# Runs bdrl-review (docs/usage.md, "Videos"): a run's videos as a table, a contact sheet and a
# reel. Builds it first when it is missing or older than a file in review/ or render_service/.
#   scripts/review.sh runs/<run> [--sort failures] [--contact-sheet sheet.png] [--reel reel.mp4]
# Build folder: $BDRL_BUILD_DIR, else build/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
bin="$build/review/bdrl-review"
if [ ! -x "$bin" ] ||
   [ -n "$(find "$root/review" "$root/render_service" -newer "$bin" -print -quit)" ]; then
  if [ -f "$build/CMakeCache.txt" ]; then
    cmake --build "$build" --target bdrl-review -j "$(nproc)" > "$build/review-build.log" 2>&1 || {
      cat "$build/review-build.log" >&2; exit 1; }
  else
    BDRL_TARGETS=bdrl-review "$root/scripts/build.sh" >&2
  fi
fi
exec "$bin" "$@"
