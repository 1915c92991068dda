// The service core without LCM: bad requests get error replies and are counted, warm-up
// returns the policy's action, the same seed gives the same replies, duplicates are cached,
// malformed episodes are refused, and training lowers the losses.
#include "uncertainty_service/uncertainty_server.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "common/nn/serialize.h"
#include "uncertainty_service/synthetic_episodes.h"

namespace bdrl::uncertainty {
namespace {

constexpr int kObs = 10, kState = 13, kAct = 4, kSteps = 50;

UncertaintyServerConfig SmallConfig(uint64_t seed = 1) {
  return synthetic::SmallServerConfig(kState, seed);
}

void Feed(UncertaintyServer& server, int episodes, int updates, uint64_t seed = 3) {
  std::mt19937_64 rng(seed);
  std::string error;
  for (int i = 0; i < episodes; ++i) {
    const rl::Episode e = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
    ASSERT_TRUE(server.AddEpisode(synthetic::ToMessage(e, kObs, kAct, "run", i), &error)) << error;
  }
  for (int u = 0; u < updates; ++u) server.Train();
}

uncertainty_reply_t Ask(UncertaintyServer& server, const uncertainty_request_t& request) {
  const uncertainty_reply_t* reply = nullptr;
  server.HandleRequest(request, &reply);
  EXPECT_NE(reply, nullptr);
  return *reply;
}

TEST(UncertaintyServerTest, BadRequestsGetErrorRepliesAndTheServiceKeepsServing) {
  UncertaintyServer server(SmallConfig());
  struct Case {
    uncertainty_request_t request;
    std::string error;
  };
  std::vector<Case> cases;
  cases.push_back({synthetic::MakeRequest("run", 1, 2, 12), "state_dim 12"});
  cases.push_back({synthetic::MakeRequest("run", 2, 0, kState), "num_envs 0"});
  cases.push_back({synthetic::MakeRequest("run", 3, 2, kState, 3), "action_dim 3"});
  Case rows{synthetic::MakeRequest("run", 4, 2, kState), "prev_action has 1 rows"};
  rows.request.prev_action.pop_back();
  cases.push_back(rows);
  Case nan{synthetic::MakeRequest("run", 5, 2, kState), "state[1][4] is NaN"};
  nan.request.state[1][4] = std::numeric_limits<float>::quiet_NaN();
  cases.push_back(nan);
  Case inf{synthetic::MakeRequest("run", 6, 2, kState), "policy_action[0][2] is Inf"};
  inf.request.policy_action[0][2] = std::numeric_limits<float>::infinity();
  cases.push_back(inf);
  for (const Case& c : cases) {
    const uncertainty_reply_t reply = Ask(server, c.request);
    EXPECT_EQ(reply.status, uncertainty_reply_t::STATUS_BAD_REQUEST);
    EXPECT_EQ(reply.seq, c.request.seq);
    EXPECT_NE(reply.error.find(c.error), std::string::npos) << reply.error;
    EXPECT_EQ(reply.num_envs, 0);
  }
  EXPECT_EQ(server.counters().Get("bad_request"), 6);
  const uncertainty_reply_t good = Ask(server, synthetic::MakeRequest("run", 7, 2, kState));
  EXPECT_EQ(good.status, uncertainty_reply_t::STATUS_WARMING_UP);
  EXPECT_TRUE(good.error.empty());
}

// Found by tests/fuzz/uncertainty_fuzz.cc: a request's policy action of 2.01 came back as the
// executed action. Replies stay in the action space [-1, 1] whatever the request holds.
TEST(UncertaintyServerTest, RepliesStayInTheActionSpaceWhateverTheRequestHolds) {
  UncertaintyServer server(SmallConfig());
  uncertainty_request_t request = synthetic::MakeRequest("run", 1, 2, kState);
  request.policy_action[0] = {2.01f, -7.0f, 0.5f, 1.0f};
  request.prev_action[1] = {-3.0f, 0.0f, 9.0f, 0.0f};
  const uncertainty_reply_t reply = Ask(server, request);
  ASSERT_EQ(reply.status, uncertainty_reply_t::STATUS_WARMING_UP);
  ASSERT_EQ(reply.action.size(), 2u);
  const std::vector<float> expected = {1.0f, -1.0f, 0.5f, 1.0f};
  EXPECT_EQ(reply.action[0], expected);  // warm-up: the policy's action, clamped
  EXPECT_EQ(reply.action[1], request.policy_action[1]);
}

// Found by the fuzzer too: finite but huge state values (3e38) overflowed the network's
// activations, and the Bayesian action executed was NaN. States are clamped to the normaliser's
// range, so a warm server's replies stay finite.
TEST(UncertaintyServerTest, HugeStatesGiveFiniteActionsAndUncertainties) {
  UncertaintyServerConfig config = SmallConfig();
  config.selector.advantage_margin = 0.0f;  // permissive: the network's actions are executed
  config.selector.tau_start = config.selector.tau_end = 1.0f;
  UncertaintyServer server(config);
  Feed(server, 2, 4);
  server.Train();
  ASSERT_TRUE(server.warm());
  uncertainty_request_t request = synthetic::MakeRequest("run", 1, 3, kState);
  for (auto& row : request.state) {
    for (size_t j = 0; j < row.size(); ++j) row[j] = (j % 2 == 0 ? 3e38f : -3e38f);
  }
  int bayes = 0;
  for (int i = 0; i < 20; ++i, ++request.seq) {
    const uncertainty_reply_t reply = Ask(server, request);
    ASSERT_EQ(reply.status, uncertainty_reply_t::STATUS_OK);
    for (size_t e = 0; e < 3; ++e) {
      for (float a : reply.action[e]) {
        ASSERT_TRUE(std::isfinite(a) && std::fabs(a) <= 1.0f) << a;
      }
      EXPECT_TRUE(std::isfinite(reply.u_model[e]));
      EXPECT_TRUE(std::isfinite(reply.u_aleatoric[e]));
      EXPECT_TRUE(std::isfinite(reply.u_reward[e]));
      bayes += reply.source[e] == uncertainty_reply_t::SOURCE_BAYES;
    }
  }
  EXPECT_GT(bayes, 0);  // the network's actions were among those checked
  EXPECT_EQ(server.counters().Get("bad_network_action"), 0);
}

// The agent resumed at episode 7 while the service held 10: the replay forgets 7-9, the count
// restarts at 7 and the next episodes are taken as usual.
TEST(UncertaintyServerTest, RollBackForgetsTheAbandonedTimelinesEpisodes) {
  UncertaintyServer server(SmallConfig());
  Feed(server, 10, 0);
  ASSERT_EQ(server.episodes(), 10);
  ASSERT_EQ(server.replay_episodes(), 10);
  EXPECT_EQ(server.RollBackTo(12), 0);  // ahead of what is held: nothing to drop
  EXPECT_EQ(server.RollBackTo(7), 3);
  EXPECT_EQ(server.episodes(), 7);
  EXPECT_EQ(server.replay_episodes(), 7);
  EXPECT_EQ(server.counters().Get("rolled_back_episodes"), 3);
  Feed(server, 2, 1);
  EXPECT_EQ(server.episodes(), 9);
  EXPECT_EQ(server.replay_episodes(), 9);
}

TEST(UncertaintyServerTest, WarmUpReturnsThePolicyActionThenTheSelectorActs) {
  // A permissive selector (no margin, hot chain), so that the barely trained network's
  // proposals are sometimes executed; the default is conservative (docs/method.md).
  UncertaintyServerConfig config = SmallConfig();
  config.selector.advantage_margin = 0.0f;
  config.selector.tau_start = config.selector.tau_end = 1.0f;
  UncertaintyServer server(config);
  const uncertainty_request_t request = synthetic::MakeRequest("run", 1, 3, kState);
  uncertainty_reply_t reply = Ask(server, request);
  ASSERT_EQ(reply.status, uncertainty_reply_t::STATUS_WARMING_UP);
  ASSERT_EQ(reply.num_envs, 3);
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(reply.action[static_cast<size_t>(e)], request.policy_action[static_cast<size_t>(e)]);
    EXPECT_EQ(reply.source[static_cast<size_t>(e)], uncertainty_reply_t::SOURCE_POLICY);
    EXPECT_GT(reply.u_model[static_cast<size_t>(e)], 0.0f);  // computed during warm-up too
    EXPECT_GT(reply.u_aleatoric[static_cast<size_t>(e)], 0.0f);
    EXPECT_GE(reply.u_reward[static_cast<size_t>(e)], 0.0f);
  }
  Feed(server, 2, 4);
  EXPECT_FALSE(server.warm());  // 4 < warmup_updates
  server.Train();
  ASSERT_TRUE(server.warm());
  uncertainty_request_t later = request;
  later.seq = 2;
  int bayes = 0;
  for (int i = 0; i < 20; ++i, ++later.seq) {
    reply = Ask(server, later);
    ASSERT_EQ(reply.status, uncertainty_reply_t::STATUS_OK);
    for (int e = 0; e < 3; ++e) {
      const auto i_e = static_cast<size_t>(e);
      EXPECT_GE(reply.acceptance_rate[i_e], 0.0f);
      EXPECT_LE(reply.acceptance_rate[i_e], 1.0f);
      for (float a : reply.action[i_e]) EXPECT_LE(std::fabs(a), 1.0f);
      if (reply.source[i_e] == uncertainty_reply_t::SOURCE_BAYES) {
        ++bayes;
        EXPECT_GT(reply.acceptance_rate[i_e], 0.0f);
      } else {
        EXPECT_EQ(reply.action[i_e], later.policy_action[i_e]);
      }
    }
  }
  EXPECT_GT(bayes, 0);
}

// selector: thompson. Within an episode every step acts on the same omega: the same state
// asked again (a new seq, so a new mask stream for everything else) gets the same action; a
// Bayesian action is a_omega, never a chain's proposal; another episode samples another omega.
TEST(UncertaintyServerTest, ThompsonActsOnOneDropoutSamplePerEpisode) {
  UncertaintyServerConfig config = SmallConfig();
  config.estimator.thompson = true;
  config.selector.greedy = true;
  config.selector.advantage_margin = -1e9f;  // always take a_omega, to see it
  UncertaintyServer server(config);
  Feed(server, 2, 5);
  ASSERT_TRUE(server.warm());
  uncertainty_request_t request = synthetic::MakeRequest("run", 1, 3, kState);
  request.episode = 7;
  const uncertainty_reply_t first = Ask(server, request);
  ASSERT_EQ(first.status, uncertainty_reply_t::STATUS_OK);
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(first.source[static_cast<size_t>(e)], uncertainty_reply_t::SOURCE_BAYES);
    EXPECT_EQ(first.acceptance_rate[static_cast<size_t>(e)], 0.0f);  // no chain
  }
  request.seq = 2;
  const uncertainty_reply_t again = Ask(server, request);
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(again.action[static_cast<size_t>(e)], first.action[static_cast<size_t>(e)]);
  }
  EXPECT_NE(first.action[0], first.action[1]);  // each env its own omega
  request.seq = 3;
  request.episode = 8;
  const uncertainty_reply_t next = Ask(server, request);
  int changed = 0;
  for (int e = 0; e < 3; ++e) {
    changed += next.action[static_cast<size_t>(e)] != first.action[static_cast<size_t>(e)] ? 1 : 0;
  }
  EXPECT_EQ(changed, 3);
}

