#!/usr/bin/env bash
# Runs a multi-process test inside a new network namespace with only loopback and a multicast
# route (LCM's udpm provider does not start without one), so no packet leaves the machine and
# concurrent runs never meet.
# Where namespaces are not permitted, the test runs with BDRL_NETNS_UNAVAILABLE set to the
# reason and skips itself (GTEST_SKIP), so CTest reports it skipped, not passed.
set -u
if err=$(unshare -n true 2>&1); then
  exec unshare -n bash -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && \
    export LCM_DEFAULT_URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304" && exec "$@"' _ "$@"
fi
export BDRL_NETNS_UNAVAILABLE="unshare -n failed: ${err}"
exec "$@"
