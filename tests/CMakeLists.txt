# Tests mirror the source tree: tests/<dir>/<name>_test.cc is one GoogleTest executable.
# <name>_netns_test.cc are multi-process LCM tests: they run inside their own network namespace
# with a loopback multicast route (tests/netns_run.sh), and report themselves skipped with the
# reason where namespaces are not permitted.
# Every binary uses the main of support/gtest_main.cc: exit 77 when a case skipped and none
# failed (SKIP_RETURN_CODE 77: CTest shows it skipped), 1 on any failure, with each skipped
# case's reason printed. Load rules (TIMEOUT, RESOURCE_LOCK) are set per test below
# (docs/usage.md "Tests").
set(BDRL_TEST_LIBS_common bdrl_common bdrl_transport)
if(TARGET bdrl_nn)
  list(APPEND BDRL_TEST_LIBS_common bdrl_nn)
endif()
set(BDRL_TEST_LIBS_lcmtypes bdrl_lcmtypes)
set(BDRL_TEST_LIBS_rl bdrl_rl)
set(BDRL_TEST_LIBS_sim_service bdrl_sim_env bdrl_sim_server bdrl_sim_endpoint bdrl_sim_client)
set(BDRL_TEST_LIBS_render_service bdrl_render bdrl_render_endpoint bdrl_render_replay bdrl_logger)
set(BDRL_TEST_LIBS_agent_service bdrl_agent bdrl_agent_envs bdrl_experiment
    nlohmann_json::nlohmann_json)
set(BDRL_TEST_LIBS_integration bdrl_sim_server bdrl_sim_client bdrl_agent_envs bdrl_uncertainty
    bdrl_launcher bdrl_logger nlohmann_json::nlohmann_json)
set(BDRL_TEST_LIBS_logger bdrl_dashboard bdrl_logger bdrl_transport)
set(BDRL_TEST_LIBS_review bdrl_review bdrl_render)
set(BDRL_TEST_LIBS_uncertainty_service bdrl_uncertainty bdrl_uncertainty_client
    bdrl_uncertainty_options bdrl_transport)

add_library(bdrl_test_support INTERFACE)
target_include_directories(bdrl_test_support INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}")

add_library(bdrl_gtest_main STATIC support/gtest_main.cc)
target_link_libraries(bdrl_gtest_main PUBLIC GTest::gtest PRIVATE bdrl_test_support bdrl_warnings)

# The shared main's exit codes, shown on a binary with a passing, a skipping and a failing case
# (run by support_gtest_main_test with filters; not a CTest test itself).
add_executable(support_gtest_main_probe support/gtest_main_probe.cc)
target_link_libraries(support_gtest_main_probe PRIVATE bdrl_gtest_main bdrl_warnings)

# The target the build's arithmetic is compiled for: the compiler's resolved target options
# (-march=native resolves to the CPU's instruction set), hashed with the compiler's version.
# Golden rows are exact for one such target, so tests/data/golden/ keeps them per signature.
set(target_flags "")
if(BDRL_NATIVE)
  set(target_flags -march=native)
endif()
execute_process(COMMAND ${CMAKE_CXX_COMPILER} ${target_flags} -Q --help=target
                OUTPUT_VARIABLE target_options ERROR_QUIET)
string(REGEX MATCH "-march=[ \t]+([A-Za-z0-9_.-]+)" march_line "${target_options}")
set(march "${CMAKE_MATCH_1}")
if(march STREQUAL "")
  set(march "unknown")
endif()
string(SHA1 target_hash "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${target_options}")
string(SUBSTRING "${target_hash}" 0 10 target_hash)
set(BDRL_TARGET_SIGNATURE "${march}-${target_hash}")
message(STATUS "Golden rows' target signature: ${BDRL_TARGET_SIGNATURE}")

