# The env library (no LCM), the wire protocol's checks and the service logic (no LCM), the
# service's LCM endpoint, the LCM client, and thin executables.
add_library(bdrl_sim_env fetch_env.cc)
target_include_directories(bdrl_sim_env PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_sim_env PUBLIC mujoco::mujoco bdrl_goal_reward PRIVATE bdrl_warnings)
target_compile_definitions(bdrl_sim_env PRIVATE BDRL_MODEL_DIR="${BDRL_MODEL_DIR}")

add_library(bdrl_sim_protocol sim_protocol.cc)
target_include_directories(bdrl_sim_protocol PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_sim_protocol PUBLIC bdrl_lcmtypes PRIVATE bdrl_warnings)

add_library(bdrl_sim_server sim_server.cc)
target_link_libraries(bdrl_sim_server PUBLIC bdrl_sim_env bdrl_sim_protocol bdrl_lcmtypes
                      bdrl_common PRIVATE bdrl_warnings)

add_library(bdrl_sim_endpoint sim_endpoint.cc)
target_link_libraries(bdrl_sim_endpoint PUBLIC bdrl_sim_server bdrl_transport
                      PRIVATE bdrl_warnings)

add_library(bdrl_sim_client sim_client.cc)
target_link_libraries(bdrl_sim_client PUBLIC bdrl_sim_env bdrl_sim_protocol bdrl_transport
                      PRIVATE bdrl_warnings)

add_executable(bdrl-sim sim_main.cc)
target_link_libraries(bdrl-sim PRIVATE bdrl_sim_endpoint CLI11::CLI11 bdrl_warnings)

add_executable(bdrl-demo-reach demo_reach_main.cc)
target_link_libraries(bdrl-demo-reach PRIVATE bdrl_sim_client CLI11::CLI11 bdrl_warnings)
