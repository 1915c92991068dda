#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz/) with clang, AddressSanitizer and
# UndefinedBehaviorSanitizer on all of the code they reach, into build-fuzz/ (or
# $BDRL_FUZZ_BUILD_DIR), and runs each for a bounded time from its seed corpus (valid messages
# of every type and the hostile ones of docs/reliability.md). Any crash, sanitizer report,
# leak, timeout or out-of-memory is a finding: the script names the input file and exits 1.
# With --tests it also builds, in the same ASan + UBSan build, the libraries' unit tests and the
# single-service multi-process tests (the list below says which are left out and why) and runs
# them with ctest.
# With --ci the run is reproducible: libFuzzer's seed is fixed and each harness executes a fixed
# number of inputs (about 10 s each on an idle 2-core machine), so the same commit gives the same
# verdict every time; without it each harness runs for --seconds from a random seed, which is for
# searching, not for a gate. Every input under tests/fuzz/regressions/<harness>/ (earlier
# findings) is run first, in both modes.
# Usage: scripts/fuzz.sh [--ci | --seconds N (default 15)] [--tests] [fuzzer ...]
#   fuzzers: lcm_messages uncertainty sim logger agent launcher (default: all)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BDRL_FUZZ_BUILD_DIR:-$root/build-fuzz}"
seconds=15
ci=0
tests=0
fuzzers=()
# --tests: every unit test of the libraries and the multi-process tests of single services, but
# not the allocation counters (they replace operator new, which ASan owns, and skip under it),
# the renderers and the dashboard on a terminal (Mesa and ncurses keep allocations that
# LeakSanitizer reports), the tests that train networks to a statistical target (minutes under
# ASan, thresholds set for the gcc build; the layers and optimisers they use are tested in
# common_nn_*) and lcm-spy's (Java).
sanitized_tests=(support_gtest_main_test common_lcm_bus_test common_lcm_fragment_netns_test
  common_message_tag_test common_nn_layers_test common_nn_loss_test common_nn_mlp_test
  common_nn_optim_test common_nn_serialize_test common_nn_tanh_gaussian_test
  common_run_identity_test common_work_queue_test lcmtypes_gen_lcm_layouts_test
  lcmtypes_lcm_validate_test lcmtypes_lcmtypes_test rl_goal_reward_test rl_replay_buffer_test
  rl_task_dims_test sim_service_fetch_env_physics_test sim_service_fetch_env_scripted_physics_test
  sim_service_fetch_env_test sim_service_sim_batch_test sim_service_sim_protocol_test
  sim_service_sim_server_test agent_service_bayes_resync_test agent_service_bayes_routing_test
  agent_service_dense_reward_env_test agent_service_episode_messages_test
  agent_service_experiment_diagnostics_test agent_service_learner_test
  agent_service_point_mass_env_test agent_service_record_outbox_test agent_service_run_schema_test
  agent_service_run_summary_test agent_service_td3_test agent_service_trainer_test
  uncertainty_service_bayes_client_test uncertainty_service_hindsight_return_replay_test
  uncertainty_service_lockstep_test uncertainty_service_metropolis_hastings_selector_test
  uncertainty_service_policy_targets_test uncertainty_service_reference_tracker_test
  uncertainty_service_regained_episodes_test uncertainty_service_reply_cache_test
  uncertainty_service_uncertainty_netns_test uncertainty_service_uncertainty_options_test
  uncertainty_service_uncertainty_server_test logger_dashboard_model_test
  logger_dashboard_source_test logger_event_log_test logger_log_recorder_test
  logger_logger_netns_test logger_record_ledger_test)
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --tests) tests=1; shift ;;
    --ci) ci=1; shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) fuzzers+=("$1"); shift ;;
  esac
done
[ ${#fuzzers[@]} -gt 0 ] || fuzzers=(lcm_messages uncertainty sim logger agent launcher)
"$root/scripts/install-deps.sh" > /dev/null
mkdir -p "$build"
# shellcheck disable=SC2086
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DBDRL_FUZZ=ON -DBDRL_BUILD_TESTS="$tests" \
  -DBDRL_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo ${BDRL_CMAKE_ARGS:-} \
  > "$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
echo "fuzz.sh: building the harnesses (log: $build/build.log)"
targets=(bdrl-fuzzers)
[ "$tests" = 0 ] || targets+=("${sanitized_tests[@]}")
cmake --build "$build" -j "$(nproc)" --target "${targets[@]}" > "$build/build.log" 2>&1 || {
  tail -40 "$build/build.log"; exit 1; }
seeds="$build/seeds"
rm -rf "$seeds" && "$build/tests/fuzz/bdrl-fuzz-seeds" "$seeds"
status=0
[ "$seconds" != 0 ] || fuzzers=()
# Inputs per harness in --ci mode, from the executions per second of each on an idle machine.
declare -A ci_runs=([lcm_messages]=2000000 [uncertainty]=100000 [sim]=600000 [logger]=300000
  [agent]=1500000 [launcher]=3000000)
for f in "${fuzzers[@]}"; do
  corpus="$build/corpus/$f" findings="$build/findings/$f"
  regressions="$root/tests/fuzz/regressions/$f"
  mkdir -p "$corpus" "$findings"
  log="$build/fuzz-$f.log"
  if [ "$ci" = 1 ]; then
    rm -rf "$corpus" && mkdir -p "$corpus"  # the same start every time
    budget=(-seed=1 -runs="${ci_runs[$f]}")
  else
    budget=(-max_total_time="$seconds")
  fi
  inputs=("$corpus" "$seeds/$f")
  [ ! -d "$regressions" ] || inputs+=("$regressions")
  # Leaks are checked at exit of the whole run (the harnesses keep one service object alive).
  start=$SECONDS
  if ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
      "$build/tests/fuzz/bdrl-fuzz-$f" "${budget[@]}" -timeout=10 \
      -rss_limit_mb=2048 -malloc_limit_mb=1024 -print_final_stats=1 \
      -artifact_prefix="$findings/" "${inputs[@]}" > "$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
    echo "fuzz.sh: $f: ${runs:-?} inputs in $((SECONDS - start)) s, $cov, no finding"
  else
    status=1
    echo "fuzz.sh: $f: FINDING; input: $(ls -t "$findings" | head -1 | sed "s|^|$findings/|")" >&2
    echo "fuzz.sh: after fixing it, add the input to tests/fuzz/regressions/$f/" >&2
    grep -m 12 -E "ERROR|SUMMARY|runtime error|fuzz property|#[0-9] " "$log" >&2 || tail -20 "$log" >&2
  fi
done
if [ "$tests" = 1 ]; then
  regex="^($(IFS='|'; echo "${sanitized_tests[*]}"))\$"
  echo "fuzz.sh: ${#sanitized_tests[@]} test binaries under ASan + UBSan"
  (cd "$build" && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    ctest --output-on-failure -j "$(nproc)" --timeout 900 -R "$regex") || status=1
fi
exit $status
