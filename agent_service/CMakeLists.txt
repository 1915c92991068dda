# bdrl_agent: the learning core without LCM or MuJoCo (replay, HER, normalisers, algorithms/,
# trainer, config). bdrl_agent_envs: VectorEnv over FetchEnv and over bdrl-sim (LCM).
file(GLOB BDRL_AGENT_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc"
     "${CMAKE_CURRENT_SOURCE_DIR}/algorithms/*.cc")
list(FILTER BDRL_AGENT_SOURCES EXCLUDE REGEX ".*(_main|env_adapters|bayes_client)\\.cc$")
add_library(bdrl_agent ${BDRL_AGENT_SOURCES})
target_include_directories(bdrl_agent PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_agent PUBLIC bdrl_common bdrl_nn yaml-cpp PRIVATE bdrl_warnings)

add_library(bdrl_agent_envs env_adapters.cc bayes_client.cc)
target_link_libraries(bdrl_agent_envs PUBLIC bdrl_agent bdrl_sim_client PRIVATE bdrl_warnings)

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/agent_main.cc")
  add_executable(bdrl-agent agent_main.cc)
  target_link_libraries(bdrl-agent PRIVATE bdrl_agent_envs CLI11::CLI11 bdrl_warnings
                        Threads::Threads)
endif()

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/experiment_main.cc")
  add_executable(bdrl-experiment experiment_main.cc)
  target_link_libraries(bdrl-experiment PRIVATE bdrl_agent_envs CLI11::CLI11 bdrl_warnings)
endif()
