// bdrl-uncertainty's command line: the flags, the --config file whose settings become their
// defaults, and what they resolve to (the server's config and the endpoint's options). Apart
// from uncertainty_options.h so that the agent, which links that, needs neither CLI11 nor the
// endpoint.
#pragma once

#include <cstdint>
#include <string>

#include "uncertainty_service/uncertainty_endpoint.h"
#include "uncertainty_service/uncertainty_server.h"

namespace CLI {
class App;
}  // namespace CLI

namespace bdrl::uncertainty {

struct UncertaintyCommandLine {
  UncertaintyServerConfig config;  // complete after ResolveCommandLine
  EndpointOptions shell;           // complete after ResolveCommandLine
  std::string config_path, task, serve_cpus, train_cpus;
  int state_dim = 0;
  uint64_t seed = 1;
  bool fixed_dropout = false;
};

// Reads the file of --config FILE (or --config=FILE) in argv, before the flags are parsed, into
// `cl`; returns 0, or 2 for a bad config (logged).
int LoadConfigDefaults(int argc, char** argv, UncertaintyCommandLine* cl);
// Adds bdrl-uncertainty's flags, bound to `cl`.
void AddUncertaintyFlags(CLI::App& app, UncertaintyCommandLine* cl);
// After parsing: checks the flags and derives the task's sizes; returns 0, or 2 (logged).
int ResolveCommandLine(const CLI::App& app, UncertaintyCommandLine* cl);

}  // namespace bdrl::uncertainty
