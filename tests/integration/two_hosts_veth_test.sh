#!/usr/bin/env bash
# Two "hosts" on one machine: two network namespaces joined by a veth pair, each with a
# multicast route over the link. bdrl-sim runs on host A and bdrl-agent on host B, on one LCM
# URL with ttl=1, so their packets cross the link as they would between two machines on one
# LAN segment; a short SAC+HER FetchReach run must train across it. The same pair with ttl=0
# must not see each other (ttl=0 keeps packets on the sending host), which is why sim workers
# on other machines need ttl=1. Nothing leaves this machine: the veth pair is internal.
# Usage: two_hosts_veth_test.sh <build dir> <source dir>. Exit 77 (CTest: skipped) with the
# reason where namespaces or veth links are not permitted.
set -u
build=${1:?build dir}
src=${2:?source dir}
tag=$$
a="bdrl_a_$tag" b="bdrl_b_$tag" va="bva$tag" vb="bvb$tag"
work=$(mktemp -d)
sim_pid=""

skip() {
  echo "[  SKIPPED ] two hosts over veth: $*"
  exit 77
}
fail() {
  echo "FAILED: $*"
  for f in "$work"/*.log; do
    [ -f "$f" ] && { echo "--- $f"; tail -20 "$f"; }
  done
  exit 1
}
cleanup() {
  [ -n "$sim_pid" ] && kill "$sim_pid" 2> /dev/null && wait "$sim_pid" 2> /dev/null
  ip netns del "$a" 2> /dev/null
  ip netns del "$b" 2> /dev/null
  rm -rf "$work"
}
trap cleanup EXIT

[ "$(id -u)" = 0 ] || skip "needs root for ip netns (uid $(id -u))"
err=$(ip netns add "$a" 2>&1) || skip "ip netns add failed: $err"
ip netns add "$b" || fail "ip netns add $b"
err=$(ip link add "$va" type veth peer name "$vb" 2>&1) || skip "veth not permitted: $err"
ip link set "$va" netns "$a" && ip link set "$vb" netns "$b" || fail "moving the veth ends"
ip -n "$a" addr add 10.213.0.1/24 dev "$va" && ip -n "$b" addr add 10.213.0.2/24 dev "$vb" ||
  fail "addresses"
for pair in "$a $va" "$b $vb"; do
  set -- $pair
  ip -n "$1" link set lo up && ip -n "$1" link set "$2" up &&
    ip -n "$1" route add 224.0.0.0/4 dev "$2" || fail "link or multicast route in $1"
done

# Host A: the sim worker, announced with ttl=1.
url1="udpm://239.255.76.67:7667?ttl=1&recv_buf_size=4194304"
ip netns exec "$a" env LCM_DEFAULT_URL="$url1" "$build/sim_service/bdrl-sim" \
  --task FetchReach --envs 2 > "$work/sim.log" 2>&1 &
sim_pid=$!

# Host B: the agent. 100 episodes over the link, then 10 deterministic ones.
ip netns exec "$b" env LCM_DEFAULT_URL="$url1" timeout 600 "$build/agent_service/bdrl-agent" \
  --config "$src/configs/sac_her_reach.yaml" --episodes 100 --set eval_episodes=10 \
  --set runs_dir="$work/runs" --set run_name=veth > "$work/agent.log" 2>&1
rc=$?
[ "$rc" = 0 ] || fail "agent on host B exited $rc"
summary="$work/runs/veth/summary.json"
[ -f "$summary" ] || fail "no $summary"
grep -q '"episodes": 100,' "$summary" || fail "summary does not count 100 episodes: $(cat "$summary")"
grep -q '"env_steps": 5000,' "$summary" || fail "summary does not count 5000 env steps"
success=$(sed -n 's/.*"eval_success": \([0-9.e-]*\).*/\1/p' "$summary")
awk -v s="$success" 'BEGIN { exit !(s >= 0.5) }' ||
  fail "deterministic success $success after 100 episodes across the link (want >= 0.5)"
echo "trained across the veth link: $(cat "$summary")"

# The same with ttl=0: the sim's packets stay on host A, so the agent finds no sim.
kill "$sim_pid" && wait "$sim_pid" 2> /dev/null
url0="udpm://239.255.76.67:7668?ttl=0&recv_buf_size=4194304"
ip netns exec "$a" env LCM_DEFAULT_URL="$url0" "$build/sim_service/bdrl-sim" \
  --task FetchReach --envs 2 > "$work/sim0.log" 2>&1 &
sim_pid=$!
ip netns exec "$b" env LCM_DEFAULT_URL="$url0" timeout 60 "$build/agent_service/bdrl-agent" \
  --config "$src/configs/sac_her_reach.yaml" --episodes 2 --set runs_dir="$work/runs" \
  --set run_name=ttl0 > "$work/agent0.log" 2>&1
rc=$?
[ "$rc" = 1 ] || fail "with ttl=0 the agent should find no sim (exit 1), got $rc"
grep -q "no bdrl-sim heartbeat" "$work/agent0.log" || fail "agent with ttl=0 did not say why"
echo "with ttl=0 the hosts do not see each other, as expected"
echo "[  PASSED  ] two hosts over veth"