foreach(area support common lcmtypes rl sim_service render_service agent_service
             uncertainty_service logger review integration)
  file(GLOB test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${area}/*_test.cc")
  foreach(src ${test_sources})
    get_filename_component(name "${src}" NAME_WE)
    set(target "${area}_${name}")
    add_executable(${target} "${src}")
    target_link_libraries(${target} PRIVATE ${BDRL_TEST_LIBS_${area}} bdrl_test_support
                          bdrl_gtest_main bdrl_warnings Threads::Threads)
    if(area STREQUAL "integration")
      add_dependencies(${target} bdrl-sim bdrl-demo-reach bdrl-agent bdrl-uncertainty bdrl-launch
                       bdrl-logger bdrl-render bdrl-dashboard)
    endif()
    if(area STREQUAL "uncertainty_service")
      add_dependencies(${target} bdrl-uncertainty)
    endif()
    if(area STREQUAL "logger")
      add_dependencies(${target} bdrl-logger bdrl-dashboard)
    endif()
    if(area STREQUAL "review")
      add_dependencies(${target} bdrl-review)
    endif()
    if(area STREQUAL "lcmtypes")
      add_dependencies(${target} bdrl_lcmtypes_jar)
    endif()
    target_compile_definitions(${target} PRIVATE
      BDRL_BINARY_DIR="${CMAKE_BINARY_DIR}" BDRL_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
      BDRL_TARGET_SIGNATURE="${BDRL_TARGET_SIGNATURE}")
    if(name MATCHES "_netns_test$")
      add_test(NAME ${target}
               COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/netns_run.sh" $<TARGET_FILE:${target}>)
      set_tests_properties(${target} PROPERTIES LABELS "netns;multiprocess")
    else()
      add_test(NAME ${target} COMMAND ${target})
      set_tests_properties(${target} PROPERTIES ENVIRONMENT "LCM_DEFAULT_URL=memq://")
    endif()
    set_tests_properties(${target} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
  endforeach()
endforeach()

# Two "hosts" (network namespaces joined by a veth pair): bdrl-sim on one, bdrl-agent on the
# other, LCM with ttl=1 (README "Sim workers on other machines"). Skipped (77) without root.
add_test(NAME integration_two_hosts_veth
         COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/integration/two_hosts_veth_test.sh"
                 "${CMAKE_BINARY_DIR}" "${CMAKE_SOURCE_DIR}")
set_tests_properties(integration_two_hosts_veth PROPERTIES TIMEOUT 700 SKIP_RETURN_CODE 77
                     LABELS "netns;multiprocess")
# scripts/reproduce.sh --slurm on a single-node Slurm cluster that the test starts itself
# (munge, slurmctld, slurmd in a temporary folder). Skipped (77) without Slurm, root or netns.
add_test(NAME integration_slurm_grid
         COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/netns_run.sh"
                 "${CMAKE_CURRENT_SOURCE_DIR}/integration/slurm_grid_test.sh"
                 "${CMAKE_BINARY_DIR}" "${CMAKE_SOURCE_DIR}")
set_tests_properties(integration_slurm_grid PROPERTIES SKIP_RETURN_CODE 77
                     LABELS "netns;multiprocess")
# The study report's arithmetic (episodes to a success level, the target verdicts).
add_test(NAME scripts_bayes_study_report_test
         COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/scripts/bayes_study_report_test.py")
# Table II's report: a Bayes run's two tests, the Bayes-against-plain verdicts and their count.
add_test(NAME scripts_reproduce_report_test
         COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/scripts/reproduce_report_test.py")
# The run archive a study is committed as: the report of the archive equals the runs' report.
add_test(NAME scripts_archive_runs_test
         COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/scripts/archive_runs_test.py")
# The repository stands alone: Markdown links and paths named in sources resolve inside it.
add_test(NAME repo_references_test
         COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/scripts/repo_references_test.py")
# Load rules. The learning tests train agents (or run whole launcher runs) for minutes: each
# takes the lock "learning", so no two of them overlap and each has at least one core (the
# short unit tests run beside it), and every deadline they set themselves holds on a loaded
# machine. TIMEOUT: above the longest deadline a binary sets itself plus its
# run time, so a hang is reported by the test's own assertion, not by CTest's kill.
set(BDRL_LEARNING_TESTS
    integration_agent_netns_test 1500       # a 900 s training deadline, then 120 + 60 + 30 + 120
    integration_bayes_netns_test 2400       # 900 s, then two lockstep runs of 600 s each
    integration_bayes_reach_test 900        # in-process training, no deadline of its own
    integration_golden_run_netns_test 900   # two runs of 240 s each
    integration_reproduce_netns_test 900    # a tiny reproduce.sh grid (no deadline of its own)
    integration_launcher_netns_test 1500    # 400 s (two runs), 240 + 4 x 120 s
    integration_records_netns_test 1500     # 300 s waits, four launcher runs
    integration_auth_netns_test 1200        # 400 + 300 s runs
    integration_sim_outage_netns_test 900   # three short launcher runs with sim outages
    integration_bayes_restart_netns_test 900  # one launcher run, the service killed and restarted
    integration_fault_matrix_netns_test 900   # four short launcher runs, one fault each
    integration_two_hosts_veth 900          # a 600 s agent run, then 60 s
    integration_slurm_grid 1200)            # two submissions of 600 + 300 s and a local run
while(BDRL_LEARNING_TESTS)
  list(POP_FRONT BDRL_LEARNING_TESTS name timeout)
  set_tests_properties(${name} PROPERTIES TIMEOUT ${timeout} RESOURCE_LOCK learning)
endwhile()

target_compile_definitions(support_gtest_main_test PRIVATE
  BDRL_GTEST_MAIN_PROBE="$<TARGET_FILE:support_gtest_main_probe>")
add_dependencies(support_gtest_main_test support_gtest_main_probe)

