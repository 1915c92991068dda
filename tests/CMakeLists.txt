# Tests mirror the source tree: tests/<dir>/<name>_test.cc is one GoogleTest executable.
# <name>_netns_test.cc are multi-process LCM tests: they run inside their own network namespace
# with a loopback multicast route (tests/netns_run.sh), and report themselves skipped with the
# reason where namespaces are not permitted.
set(BDRL_TEST_LIBS_common bdrl_common bdrl_transport)
if(TARGET bdrl_nn)
  list(APPEND BDRL_TEST_LIBS_common bdrl_nn)
endif()
set(BDRL_TEST_LIBS_lcmtypes bdrl_lcmtypes)
set(BDRL_TEST_LIBS_rl bdrl_rl)
set(BDRL_TEST_LIBS_sim_service bdrl_sim_env bdrl_sim_server bdrl_sim_endpoint bdrl_sim_client)
set(BDRL_TEST_LIBS_render_service bdrl_render bdrl_render_endpoint)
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

foreach(area common lcmtypes rl sim_service render_service agent_service uncertainty_service logger
             review integration)
  file(GLOB test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${area}/*_test.cc")
  foreach(src ${test_sources})
    get_filename_component(name "${src}" NAME_WE)
    set(target "${area}_${name}")
    add_executable(${target} "${src}")
    target_link_libraries(${target} PRIVATE ${BDRL_TEST_LIBS_${area}} bdrl_test_support
                          GTest::gtest GTest::gtest_main bdrl_warnings Threads::Threads)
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
      BDRL_BINARY_DIR="${CMAKE_BINARY_DIR}" BDRL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    if(name MATCHES "_netns_test$")
      add_test(NAME ${target}
               COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/netns_run.sh" $<TARGET_FILE:${target}>)
      set_tests_properties(${target} PROPERTIES TIMEOUT 600 LABELS "netns;multiprocess"
                           SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
    else()
      add_test(NAME ${target} COMMAND ${target})
      set_tests_properties(${target} PROPERTIES TIMEOUT 600 ENVIRONMENT "LCM_DEFAULT_URL=memq://")
    endif()
  endforeach()
endforeach()

# Two "hosts" (network namespaces joined by a veth pair): bdrl-sim on one, bdrl-agent on the
# other, LCM with ttl=1 (README "Sim workers on other machines"). Skipped (77) without root.
add_test(NAME integration_two_hosts_veth
         COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/integration/two_hosts_veth_test.sh"
                 "${CMAKE_BINARY_DIR}" "${CMAKE_SOURCE_DIR}")
set_tests_properties(integration_two_hosts_veth PROPERTIES TIMEOUT 700 SKIP_RETURN_CODE 77
                     LABELS "netns;multiprocess")
