// bdrl-uncertainty: the Bayesian network service (BAYES_REQUEST -> BAYES_UNCERTAINTY, trains
// from AGENT_EPISODE_DATA, BAYES_TRAIN statistics, HEARTBEAT at 1 Hz). A thin shell: parses the
// options (uncertainty_flags.h), then runs an UncertaintyServer behind its UncertaintyEndpoint
// (the threads, the asynchronous and lockstep modes).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include "common/log_streams.h"
#include "common/signals.h"
#include "uncertainty_service/uncertainty_endpoint.h"
#include "uncertainty_service/uncertainty_flags.h"
#include "uncertainty_service/uncertainty_server.h"

int main(int argc, char** argv) {
  bdrl::SplitLogStreams();
  CLI::App app{"bdrl-uncertainty: MC-dropout Bayesian network and action selector over LCM"};
  bdrl::uncertainty::UncertaintyCommandLine cl;
  if (const int rc = bdrl::uncertainty::LoadConfigDefaults(argc, argv, &cl); rc != 0) return rc;
  bdrl::uncertainty::AddUncertaintyFlags(app, &cl);
  CLI11_PARSE(app, argc, argv);
  if (const int rc = bdrl::uncertainty::ResolveCommandLine(app, &cl); rc != 0) return rc;
  bdrl::InstallStopHandlers();
  try {
    bdrl::uncertainty::UncertaintyServer server(cl.config);
    bdrl::uncertainty::UncertaintyEndpoint endpoint(server, cl.shell);
    return endpoint.Run();
  } catch (const std::exception& e) {
    spdlog::error("bdrl-uncertainty: {}", e.what());
    return 1;
  }
}
