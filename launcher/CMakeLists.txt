# bdrl_launcher: process supervision and the run plan (no LCM). bdrl_launch_run: a whole run over
# LCM (heartbeats, supervision, the render drain, the records check). bdrl-launch: the options
# around it.
add_library(bdrl_launcher supervisor.cc run_plan.cc cpu_placement.cc heartbeat_gate.cc)
target_include_directories(bdrl_launcher PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_launcher PUBLIC bdrl_common bdrl_config bdrl_render_options
                      PRIVATE bdrl_warnings)

add_library(bdrl_launch_run launch_run.cc)
# bdrl_logger (no LCM either): the final check of the run folder's records.
target_link_libraries(bdrl_launch_run PUBLIC bdrl_launcher bdrl_transport PRIVATE bdrl_logger
                      bdrl_warnings)

add_executable(bdrl-launch launch_main.cc)
target_link_libraries(bdrl-launch PRIVATE bdrl_launch_run CLI11::CLI11 bdrl_warnings)