// Evaluation is greedy between a_pi and a_hat, without a chain: a_hat (SOURCE_BAYES) exactly
// where g(a_hat) beats the margin, a_pi elsewhere. Twin servers (same seed, episodes, updates
// and seq, so the same estimates) differ only in the margin; the second margin lies between
// the envs' advantages, so both branches run in one reply.
TEST(UncertaintyServerTest, EvaluationIsGreedyBetweenPolicyAndMeanAction) {
  uncertainty_request_t request = synthetic::MakeRequest("run", 1, 4, kState);
  request.evaluation = true;
  const auto answer = [&request](float margin) {
    UncertaintyServerConfig config = SmallConfig();
    config.selector.advantage_margin = margin;
    UncertaintyServer server(config);
    Feed(server, 2, 5);
    EXPECT_TRUE(server.warm());
    return Ask(server, request);
  };
  const uncertainty_reply_t probe = answer(1e9f);  // no a_hat is good enough
  ASSERT_EQ(probe.status, uncertainty_reply_t::STATUS_OK);
  ASSERT_EQ(probe.num_envs, 4);
  for (int e = 0; e < 4; ++e) {
    const auto i = static_cast<size_t>(e);
    EXPECT_EQ(probe.source[i], uncertainty_reply_t::SOURCE_POLICY);
    EXPECT_EQ(probe.action[i], request.policy_action[i]);
  }
  std::vector<float> g = probe.mean_advantage;
  std::sort(g.begin(), g.end());
  ASSERT_LT(g[1], g[2]) << "the envs' advantages must differ to split them";
  const float margin = 0.5f * (g[1] + g[2]);
  const uncertainty_reply_t reply = answer(margin);
  ASSERT_EQ(reply.status, uncertainty_reply_t::STATUS_OK);
  int bayes = 0;
  for (int e = 0; e < 4; ++e) {
    const auto i = static_cast<size_t>(e);
    EXPECT_EQ(reply.acceptance_rate[i], 0.0f);
    EXPECT_EQ(reply.mean_advantage[i], probe.mean_advantage[i]);  // the same estimates
    EXPECT_EQ(reply.mean_action[i], probe.mean_action[i]);
    if (reply.mean_advantage[i] > margin) {
      ++bayes;
      EXPECT_EQ(reply.source[i], uncertainty_reply_t::SOURCE_BAYES) << "env " << e;
      EXPECT_EQ(reply.action[i], reply.mean_action[i]) << "env " << e;
      EXPECT_NE(reply.action[i], request.policy_action[i]) << "env " << e;
    } else {
      EXPECT_EQ(reply.source[i], uncertainty_reply_t::SOURCE_POLICY) << "env " << e;
      EXPECT_EQ(reply.action[i], request.policy_action[i]) << "env " << e;
    }
  }
  EXPECT_EQ(bayes, 2);
}

