# bdrl_uncertainty: the Bayesian network, the uncertainties, the selector and the service core,
# without LCM. bdrl_uncertainty_endpoint: its LCM side and threads. bdrl-uncertainty: the
# options around them.
add_library(bdrl_uncertainty bayesian_network.cc bayesian_trainer.cc hindsight_return_replay.cc
            in_process_selector.cc metropolis_hastings_selector.cc return_distribution.cc
            lockstep.cc reference_tracker.cc reply_cache.cc uncertainty_estimator.cc
            uncertainty_server.cc)
target_include_directories(bdrl_uncertainty PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_uncertainty PUBLIC bdrl_nn bdrl_agent bdrl_common bdrl_lcmtypes
                      PRIVATE bdrl_warnings)

add_library(bdrl_uncertainty_endpoint uncertainty_endpoint.cc)
target_link_libraries(bdrl_uncertainty_endpoint PUBLIC bdrl_uncertainty bdrl_transport
                      Threads::Threads PRIVATE bdrl_warnings)

add_executable(bdrl-uncertainty uncertainty_main.cc)
target_link_libraries(bdrl-uncertainty PRIVATE bdrl_uncertainty_endpoint CLI11::CLI11
                      bdrl_warnings)
