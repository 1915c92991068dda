// bdrl-uncertainty's message handlers (the library behind BAYES_REQUEST, AGENT_EPISODE_DATA and
// AGENT_POLICY_SNAPSHOT) on a warm server: a hostile message is refused or answered, never
// crashes, and a reply always has one row per env of finite actions in [-1, 1].
#include <cmath>
#include <memory>
#include <random>
#include <string>

#include "fuzz/fuzz_input.h"
#include "lcmtypes/lcm_validate.h"
#include "uncertainty_service/synthetic_episodes.h"
#include "uncertainty_service/uncertainty_server.h"

namespace {

using bdrl::uncertainty::UncertaintyServer;

constexpr int kObs = 10, kState = 13, kAct = 4;

UncertaintyServer& Server() {
  static UncertaintyServer* server = [] {
    auto* s = new UncertaintyServer(bdrl::uncertainty::synthetic::SmallServerConfig(kState, 1));
    std::mt19937_64 rng(1);
    for (int e = 0; e < 3; ++e) {
      const bdrl::episode_data_t data = bdrl::uncertainty::synthetic::ToMessage(
          bdrl::uncertainty::synthetic::RandomEpisode(50, kObs, kAct, rng), kObs, kAct, "", e);
      std::string error;
      bdrl::fuzz::Require(s->AddEpisode(data, &error), "a synthetic episode is accepted");
    }
    for (int i = 0; i < 6; ++i) s->Train();
    bdrl::fuzz::Require(s->warm(), "the server is warm after warm-up");
    return s;
  }();
  return *server;
}

void CheckReply(const bdrl::uncertainty_request_t& request, const bdrl::uncertainty_reply_t& r) {
  if (r.status != bdrl::uncertainty_reply_t::STATUS_OK &&
      r.status != bdrl::uncertainty_reply_t::STATUS_WARMING_UP) {
    return;
  }
  bdrl::fuzz::Require(
      r.num_envs == request.num_envs && r.action.size() == static_cast<size_t>(r.num_envs),
      "an answered request has one action row per env");
  for (const auto& row : r.action) {
    bdrl::fuzz::Require(row.size() == static_cast<size_t>(request.action_dim), "action rows");
    for (float a : row) bdrl::fuzz::Require(std::isfinite(a) && std::fabs(a) <= 1.0f, "actions");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const bdrl::fuzz::FuzzInput in(data, size);
  UncertaintyServer& server = Server();
  std::string error;
  switch (in.selector % 3) {
    case 0: {
      bdrl::uncertainty_request_t request;
      if (!bdrl::DecodeLcm(in.payload, in.payload_size, &request).ok()) break;
      const bdrl::uncertainty_reply_t* reply = nullptr;
      if (server.HandleRequest(request, &reply) == UncertaintyServer::Outcome::kAnswered) {
        bdrl::fuzz::Require(reply != nullptr, "an answered request has a reply");
        CheckReply(request, *reply);
      }
      break;
    }
    case 1: {
      bdrl::episode_data_t episode;
      if (!bdrl::DecodeLcm(in.payload, in.payload_size, &episode).ok()) break;
      // Training on every accepted episode would slow the fuzzer to a crawl; every 64th trains.
      static int accepted = 0;
      if (server.AddEpisode(episode, &error) && ++accepted % 64 == 0) server.Train();
      break;
    }
    default: {
      bdrl::policy_snapshot_t snapshot;
      if (!bdrl::DecodeLcm(in.payload, in.payload_size, &snapshot).ok()) break;
      server.AddPolicySnapshot(snapshot, &error);
      break;
    }
  }
  return 0;
}
