# bdrl_agent: the algorithms (algorithms/), the trainer, the learners and the config on the RL
# core (bdrl_rl), without LCM or MuJoCo. bdrl_agent_envs: VectorEnv over FetchEnv and over
# bdrl-sim (LCM), with the clients of the other services (bdrl_sim_client,
# bdrl_uncertainty_client). bdrl_experiment: bdrl-experiment's diagnostics and demonstrations.
file(GLOB BDRL_AGENT_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc"
     "${CMAKE_CURRENT_SOURCE_DIR}/algorithms/*.cc")
list(FILTER BDRL_AGENT_SOURCES EXCLUDE
     REGEX ".*(_main|env_adapters|agent_run|experiment_diagnostics)\\.cc$")
add_library(bdrl_agent ${BDRL_AGENT_SOURCES})
target_include_directories(bdrl_agent PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_agent PUBLIC bdrl_rl bdrl_common bdrl_config bdrl_uncertainty_options
                      bdrl_render_options bdrl_nn
                      PRIVATE nlohmann_json::nlohmann_json bdrl_warnings)

add_library(bdrl_agent_envs env_adapters.cc)
target_link_libraries(bdrl_agent_envs PUBLIC bdrl_agent bdrl_sim_client bdrl_uncertainty_client
                      PRIVATE bdrl_warnings)

# bdrl_agent_run: one run of bdrl-agent over LCM (envs, trainer, heartbeat, checkpoints, summary).
add_library(bdrl_agent_run agent_run.cc)
target_link_libraries(bdrl_agent_run PUBLIC bdrl_agent_envs PRIVATE bdrl_warnings Threads::Threads)

add_library(bdrl_experiment experiment_diagnostics.cc)
target_link_libraries(bdrl_experiment PUBLIC bdrl_agent_envs PRIVATE bdrl_warnings)

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/agent_main.cc")
  add_executable(bdrl-agent agent_main.cc)
  # bdrl_uncertainty_options, bdrl_render_options: the uncertainty.* and render.* keys the agent
  # writes into the run's config.yaml.
  target_link_libraries(bdrl-agent PRIVATE bdrl_agent_run bdrl_uncertainty_options
                        bdrl_render_options CLI11::CLI11 bdrl_warnings)
endif()

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/experiment_main.cc")
  add_executable(bdrl-experiment experiment_main.cc)
  target_link_libraries(bdrl-experiment PRIVATE bdrl_experiment bdrl_uncertainty_options
                        CLI11::CLI11 bdrl_warnings)
endif()
