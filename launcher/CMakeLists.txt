# bdrl_launcher: process supervision and the run plan (no LCM). bdrl-launch: the thin shell that
# waits for heartbeats over LCM and supervises a whole run.
add_library(bdrl_launcher supervisor.cc run_plan.cc cpu_placement.cc)
target_include_directories(bdrl_launcher PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_launcher PUBLIC bdrl_common yaml-cpp PRIVATE bdrl_warnings)

add_executable(bdrl-launch launch_main.cc)
target_link_libraries(bdrl-launch PRIVATE bdrl_launcher bdrl_transport CLI11::CLI11 bdrl_warnings)
