// The lockstep mode without LCM: replies are a function of the request stream alone, however
// fast the training thread runs and wherever the agent's seqs start; a lost episode is skipped
// after the gap and counted; a snapshot that never comes costs one bounded wait, never a hang;
// episodes still held at the stop are kept.
#include "uncertainty_service/lockstep.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <random>
#include <thread>
#include <vector>

#include "uncertainty_service/synthetic_episodes.h"

namespace bdrl::uncertainty {
namespace {

constexpr int kObs = 10, kState = 13, kAct = 4, kSteps = 50, kEnvs = 2;

UncertaintyServerConfig SmallConfig() {
  UncertaintyServerConfig c = synthetic::SmallServerConfig(kState, 4);
  // Permissive, so that the barely trained network's proposals are executed sometimes.
  c.selector.advantage_margin = 0.0f;
  c.selector.tau_start = c.selector.tau_end = 1.0f;
  c.run_id = "run";
  return c;
}

// The service's training thread; `pause_us` after each unit of work slows it down.
class TrainingThread {
 public:
  TrainingThread(LockstepService& service, int pause_us)
      : service_(service), thread_([this, pause_us] {
          while (!done_) {
            if (!service_.Work()) {
              service_.WaitForWork(0.01);
            } else if (pause_us > 0) {
              std::this_thread::sleep_for(std::chrono::microseconds(pause_us));
            }
          }
        }) {}
  ~TrainingThread() {
    done_ = true;
    service_.Stop();
    thread_.join();
  }