TEST(UncertaintyServerTest, SameSeedGivesSameRepliesAndDuplicatesAreCached) {
  UncertaintyServer a(SmallConfig(5)), b(SmallConfig(5)), c(SmallConfig(6));
  for (UncertaintyServer* s : {&a, &b, &c}) Feed(*s, 3, 8);
  for (int64_t seq = 1; seq <= 5; ++seq) {
    const uncertainty_request_t request = synthetic::MakeRequest("run", seq, 2, kState);
    const uncertainty_reply_t ra = Ask(a, request), rb = Ask(b, request), rc = Ask(c, request);
    EXPECT_EQ(ra.action, rb.action);
    EXPECT_EQ(ra.source, rb.source);
    EXPECT_EQ(ra.u_model, rb.u_model);
    EXPECT_EQ(ra.u_aleatoric, rb.u_aleatoric);
    EXPECT_EQ(ra.u_reward, rb.u_reward);
    EXPECT_EQ(ra.acceptance_rate, rb.acceptance_rate);
    EXPECT_NE(ra.u_model, rc.u_model);  // another seed: other weights and masks
  }
  const uncertainty_reply_t first = Ask(a, synthetic::MakeRequest("run", 3, 2, kState));
  const uncertainty_reply_t again = Ask(a, synthetic::MakeRequest("run", 3, 2, kState));
  EXPECT_EQ(first.utime, again.utime);  // the cached reply, not a new one
  EXPECT_EQ(a.counters().Get("duplicates"), 2);
}

