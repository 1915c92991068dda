# bdrl_common: plain helpers with no LCM (clock, counters, heartbeat model, signals, logging).
# bdrl_transport: the one LCM wrapper; the only code that includes lcm.h.
add_library(bdrl_common clock.cc counters.cc cpu_list.cc heartbeat.cc signals.cc)
target_include_directories(bdrl_common PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_common PUBLIC bdrl_lcmtypes spdlog::spdlog PRIVATE bdrl_warnings)

add_library(bdrl_transport lcm_bus.cc lcm_log.cc)
target_link_libraries(bdrl_transport PUBLIC bdrl_common bdrl_lcmtypes PRIVATE bdrl::lcm bdrl_warnings)

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/nn/CMakeLists.txt")
  add_subdirectory(nn)
endif()