 private:
  LockstepService& service_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

struct Reply {
  std::vector<std::vector<float>> action;
  std::vector<int8_t> source;
  std::vector<float> u_model, u_aleatoric, u_reward;
  int8_t status;
};

// An agent of `batches` batches of kEnvs episodes, `steps` requests each, whose seqs start at
// `first_seq`; the episodes of a batch are offered after its last request, as the agent
// publishes them. Every request is sent twice (a retransmission).
std::vector<Reply> RunAgent(LockstepService& service, int batches, int steps, int64_t first_seq) {
  std::mt19937_64 rng(11);
  std::vector<Reply> replies;
  int64_t seq = first_seq;
  for (int b = 0; b < batches; ++b) {
    const int64_t episode = static_cast<int64_t>(b) * kEnvs;
    for (int t = 0; t < steps; ++t) {
      uncertainty_request_t request = synthetic::MakeRequest("run", ++seq, kEnvs, kState);
      request.episode = episode;
      for (auto& row : request.state) {
        for (float& v : row) v += 0.05f * static_cast<float>(t - b);
      }
      const uncertainty_reply_t* reply = nullptr;
      EXPECT_EQ(service.HandleRequest(request, &reply), UncertaintyServer::Outcome::kAnswered);
      Reply r{reply->action,      reply->source,   reply->u_model,
              reply->u_aleatoric, reply->u_reward, reply->status};
      EXPECT_EQ(service.HandleRequest(request, &reply), UncertaintyServer::Outcome::kDuplicate);
      replies.push_back(r);
    }
    for (int i = 0; i < kEnvs; ++i) {
      const rl::Episode e = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
      service.Offer(synthetic::ToMessage(e, kObs, kAct, "run", episode + i));
    }
  }
  return replies;
}

TEST(LockstepTest, RepliesDependOnTheRequestStreamNotOnTiming) {
  LockstepConfig config;
  config.updates_per_episode = 6;
  std::vector<std::vector<Reply>> runs;
  for (const auto& [pause_us, first_seq] : {std::pair{0, int64_t{1000}}, {3000, int64_t{777777}}}) {
    UncertaintyServer server(SmallConfig());
    LockstepService service(server, config);
    std::vector<Reply> replies;
    {
      TrainingThread training(service, pause_us);
      replies = RunAgent(service, 8, 4, first_seq);
    }
    const CounterSet counters = server.counters();
    EXPECT_EQ(counters.Get("lockstep_gaps"), 0);
    EXPECT_EQ(counters.Get("lockstep_late"), 0);
    EXPECT_EQ(counters.Get("duplicates"), static_cast<int64_t>(replies.size()));
    // The last batch's requests needed snapshot 12 (episodes 0-11 ingested); the episodes
    // after it may still be ahead of the training thread when it stops.
    EXPECT_GE(service.next_episode(), 6 * kEnvs);
    runs.push_back(std::move(replies));
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  int bayes = 0, warm = 0;
  for (size_t i = 0; i < runs[0].size(); ++i) {
    const Reply &a = runs[0][i], &b = runs[1][i];
    EXPECT_EQ(a.status, b.status) << "reply " << i;
    EXPECT_EQ(a.action, b.action) << "reply " << i;
    EXPECT_EQ(a.source, b.source) << "reply " << i;
    EXPECT_EQ(a.u_model, b.u_model) << "reply " << i;
    EXPECT_EQ(a.u_aleatoric, b.u_aleatoric) << "reply " << i;
    EXPECT_EQ(a.u_reward, b.u_reward) << "reply " << i;
    warm += a.status == uncertainty_reply_t::STATUS_OK;
    for (int8_t s : a.source) bayes += s == uncertainty_reply_t::SOURCE_BAYES;
  }
  // The comparison means something: the selector acted, and the network changed as it trained
  // (batch 2 uses the initial weights' successor, batch 7 six batches of training later).
  EXPECT_GT(warm, 0);
  EXPECT_GT(bayes, 0);
  EXPECT_NE(runs[0][2 * 4].u_model, runs[0][7 * 4].u_model);
  // A reply waits for the snapshot of the batch before: the first two batches see the initial
  // weights (still warming up), batch 2 onwards is served warm (2 episodes, 12 updates).
  EXPECT_EQ(runs[0][0].status, uncertainty_reply_t::STATUS_WARMING_UP);
  EXPECT_EQ(runs[0][4].status, uncertainty_reply_t::STATUS_WARMING_UP);
  EXPECT_EQ(runs[0][8].status, uncertainty_reply_t::STATUS_OK);
}

TEST(LockstepTest, ALostEpisodeIsSkippedAfterTheGapAndCounted) {
  LockstepConfig config;
  config.updates_per_episode = 2;
  config.gap_s = 0.05;
  // The request below waits for the training thread to skip the gap, however slowly it runs:
  // it can only be answered late (lockstep_late) if this wait runs out.
  config.wait_s = 600.0;
  UncertaintyServer server(SmallConfig());
  LockstepService service(server, config);
  TrainingThread training(service, 0);
  std::mt19937_64 rng(5);
  for (int64_t i : {0, 1, 3, 4, 5}) {  // episode 2 is lost
    const rl::Episode e = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
    service.Offer(synthetic::ToMessage(e, kObs, kAct, "run", i));
  }
  uncertainty_request_t request = synthetic::MakeRequest("run", 1, kEnvs, kState);
  request.episode = 6;  // needs snapshot 4: episodes 0-3 ingested, 2 skipped
  const uncertainty_reply_t* reply = nullptr;
  ASSERT_EQ(service.HandleRequest(request, &reply), UncertaintyServer::Outcome::kAnswered);
  EXPECT_EQ(reply->num_envs, kEnvs);
  EXPECT_EQ(server.counters().Get("lockstep_gaps"), 1);
  EXPECT_EQ(server.counters().Get("lockstep_late"), 0);
  EXPECT_GE(service.next_episode(), 4);
  // A repeat of an ingested episode and a foreign one are dropped, not trained on twice.
  const rl::Episode e = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
  service.Offer(synthetic::ToMessage(e, kObs, kAct, "run", 1));
  service.Offer(synthetic::ToMessage(e, kObs, kAct, "other", 6));
  EXPECT_EQ(server.counters().Get("lockstep_dropped"), 1);
  EXPECT_EQ(server.counters().Get("foreign"), 1);
}

TEST(LockstepTest, ASnapshotThatNeverComesCostsOneBoundedWait) {
  LockstepConfig config;
  config.wait_s = 0.1;
  UncertaintyServer server(SmallConfig());
  LockstepService service(server, config);  // no training thread: nothing is ever published
  uncertainty_request_t first = synthetic::MakeRequest("run", 1, kEnvs, kState);
  first.episode = 0;
  const uncertainty_reply_t* reply = nullptr;
  ASSERT_EQ(service.HandleRequest(first, &reply), UncertaintyServer::Outcome::kAnswered);
  EXPECT_EQ(server.counters().Get("lockstep_late"), 0);  // the batch before the first: initial
  uncertainty_request_t later = synthetic::MakeRequest("run", 2, kEnvs, kState);
  later.episode = 10;
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(service.HandleRequest(later, &reply), UncertaintyServer::Outcome::kAnswered);
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(waited, 0.09);
  EXPECT_LT(waited, 5.0);
  EXPECT_EQ(reply->status, uncertainty_reply_t::STATUS_WARMING_UP);
  EXPECT_EQ(server.counters().Get("lockstep_late"), 1);
  // Bad and foreign requests are answered (or ignored) at once, without waiting.
  uncertainty_request_t bad = synthetic::MakeRequest("run", 3, kEnvs, kState - 1);
  bad.episode = 50;
  ASSERT_EQ(service.HandleRequest(bad, &reply), UncertaintyServer::Outcome::kAnswered);
  EXPECT_EQ(reply->status, uncertainty_reply_t::STATUS_BAD_REQUEST);
  uncertainty_request_t foreign = synthetic::MakeRequest("other", 4, kEnvs, kState);
  EXPECT_EQ(service.HandleRequest(foreign, &reply), UncertaintyServer::Outcome::kForeign);
  EXPECT_EQ(server.counters().Get("lockstep_late"), 1);
}

// Episodes still waiting for their turn when the service stops (their updates not yet done)
// go into the replay untrained, in index order, so the checkpoint at exit holds them.
TEST(LockstepTest, EpisodesHeldAtTheStopAreIngestedUntrained) {
  LockstepConfig config;
  config.updates_per_episode = 1e6;  // the first episode's budget is never done
  UncertaintyServer server(SmallConfig());
  LockstepService service(server, config);
  std::mt19937_64 rng(3);
  for (int64_t i : {0, 1, 2, 3}) {
    const rl::Episode e = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
    service.Offer(synthetic::ToMessage(e, kObs, kAct, "run", i));
  }
  // The training thread's work, on this thread: snapshot 0, ingest episode 0, then it owes
  // episode 0 a million updates and the others wait.
  for (int i = 0; i < 8 && server.episodes() < 1; ++i) service.Work();
  ASSERT_EQ(server.episodes(), 1);
  service.Work();
  service.Stop();  // as the endpoint does at SIGTERM, then joins the training thread
  EXPECT_FALSE(service.Work());
  const int64_t updates = server.updates();
  EXPECT_EQ(service.IngestHeld(), 3);
  EXPECT_EQ(server.episodes(), 4);
  EXPECT_EQ(server.updates(), updates) << "ingested without training";
  EXPECT_EQ(service.next_episode(), 4);
  EXPECT_EQ(service.IngestHeld(), 0);
}

TEST(LockstepTest, RefusesABadConfig) {
  UncertaintyServer server(SmallConfig());
  LockstepConfig config;
  config.updates_per_episode = 0;
  EXPECT_THROW(LockstepService(server, config), std::invalid_argument);
  config.updates_per_episode = 1;
  config.gap_s = -1;
  EXPECT_THROW(LockstepService(server, config), std::invalid_argument);
}

}  // namespace
}  // namespace bdrl::uncertainty