TEST(UncertaintyServerTest, CheckpointRestoresAWarmServiceThatAnswersAsTheSavedOne) {
  UncertaintyServer trained(SmallConfig());
  Feed(trained, 3, 8);
  ASSERT_TRUE(trained.warm());
  const std::string path = ::testing::TempDir() + "/uncertainty_server_test.bnn";
  trained.SaveCheckpoint(path);

  // Same seed (same dropout masks per seq), untrained: the loaded one must answer as `trained`.
  UncertaintyServer loaded(SmallConfig()), untrained(SmallConfig());
  loaded.LoadCheckpoint(path);
  EXPECT_TRUE(loaded.warm());
  EXPECT_EQ(loaded.episodes(), 3);
  EXPECT_EQ(loaded.updates(), 8);
  EXPECT_TRUE(loaded.CanTrain());
  EXPECT_EQ(loaded.replay_episodes(), 3);
  for (const bool evaluation : {true, false}) {
    uncertainty_request_t request = synthetic::MakeRequest("run", evaluation ? 11 : 12, 3, kState);
    request.evaluation = evaluation;
    const uncertainty_reply_t want = Ask(trained, request), got = Ask(loaded, request);
    EXPECT_EQ(got.status, uncertainty_reply_t::STATUS_OK);
    EXPECT_EQ(got.action, want.action);
    EXPECT_EQ(got.source, want.source);
    EXPECT_EQ(got.u_model, want.u_model);
    EXPECT_EQ(got.u_aleatoric, want.u_aleatoric);
    const uncertainty_reply_t cold = Ask(untrained, request);
    EXPECT_EQ(cold.status, uncertainty_reply_t::STATUS_WARMING_UP);
    EXPECT_NE(cold.u_model, want.u_model);
  }
  // Replay, random stream and reference states came back too: training goes on exactly as in
  // the saved service, new episodes and all.
  Feed(trained, 1, 5, 9);
  Feed(loaded, 1, 5, 9);
  EXPECT_EQ(loaded.episodes(), 4);
  EXPECT_EQ(loaded.updates(), 13);
  const std::vector<bdrl::nn::Parameter> want = trained.parameters(), got = loaded.parameters();
  ASSERT_EQ(want.size(), got.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_TRUE(*want[i].value == *got[i].value) << "parameter " << i << " differs";
  }
  EXPECT_EQ(loaded.ReferenceModelUncertainty(), trained.ReferenceModelUncertainty());

  // A file of weights only (what the first format held) has another layout: rejected, and the
  // service keeps its state.
  bdrl::nn::SaveTensors(path, bdrl::nn::ValuesOf(trained.parameters()));
  EXPECT_THROW(loaded.LoadCheckpoint(path), std::runtime_error);
  EXPECT_TRUE(loaded.warm());
  EXPECT_EQ(loaded.updates(), 13);
  std::remove(path.c_str());
}

