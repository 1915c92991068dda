#include "agent_service/experiment_diagnostics.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>

#include "common/clock.h"
#include "sim_service/scripted_push.h"

namespace bdrl::agent {
namespace {

// printf onto the end of a std::string.
__attribute__((format(printf, 2, 3))) void Append(std::string* out, const char* format, ...) {
  char buffer[256];
  va_list args;
  va_start(args, format);
  const int n = std::vsnprintf(buffer, sizeof(buffer), format, args);
  va_end(args);
  if (n > 0) out->append(buffer, std::min(static_cast<size_t>(n), sizeof(buffer) - 1));
}

}  // namespace

void DiagnosticsWindow::Add(const episode_summary_t& s, const episode_data_t* d) {
  ++episodes;
  successes += s.success ? 1 : 0;
  return_sum += s.episode_return;
  if (d == nullptr || d->observation.empty() || d->achieved_goal.empty()) return;
  const auto& ag = d->achieved_goal;
  double moved_sq = 0.0;
  for (int k = 0; k < 3; ++k) moved_sq += std::pow(ag.back()[k] - ag.front()[k], 2);
  moved += std::sqrt(moved_sq) > 0.02 ? 1 : 0;
  double closest = 1e9;
  for (const auto& o : d->observation) {
    closest = std::min(closest,
                       std::sqrt(double{o[6]} * o[6] + double{o[7]} * o[7] + double{o[8]} * o[8]));
  }
  closest_sum += closest;
  // Where the gripper ends: at the goal means it ignores the object; travel is its path.
  const auto& last = d->observation.back();
  double to_goal = 0.0, travel = 0.0;
  for (int k = 0; k < 3; ++k) to_goal += std::pow(double{last[k]} - d->desired_goal[k], 2);
  for (size_t t = 1; t < d->observation.size(); ++t) {
    double step = 0.0;
    for (int k = 0; k < 3; ++k) {
      step += std::pow(double{d->observation[t][k]} - d->observation[t - 1][k], 2);
    }
    travel += std::sqrt(step);
  }
  grip_goal_sum += std::sqrt(to_goal);
  for (int k = 0; k < 3; ++k) grip_end[k] += last[k];
  travel_sum += travel;
  ++with_data;
}

std::string FormatWindow(const char* what, int64_t train_episodes, const DiagnosticsWindow& w,
                         const training_stats_t& last, double elapsed_s) {
  std::string line;
  Append(&line, "%s ep %6lld  success %5.1f %%  return %6.2f", what,
         static_cast<long long>(train_episodes), 100.0 * w.success_share(), w.mean_return());
  if (w.with_data > 0) {
    Append(&line, "  moved %5.1f %%  closest %.3f m  grip-goal %.3f m  travel %.2f m",
           100.0 * w.moved_share(), w.mean_closest(), w.mean_grip_goal(), w.mean_travel());
    const double n = w.with_data;
    Append(&line, "  end (%.2f %.2f %.2f)", w.grip_end[0] / n, w.grip_end[1] / n,
           w.grip_end[2] / n);
  }
  Append(&line, "  Q %7.2f  critic %.4f  alpha %.4f  entropy %6.2f  %.0f s\n", last.mean_q,
         last.critic_loss, last.alpha, last.entropy, elapsed_s);
  return line;
}

ExperimentDiagnostics::ExperimentDiagnostics(bool has_object, int report_every, double start_s,
                                             std::FILE* out)
    : has_object_(has_object), report_every_(report_every), start_s_(start_s), out_(out) {}

void ExperimentDiagnostics::OnEpisode(const episode_summary_t& s, const episode_data_t* d) {
  DiagnosticsWindow& w = s.evaluation ? eval_ : train_;
  w.Add(s, has_object_ ? d : nullptr);
  if (s.evaluation) return;
  ++train_episodes_;
  if (report_every_ > 0 && train_episodes_ % report_every_ == 0) Report("train", &train_);
}

void ExperimentDiagnostics::Report(const char* what, DiagnosticsWindow* w) {
  if (w->episodes == 0) return;
  const std::string line =
      FormatWindow(what, train_episodes_, *w, last_stats_, MonotonicSeconds() - start_s_);
  std::fputs(line.c_str(), out_);
  std::fflush(out_);
  *w = DiagnosticsWindow{};
}

void ExperimentDiagnostics::ReportCheckpoint(const std::string& path,
                                             const evaluation_result_t& r) {
  std::fprintf(out_, "checkpoint %s: success %.1f %%, return %.2f\n", path.c_str(),
               100.0 * r.success_rate, r.mean_return);
}

void ExperimentDiagnostics::ReportDemonstrations(int count, double noise, int successes) {
  std::fprintf(out_, "stored %d scripted demonstrations (noise %.2f), %d successful\n", count,
               noise, successes);
}

void ExperimentDiagnostics::ReportFinal(int64_t episodes, const evaluation_result_t& r,
                                        double elapsed_s) {
  std::fprintf(out_, "final: %lld episodes, eval success %.1f %% return %.2f, %.0f s\n",
               static_cast<long long>(episodes), 100.0 * r.success_rate, r.mean_return, elapsed_s);
}

rl::Episode PushDemonstration(sim::FetchEnv& env, uint64_t seed, double noise, std::mt19937_64& rng,
                              bool* success) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), coin(0.0, 1.0);
  sim::ScriptedPush script;
  env.Reset(seed);
  rl::Episode e;
  e.num_steps = sim::kMaxEpisodeSteps;
  const auto record = [&] {
    e.obs.insert(e.obs.end(), env.observation().begin(), env.observation().end());
    e.achieved.insert(e.achieved.end(), env.achieved_goal().begin(), env.achieved_goal().end());
  };
  e.goal.assign(env.desired_goal().begin(), env.desired_goal().end());
  record();
  sim::StepResult r{};
  for (int t = 0; t < sim::kMaxEpisodeSteps; ++t) {
    auto a = script(env.observation().data(), env.desired_goal().data());
    if (coin(rng) < noise) {
      for (auto& v : a) v = u(rng);
    }
    r = env.Step(a.data());
    e.action.insert(e.action.end(), a.begin(), a.end());
    record();
  }
  *success = r.success;
  return e;
}

int AddPushDemonstrations(int count, double noise, int64_t run_seed, Trainer* trainer) {
  sim::FetchEnv env(sim::TaskId::kPush);
  std::mt19937_64 rng(static_cast<uint64_t>(run_seed) + 99);
  int successes = 0;
  for (int i = 0; i < count; ++i) {
    bool success = false;
    // Episode seeds from 2^41 on, beyond those of the run's own episodes.
    const rl::Episode e = PushDemonstration(env, (uint64_t{1} << 41) + static_cast<uint64_t>(i),
                                            noise, rng, &success);
    trainer->AddDemonstration(e);
    successes += success ? 1 : 0;
  }
  return successes;
}

}  // namespace bdrl::agent
