# bdrl_uncertainty: the Bayesian network, the uncertainties, the selector and the service core,
# without LCM; it builds on the RL core (bdrl_rl) and no agent code. bdrl_uncertainty_protocol:
# the wire protocol (channels, request and reply conversion). bdrl_uncertainty_client: the LCM
# client the agent links, as bdrl_sim_client for bdrl-sim. bdrl-uncertainty: the thin LCM shell.
add_library(bdrl_uncertainty bayesian_network.cc bayesian_trainer.cc hindsight_return_replay.cc
            metropolis_hastings_selector.cc return_distribution.cc lockstep.cc
            uncertainty_estimator.cc uncertainty_server.cc)
target_include_directories(bdrl_uncertainty PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_uncertainty PUBLIC bdrl_rl bdrl_nn bdrl_common bdrl_lcmtypes
                      PRIVATE bdrl_warnings)

add_library(bdrl_uncertainty_protocol uncertainty_protocol.cc)
target_include_directories(bdrl_uncertainty_protocol PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_uncertainty_protocol PUBLIC bdrl_rl bdrl_lcmtypes PRIVATE bdrl_warnings)

add_library(bdrl_uncertainty_client uncertainty_client.cc)
target_link_libraries(bdrl_uncertainty_client PUBLIC bdrl_uncertainty_protocol bdrl_transport
                      PRIVATE bdrl_warnings)

add_executable(bdrl-uncertainty uncertainty_main.cc)
target_link_libraries(bdrl-uncertainty PRIVATE bdrl_uncertainty bdrl_uncertainty_protocol
                      bdrl_transport CLI11::CLI11 Threads::Threads bdrl_warnings)

# The uncertainty.* keys of a run's config.yaml, for bdrl-agent (which writes them) and
# bdrl-uncertainty --config (which reads them); headers only from bdrl_uncertainty.
add_library(bdrl_uncertainty_options uncertainty_options.cc)
target_link_libraries(bdrl_uncertainty_options PUBLIC bdrl_agent PRIVATE bdrl_warnings)
target_link_libraries(bdrl-uncertainty PRIVATE bdrl_uncertainty_options)
