# libFuzzer harnesses, one per receiving service, over the message validators and the handlers
# behind them (BDRL_FUZZ=ON, clang: every target is built with ASan + UBSan and the fuzzer's
# coverage instrumentation). scripts/fuzz.sh builds and runs them for a bounded time.
set(BDRL_FUZZ_LIBS_lcm_messages bdrl_lcmtypes)
set(BDRL_FUZZ_LIBS_uncertainty bdrl_uncertainty)
set(BDRL_FUZZ_LIBS_sim bdrl_sim_server bdrl_sim_endpoint bdrl_transport)
set(BDRL_FUZZ_LIBS_logger bdrl_logger bdrl_dashboard)
set(BDRL_FUZZ_LIBS_agent bdrl_uncertainty_protocol bdrl_sim_protocol)
set(BDRL_FUZZ_LIBS_launcher bdrl_launcher)
set(BDRL_FUZZERS lcm_messages uncertainty sim logger agent launcher)
foreach(fuzzer ${BDRL_FUZZERS})
  add_executable(bdrl-fuzz-${fuzzer} ${fuzzer}_fuzz.cc)
  target_include_directories(bdrl-fuzz-${fuzzer} PRIVATE "${CMAKE_SOURCE_DIR}/tests")
  target_link_libraries(bdrl-fuzz-${fuzzer} PRIVATE ${BDRL_FUZZ_LIBS_${fuzzer}} bdrl_lcmtypes
                        bdrl_warnings)
  target_link_options(bdrl-fuzz-${fuzzer} PRIVATE -fsanitize=fuzzer)
endforeach()
add_executable(bdrl-fuzz-seeds write_seeds.cc)
target_include_directories(bdrl-fuzz-seeds PRIVATE "${CMAKE_SOURCE_DIR}/tests")
target_link_libraries(bdrl-fuzz-seeds PRIVATE bdrl_lcmtypes bdrl_warnings)
add_custom_target(bdrl-fuzzers DEPENDS bdrl-fuzz-seeds)
foreach(fuzzer ${BDRL_FUZZERS})
  add_dependencies(bdrl-fuzzers bdrl-fuzz-${fuzzer})
endforeach()