TEST(UncertaintyServerTest, ForeignRunsAndMalformedEpisodesAreRefused) {
  UncertaintyServerConfig config = SmallConfig();
  config.run_id = "mine";
  UncertaintyServer server(config);
  const uncertainty_reply_t* reply = nullptr;
  EXPECT_EQ(server.HandleRequest(synthetic::MakeRequest("other", 1, 1, kState), &reply),
            UncertaintyServer::Outcome::kForeign);
  EXPECT_EQ(reply, nullptr);
  std::mt19937_64 rng(1);
  const rl::Episode e = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
  std::string error;
  episode_data_t bad = synthetic::ToMessage(e, kObs, kAct, "mine", 0);
  bad.obs_dim = 25;
  EXPECT_FALSE(server.AddEpisode(bad, &error));
  EXPECT_NE(error.find("obs_dim 25"), std::string::npos) << error;
  bad = synthetic::ToMessage(e, kObs, kAct, "mine", 0);
  bad.action[3][1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(server.AddEpisode(bad, &error));
  EXPECT_FALSE(server.AddEpisode(synthetic::ToMessage(e, kObs, kAct, "other", 0), &error));
  EXPECT_TRUE(server.AddEpisode(synthetic::ToMessage(e, kObs, kAct, "mine", 0), &error));
  EXPECT_EQ(server.counters().Get("bad_episode"), 2);
  EXPECT_EQ(server.counters().Get("foreign"), 2);
  EXPECT_EQ(server.counters().Get("episodes_seen"), 1);
}

TEST(UncertaintyServerTest, TrainingLowersBothLosses) {
  UncertaintyServer server(SmallConfig());
  Feed(server, 10, 0);
  double first_action = 0, first_return = 0, last_action = 0, last_return = 0;
  for (int u = 0; u < 400; ++u) {
    const TrainStats s = server.Train();
    if (u < 20) first_action += s.action_loss / 20, first_return += s.return_loss / 20;
    if (u >= 380) last_action += s.action_loss / 20, last_return += s.return_loss / 20;
  }
  EXPECT_LT(last_action, first_action);
  EXPECT_LT(last_return, first_return);
  const training_stats_t stats = server.TakeStats(1);
  EXPECT_EQ(stats.source, "uncertainty");
  EXPECT_EQ(stats.algorithm, "bayes");
  EXPECT_EQ(stats.updates, 400);
  EXPECT_EQ(stats.episode, 10);
}

// Episodes whose actions are a fixed smooth function of the state (a proportional controller
// toward the goal, as a Reach policy).
rl::Episode ControllerEpisode(std::mt19937_64& rng) {
  rl::Episode e = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
  for (int t = 0; t < kSteps; ++t) {
    for (int k = 0; k < kAct; ++k) {
      const float error = k < 3 ? e.goal[static_cast<size_t>(k)] - e.obs[t * kObs + k] : 0.0f;
      e.action[static_cast<size_t>(t * kAct + k)] = std::tanh(5.0f * error);
    }
  }
  return e;
}

// The reference-state probe of BAYES_TRAIN: 0 before any episode, then Eq. 8 on fixed states,
// moved by training and the same for the same seed. (With a fixed dropout rate it does not
// keep falling on fixed data: from 0.009 at init it rises to about 0.028 within 250 updates
// and stays at 0.025-0.029 up to 3000, whatever the weight decay; docs/method.md.)
TEST(UncertaintyServerTest, ReferenceModelUncertaintyTracksTraining) {
  UncertaintyServerConfig c = SmallConfig();
  c.estimator.mc_samples = 20;
  std::vector<double> values, next;
  for (int run = 0; run < 2; ++run) {
    UncertaintyServer server(c);
    EXPECT_EQ(server.ReferenceModelUncertainty(), 0.0);
    std::mt19937_64 rng(5);
    std::string error;
    for (int i = 0; i < 12; ++i) {
      ASSERT_TRUE(server.AddEpisode(
          synthetic::ToMessage(ControllerEpisode(rng), kObs, kAct, "run", i), &error))
          << error;
    }
    const double before = server.ReferenceModelUncertainty();
    for (int u = 0; u < 300; ++u) server.Train();
    const double after = server.ReferenceModelUncertainty();
    EXPECT_TRUE(std::isfinite(before) && before > 0.0) << before;
    EXPECT_TRUE(std::isfinite(after) && after > 0.0) << after;
    EXPECT_GT(std::abs(after - before), 0.1 * before) << "training did not move the probe";
    values.push_back(after);
    // Each probe draws new dropout masks, so the second one is another sample: BAYES_TRAIN's
    // value in run 0 must be exactly run 1's second probe of the same seed.
    next.push_back(run == 0 ? server.TakeStats(1).bayes_reference_u_model
                            : server.ReferenceModelUncertainty());
  }
  EXPECT_EQ(values[0], values[1]) << "same seed, same probe";
  EXPECT_EQ(next[0], next[1]) << "BAYES_TRAIN carries the probe";
  EXPECT_NE(next[0], values[0]) << "a probe draws new masks";
}

// Epistemic uncertainty must shrink as B_phi sees more data: episodes arrive one at a time
// with a fixed update budget per episode, as in a training run. With concrete dropout the
// reference U_model falls several-fold; with a fixed rate it does not (printed for contrast).
std::vector<double> ReferenceCurve(bool concrete) {
  UncertaintyServerConfig c;
  c.network.state_dim = kState;
  c.network.hidden = {64, 64};
  c.network.concrete_dropout = concrete;
  c.trainer.buffer_transitions = 20000;
  c.trainer.batch_size = 128;
  UncertaintyServer server(c);
  std::mt19937_64 rng(5);
  std::string error;
  std::vector<double> curve;
  for (int i = 0; i < 80; ++i) {
    EXPECT_TRUE(server.AddEpisode(
        synthetic::ToMessage(ControllerEpisode(rng), kObs, kAct, "run", i), &error))
        << error;
    for (int u = 0; u < 30; ++u) server.Train();
    if ((i + 1) % 10 == 0) curve.push_back(server.ReferenceModelUncertainty());
  }
  return curve;
}

TEST(UncertaintyServerTest, ModelUncertaintyFallsAsDataGrowsWithConcreteDropout) {
  const std::vector<double> concrete = ReferenceCurve(true), fixed = ReferenceCurve(false);
  for (size_t i = 0; i < concrete.size(); ++i) {
    std::printf("episodes %3zu: reference U_model concrete %.5f fixed p %.5f\n", 10 * (i + 1),
                concrete[i], fixed[i]);
  }
  const double first = (concrete[0] + concrete[1]) / 2, last = (concrete[6] + concrete[7]) / 2;
  EXPECT_LT(last, 0.5 * first) << "U_model did not fall as the data grew";
}

}  // namespace
}  // namespace bdrl::uncertainty

