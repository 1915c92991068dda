# bdrl_uncertainty: the Bayesian network, the uncertainties, the selector, the reply cache, the
# reference tracker and the service core, without LCM; it builds on the RL core (bdrl_rl) and no
# agent code. bdrl_uncertainty_protocol: the wire protocol (channels, request and reply
# conversion). bdrl_uncertainty_client: the LCM client the agent links, as bdrl_sim_client for
# bdrl-sim. bdrl_uncertainty_endpoint: the service's LCM side and threads. bdrl-uncertainty: the
# options around them.
add_library(bdrl_uncertainty bayesian_network.cc bayesian_trainer.cc hindsight_return_replay.cc
            metropolis_hastings_selector.cc policy_targets.cc return_distribution.cc lockstep.cc
            reference_tracker.cc reply_cache.cc uncertainty_estimator.cc uncertainty_server.cc)
target_include_directories(bdrl_uncertainty PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_uncertainty PUBLIC bdrl_rl bdrl_nn bdrl_common bdrl_lcmtypes
                      PRIVATE bdrl_warnings)

add_library(bdrl_uncertainty_protocol uncertainty_protocol.cc)
target_include_directories(bdrl_uncertainty_protocol PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_uncertainty_protocol PUBLIC bdrl_rl bdrl_lcmtypes PRIVATE bdrl_warnings)

add_library(bdrl_uncertainty_client uncertainty_client.cc)
target_link_libraries(bdrl_uncertainty_client PUBLIC bdrl_uncertainty_protocol bdrl_transport
                      PRIVATE bdrl_warnings)

add_library(bdrl_uncertainty_endpoint uncertainty_endpoint.cc)
target_link_libraries(bdrl_uncertainty_endpoint PUBLIC bdrl_uncertainty bdrl_uncertainty_protocol
                      bdrl_transport Threads::Threads PRIVATE bdrl_warnings)

# The uncertainty.* keys of a run's config.yaml, for bdrl-agent (which writes them) and
# bdrl-uncertainty --config (which reads them back with the run keys it follows). Header types
# only from bdrl_uncertainty, so the agent links no uncertainty core for them.
add_library(bdrl_uncertainty_options uncertainty_options.cc)
target_include_directories(bdrl_uncertainty_options PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_uncertainty_options PUBLIC bdrl_config bdrl_rl bdrl_nn bdrl_lcmtypes
                      PRIVATE bdrl_warnings)

# bdrl-uncertainty's flags and the --config file under them, apart from the options the agent
# links.
add_library(bdrl_uncertainty_flags uncertainty_flags.cc)
target_link_libraries(bdrl_uncertainty_flags PUBLIC bdrl_uncertainty_endpoint
                      bdrl_uncertainty_options CLI11::CLI11 PRIVATE bdrl_warnings)

add_executable(bdrl-uncertainty uncertainty_main.cc)
target_link_libraries(bdrl-uncertainty PRIVATE bdrl_uncertainty_flags CLI11::CLI11 bdrl_warnings)
