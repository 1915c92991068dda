// bdrl-demo-reach: a scripted proportional controller that solves FetchReach through bdrl-sim
// over LCM, and prints its success rate. The stand-in main job until the agent lands.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <numeric>
#include <vector>

#include "common/lcm_bus.h"
#include "sim_service/fetch_env.h"
#include "sim_service/sim_client.h"

int main(int argc, char** argv) {
  CLI::App app{"bdrl-demo-reach: scripted FetchReach over LCM"};
  int episodes = 100;
  int num_envs = 1;
  int64_t seed = 1;
  double gain = 10.0;
  std::string url;
  std::string run_id = "demo-reach";
  app.add_option("--episodes", episodes, "episodes to run")->check(CLI::PositiveNumber);
  app.add_option("--envs", num_envs, "env ids 0..envs-1 driven in lockstep")
      ->check(CLI::Range(1, 1024));
  app.add_option("--seed", seed, "seed of the first episode; episode k uses seed + k");
  app.add_option("--gain", gain, "proportional gain: a = clip(gain * (goal - grip))");
  app.add_option("--lcm-url", url, "LCM URL (default: $LCM_DEFAULT_URL, then udpm ttl=0)");
  app.add_option("--run-id", run_id, "run id of the commands");
  CLI11_PARSE(app, argc, argv);

  try {
    bdrl::LcmBus bus(url);
    if (!bdrl::sim::WaitForHeartbeat(bus, "bdrl-sim", 10.0)) {
      spdlog::error("no bdrl-sim heartbeat on {} within 10 s: start bdrl-sim first", bus.url());
      return 1;
    }
    std::vector<int> ids(static_cast<size_t>(num_envs));
    std::iota(ids.begin(), ids.end(), 0);
    bdrl::sim::SimClient client(bus, run_id, ids);
    std::vector<double> actions(static_cast<size_t>(num_envs * bdrl::sim::kActionDim), 0.0);
    int successes = 0;
    int done = 0;
    double return_sum = 0.0;
    while (done < episodes) {
      std::vector<int64_t> seeds(ids.size());
      for (size_t i = 0; i < ids.size(); ++i) seeds[i] = seed + done + static_cast<int64_t>(i);
      client.Reset(seeds);
      client.CheckOk();
      std::vector<double> returns(ids.size(), 0.0);
      for (int t = 0; t < bdrl::sim::kMaxEpisodeSteps; ++t) {
        for (int i = 0; i < num_envs; ++i) {
          const auto& obs = client.observation(i);
          for (int k = 0; k < 3; ++k) {
            const double error = obs.desired_goal[k] - obs.observation[static_cast<size_t>(k)];
            actions[static_cast<size_t>(i * 4 + k)] = std::clamp(gain * error, -1.0, 1.0);
          }
        }
        client.Step(actions.data());
        client.CheckOk();
        for (int i = 0; i < num_envs; ++i)
          returns[static_cast<size_t>(i)] += client.observation(i).reward;
      }
      for (int i = 0; i < num_envs && done < episodes; ++i, ++done) {
        successes += client.observation(i).success ? 1 : 0;
        return_sum += returns[static_cast<size_t>(i)];
      }
    }
    std::printf(
        "FetchReach scripted controller over LCM: %d/%d successful (%.1f %%), "
        "mean return %.2f, %lld retransmits\n",
        successes, episodes, 100.0 * successes / episodes, return_sum / episodes,
        static_cast<long long>(client.retransmits()));
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("bdrl-demo-reach: {}", e.what());
    return 1;
  }
}