namespace bdrl::uncertainty {
namespace {

// A TD3-shaped snapshot of this test's sizes: target actor [13, 8, 4], twin critics [17, 8, 1].
policy_snapshot_t Snapshot(const std::string& run_id, int64_t counter) {
  policy_snapshot_t s{};
  s.run_id = run_id;
  s.counter = counter;
  s.algorithm = "td3";
  s.gamma = 0.95f;
  s.actor_sizes = {kState, 8, kAct};
  s.critic_sizes = {kState + kAct, 8, 1};
  s.num_actor_sizes = 3;
  s.num_critic_sizes = 3;
  s.num_critics = 2;
  s.obs_dim = kObs;
  s.obs_mean.assign(kObs, 0.0);
  s.obs_std.assign(kObs, 1.0);
  s.goal_dim = 3;
  s.goal_mean.assign(3, 0.0);
  s.goal_std.assign(3, 1.0);
  s.params.assign(
      static_cast<size_t>(MlpParameterCount(s.actor_sizes) + 2 * MlpParameterCount(s.critic_sizes)),
      0.05f);
  s.num_params = static_cast<int32_t>(s.params.size());
  return s;
}

TEST(UncertaintyServerTest, PolicySnapshotsAreCheckedAndTheVariantsFallBackUntilOneIsHeld) {
  UncertaintyServerConfig config = SmallConfig();
  config.run_id = "run";
  config.trainer.critic_return_target = true;
  config.trainer.policy_action_target = true;
  UncertaintyServer server(config);
  Feed(server, 2, 3);
  EXPECT_EQ(server.counters().Get("mc_fallback"), 3);
  EXPECT_EQ(server.counters().Get("executed_fallback"), 3);
  std::string error;
  policy_snapshot_t bad = Snapshot("run", 10);
  bad.params.pop_back();
  EXPECT_FALSE(server.AddPolicySnapshot(bad, &error));
  EXPECT_NE(error.find("parameters"), std::string::npos) << error;
  bad = Snapshot("run", 10);
  bad.critic_sizes[0] = kState;  // without the action
  EXPECT_FALSE(server.AddPolicySnapshot(bad, &error));
  bad = Snapshot("run", 10);
  bad.params[3] = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(server.AddPolicySnapshot(bad, &error));
  EXPECT_FALSE(server.AddPolicySnapshot(Snapshot("other", 10), &error));
  EXPECT_EQ(server.policy_snapshot_counter(), -1);
  EXPECT_TRUE(server.AddPolicySnapshot(Snapshot("run", 10), &error)) << error;
  EXPECT_FALSE(server.AddPolicySnapshot(Snapshot("run", 10), &error));
  EXPECT_FALSE(server.AddPolicySnapshot(Snapshot("run", 9), &error));
  EXPECT_EQ(server.policy_snapshot_counter(), 10);
  EXPECT_EQ(server.counters().Get("bad_snapshot"), 3);
  EXPECT_EQ(server.counters().Get("foreign_snapshot"), 1);
  EXPECT_EQ(server.counters().Get("stale_snapshot"), 2);
  EXPECT_EQ(server.counters().Get("snapshots"), 1);
  for (int i = 0; i < 3; ++i) server.Train();
  EXPECT_EQ(server.counters().Get("mc_fallback"), 3);  // the snapshot's targets ran
  EXPECT_EQ(server.counters().Get("executed_fallback"), 3);
}

TEST(UncertaintyServerTest, DefaultTargetsNeverCountAFallback) {
  UncertaintyServer server(SmallConfig());
  Feed(server, 2, 3);
  EXPECT_EQ(server.counters().Get("mc_fallback"), 0);
  EXPECT_EQ(server.counters().Get("executed_fallback"), 0);
}

}  // namespace
}  // namespace bdrl::uncertainty
