# Google Benchmark programs bdrl-bench-<area>; items_per_second is the rate.
# Results and the machine are recorded in docs/performance.md.
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench_sim.cc")
  add_executable(bdrl-bench-sim bench_sim.cc)
  target_link_libraries(bdrl-bench-sim PRIVATE bdrl_sim_client benchmark::benchmark bdrl_warnings
                        Threads::Threads)
  add_dependencies(bdrl-bench-sim bdrl-sim)
  target_compile_definitions(bdrl-bench-sim PRIVATE BDRL_BINARY_DIR="${CMAKE_BINARY_DIR}")
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench_nn.cc" AND TARGET bdrl_nn)
  add_executable(bdrl-bench-nn bench_nn.cc)
  target_link_libraries(bdrl-bench-nn PRIVATE bdrl_nn benchmark::benchmark bdrl_warnings)
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench_render.cc" AND TARGET bdrl_render)
  add_executable(bdrl-bench-render bench_render.cc)
  target_link_libraries(bdrl-bench-render PRIVATE bdrl_render benchmark::benchmark bdrl_warnings)
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench_uncertainty.cc" AND TARGET bdrl-uncertainty)
  add_executable(bdrl-bench-uncertainty bench_uncertainty.cc)
  target_link_libraries(bdrl-bench-uncertainty PRIVATE bdrl_uncertainty bdrl_transport benchmark::benchmark
                        bdrl_warnings)
  add_dependencies(bdrl-bench-uncertainty bdrl-uncertainty)
  target_compile_definitions(bdrl-bench-uncertainty PRIVATE BDRL_BINARY_DIR="${CMAKE_BINARY_DIR}")
endif()
