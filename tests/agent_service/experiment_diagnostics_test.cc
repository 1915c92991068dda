#include "agent_service/experiment_diagnostics.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace bdrl::agent {
namespace {

// An episode of the object tasks' layout: obs[0..2] the gripper, obs[6..8] the object
// relative to it; the rest of the 25 values is zero.
struct State {
  float grip[3];
  float object_rel[3];
  float achieved[3];
};

episode_data_t MakeData(const std::vector<State>& states, const float (&goal)[3]) {
  episode_data_t d{};
  d.num_states = static_cast<int32_t>(states.size());
  d.num_steps = d.num_states - 1;
  d.obs_dim = 25;
  for (const State& s : states) {
    std::vector<float> o(25, 0.0f);
    for (int k = 0; k < 3; ++k) {
      o[static_cast<size_t>(k)] = s.grip[k];
      o[static_cast<size_t>(6 + k)] = s.object_rel[k];
    }
    d.observation.push_back(o);
    d.achieved_goal.emplace_back(s.achieved, s.achieved + 3);
  }
  for (int k = 0; k < 3; ++k) d.desired_goal[k] = goal[k];
  return d;
}

episode_summary_t MakeSummary(bool success, double episode_return, bool evaluation = false) {
  episode_summary_t s{};
  s.success = success;
  s.episode_return = episode_return;
  s.evaluation = evaluation;
  return s;
}

// The object moves 3 cm, the gripper comes within 5 cm of it, travels 0.5 m then 1.2 m and
// ends 1 m from the goal.
episode_data_t Pushed() {
  return MakeData({{{0.0f, 0.0f, 0.0f}, {0.1f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}},
                   {{0.3f, 0.4f, 0.0f}, {0.0f, 0.05f, 0.0f}, {0.01f, 0.0f, 0.0f}},
                   {{0.3f, 0.4f, 1.2f}, {0.0f, 0.0f, 0.2f}, {0.03f, 0.0f, 0.0f}}},
                  {0.3f, 0.4f, 0.2f});
}

// The object moves 1 cm (not "moved"), the gripper stays at the goal 0.5 m from the object.
episode_data_t Ignored() {
  return MakeData({{{0.0f, 0.0f, 0.0f}, {0.0f, 0.3f, 0.4f}, {1.0f, 1.0f, 1.0f}},
                   {{0.0f, 0.0f, 0.0f}, {0.0f, 0.3f, 0.4f}, {1.01f, 1.0f, 1.0f}}},
                  {0.0f, 0.0f, 0.0f});
}

TEST(DiagnosticsWindow, SharesAndMeansOverTheEpisodesWithData) {
  const episode_data_t pushed = Pushed(), ignored = Ignored();
  DiagnosticsWindow w;
  w.Add(MakeSummary(true, -10.0), &pushed);
  w.Add(MakeSummary(false, -30.0), &ignored);
  w.Add(MakeSummary(true, -20.0), nullptr);  // counted for success and return only
  EXPECT_EQ(w.episodes, 3);
  EXPECT_EQ(w.with_data, 2);
  EXPECT_NEAR(w.success_share(), 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(w.mean_return(), -20.0, 1e-12);
  EXPECT_EQ(w.moved, 1);
  EXPECT_NEAR(w.moved_share(), 0.5, 1e-12);
  EXPECT_NEAR(w.mean_closest(), (0.05 + 0.5) / 2, 1e-6);
  EXPECT_NEAR(w.mean_grip_goal(), (1.0 + 0.0) / 2, 1e-6);
  EXPECT_NEAR(w.mean_travel(), (0.5 + 1.2) / 2, 1e-6);
  EXPECT_NEAR(w.grip_end[0], 0.3, 1e-6);
  EXPECT_NEAR(w.grip_end[1], 0.4, 1e-6);
  EXPECT_NEAR(w.grip_end[2], 1.2, 1e-6);

  const DiagnosticsWindow empty;
  EXPECT_EQ(empty.success_share(), 0.0);
  EXPECT_EQ(empty.moved_share(), 0.0);
}

TEST(DiagnosticsWindow, FormatsOneLine) {
  const episode_data_t pushed = Pushed(), ignored = Ignored();
  DiagnosticsWindow w;
  w.Add(MakeSummary(true, -10.0), &pushed);
  w.Add(MakeSummary(false, -30.0), &ignored);
  training_stats_t stats{};
  stats.mean_q = -3.5;
  stats.critic_loss = 0.0125;
  stats.alpha = 0.05;
  stats.entropy = -2.0;
  EXPECT_EQ(FormatWindow("train", 200, w, stats, 12.0),
            "train ep    200  success  50.0 %  return -20.00  moved  50.0 %  closest 0.275 m  "
            "grip-goal 0.500 m  travel 0.85 m  end (0.15 0.20 0.60)  Q   -3.50  critic 0.0125  "
            "alpha 0.0500  entropy  -2.00  12 s\n");
  DiagnosticsWindow no_data;
  no_data.Add(MakeSummary(true, -4.0), nullptr);
  EXPECT_EQ(FormatWindow("eval ", 7, no_data, stats, 0.0),
            "eval  ep      7  success 100.0 %  return  -4.00  Q   -3.50  critic 0.0125  "
            "alpha 0.0500  entropy  -2.00  0 s\n");
}

// A temporary file for the lines a diagnostics object prints.
class Output {
 public:
  Output() : file_(std::tmpfile()) {
    if (file_ == nullptr) throw std::runtime_error("tmpfile failed");
  }
  ~Output() { std::fclose(file_); }
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;
  std::FILE* file() const { return file_; }
  // Everything printed so far (reading to the end, so later lines go on after it).
  std::string Text() const {
    std::rewind(file_);
    std::string text;
    for (int c = std::fgetc(file_); c != EOF; c = std::fgetc(file_)) text += static_cast<char>(c);
    return text;
  }

 private:
  std::FILE* file_;
};

TEST(ExperimentDiagnostics, ReportsEachWindowOnceAndStartsAnew) {
  const Output out;
  const episode_data_t pushed = Pushed();
  ExperimentDiagnostics diag(true, 2, 0.0, out.file());
  diag.OnEpisode(MakeSummary(true, -10.0), &pushed);
  EXPECT_EQ(diag.train_window().episodes, 1);
  EXPECT_EQ(diag.train_window().with_data, 1);
  EXPECT_EQ(out.Text(), "");
  diag.OnEpisode(MakeSummary(false, -30.0), nullptr);  // the second: a report
  EXPECT_EQ(diag.train_window().episodes, 0);
  const std::string train = out.Text();
  EXPECT_EQ(train.rfind("train ep      2  success  50.0 %  return -20.00  moved 100.0 %", 0), 0u)
      << train;
  // Evaluation episodes go to their own window, reported after the evaluation.
  diag.OnEpisode(MakeSummary(true, -5.0, true), &pushed);
  EXPECT_EQ(diag.eval_window().episodes, 1);
  EXPECT_EQ(diag.train_window().episodes, 0);
  diag.OnEvaluation(evaluation_result_t{});
  EXPECT_EQ(diag.eval_window().episodes, 0);
  const std::string both = out.Text();
  EXPECT_NE(both.find("\neval  ep      2  success 100.0 %  return  -5.00  moved 100.0 %"),
            std::string::npos)
      << both;
}

TEST(ExperimentDiagnostics, TasksWithoutAnObjectIgnoreTheData) {
  const Output out;
  const episode_data_t pushed = Pushed();
  ExperimentDiagnostics diag(false, 0, 0.0, out.file());
  diag.OnEpisode(MakeSummary(true, -1.0), &pushed);
  EXPECT_EQ(diag.train_window().episodes, 1);
  EXPECT_EQ(diag.train_window().with_data, 0);
  EXPECT_EQ(out.Text(), "");  // report_every 0: no training lines
}

TEST(ExperimentDiagnostics, ReportsTheOtherStepsOnOneLineEach) {
  const Output out;
  ExperimentDiagnostics diag(true, 10, 0.0, out.file());
  evaluation_result_t r{};
  r.success_rate = 0.25;
  r.mean_return = -37.5;
  diag.ReportCheckpoint("runs/x/checkpoint.bnn", r);
  diag.ReportDemonstrations(20, 0.3, 17);
  diag.ReportFinal(3000, r, 61.0);
  EXPECT_EQ(out.Text(),
            "checkpoint runs/x/checkpoint.bnn: success 25.0 %, return -37.50\n"
            "stored 20 scripted demonstrations (noise 0.30), 17 successful\n"
            "final: 3000 episodes, eval success 25.0 % return -37.50, 61 s\n");
}

TEST(PushDemonstration, RecordsAWholeEpisodeTheSameForTheSameSeeds) {
  sim::FetchEnv env(sim::TaskId::kPush);
  std::mt19937_64 rng_a(5), rng_b(5);
  bool success_a = false, success_b = false;
  const rl::Episode a = PushDemonstration(env, 11, 0.3, rng_a, &success_a);
  const rl::Episode b = PushDemonstration(env, 11, 0.3, rng_b, &success_b);
  const size_t steps = static_cast<size_t>(sim::kMaxEpisodeSteps);
  EXPECT_EQ(a.num_steps, sim::kMaxEpisodeSteps);
  EXPECT_EQ(a.obs.size(), (steps + 1) * env.observation().size());
  EXPECT_EQ(a.achieved.size(), (steps + 1) * 3);
  EXPECT_EQ(a.goal.size(), 3u);
  EXPECT_EQ(a.action.size(), steps * 4);
  for (float v : a.action) {
    EXPECT_GE(v, -1.0f);
    EXPECT_LE(v, 1.0f);
  }
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.action, b.action);
  EXPECT_EQ(success_a, success_b);
}

}  // namespace
}  // namespace bdrl::agent
