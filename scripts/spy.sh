#!/usr/bin/env bash
# Starts lcm-spy with the project's types (build/bdrl_lcmtypes.jar) on the run's LCM URL.
# Debian's /usr/bin/lcm-spy does not start on Java 17 (-Xincgc) and leaves jchart2d off the
# classpath, so this runs the Java class itself; lcm-spy finds the types through CLASSPATH.
#   scripts/spy.sh [--lcm-url URL] [--check] [other lcm-spy arguments]
#   --check   no window: verify the jars and that lcm-spy's class discovery finds the types
# URL: --lcm-url, else $LCM_DEFAULT_URL, else the project default (ttl=0, 4 MB receive buffer).
# Build folder: $BDRL_BUILD_DIR, else build/. The jar is built when it is missing.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_BUILD_DIR:-$root/build}"
jar="$build/bdrl_lcmtypes.jar"
lcm_jar=/usr/share/java/lcm.jar
chart_jar=/usr/share/java/jchart2d.jar
url="${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304}"
check=0
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --lcm-url) url="$2"; shift 2 ;;
    --lcm-url=*) url="${1#--lcm-url=}"; shift ;;
    --check) check=1; shift ;;
    *) args+=("$1"); shift ;;
  esac
done

for need in "$lcm_jar:liblcm-java" "$chart_jar:libjchart2d-java"; do
  if [ ! -f "${need%%:*}" ]; then
    echo "spy.sh: ${need%%:*} is missing: sudo apt-get install -y ${need##*:}" >&2
    exit 1
  fi
done
if [ ! -f "$jar" ]; then
  if [ ! -f "$build/CMakeCache.txt" ]; then
    echo "spy.sh: no $jar and no build in $build: run scripts/build.sh first" >&2
    exit 1
  fi
  cmake --build "$build" --target bdrl_lcmtypes_jar
fi
export CLASSPATH="$jar"  # lcm-spy's ClassDiscoverer reads CLASSPATH as well as -cp
export LCM_DEFAULT_URL="$url"

if [ "$check" -eq 1 ]; then
  found=$(java -Djava.awt.headless=true -cp "$lcm_jar:$chart_jar" lcm.util.ClassDiscoverer \
    2> /dev/null | grep -c ' class bdrl\.' || true)
  echo "spy.sh: lcm-spy finds $found bdrl types in $jar; URL $url"
  [ "$found" -gt 0 ]
  exit
fi
if [ -z "${DISPLAY:-}" ]; then
  echo "spy.sh: no DISPLAY; lcm-spy is a GUI (use ssh -X, or xvfb-run for a smoke test)" >&2
fi
exec java -Djava.net.preferIPv4Stack=true -Xmx512m -ea -cp "$lcm_jar:$chart_jar" \
  lcm.spy.Spy --lcm-url="$url" "${args[@]}"
