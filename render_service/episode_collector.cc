#include "render_service/episode_collector.h"

#include <algorithm>
#include <cmath>

namespace bdrl::sim {
namespace {

bool Finite(double v) { return std::isfinite(v); }

EpisodeFrame FrameOf(const sim_state_t& state) {
  EpisodeFrame frame;
  frame.qpos = state.qpos;
  frame.uncertainty = {state.u_model, state.u_aleatoric, state.u_reward};
  std::copy(state.desired_goal, state.desired_goal + kGoalDim, frame.desired_goal.begin());
  frame.step = state.step;
  frame.reward = state.reward;
  frame.success = state.success;
  frame.source = state.source;
  return frame;
}

}  // namespace

bool EpisodeCollector::Valid(const sim_state_t& state) {
  if (!ParseTask(state.task)) return false;
  if (state.nq <= 0 || state.nq > kMaxNq) return false;
  if (state.qpos.size() != static_cast<size_t>(state.nq)) return false;
  if (state.step < 0 || state.step > kMaxEpisodeSteps) return false;
  if (!std::all_of(state.qpos.begin(), state.qpos.end(), Finite)) return false;
  if (!std::all_of(state.desired_goal, state.desired_goal + kGoalDim, Finite)) return false;
  return Finite(state.reward);
}

void EpisodeCollector::MarkBroken(Partial& partial) {
  if (partial.broken) return;
  partial.broken = true;
  partial.episode.frames.clear();
  ++incomplete_episodes_;
}

std::optional<RecordedEpisode> EpisodeCollector::Add(const sim_state_t& state) {
  if (!Valid(state)) {
    ++bad_states_;
    return std::nullopt;
  }
  const Key key{state.run_id, state.env_id};
  auto it = partial_.find(key);
  const bool same_episode = it != partial_.end() && it->second.episode.episode == state.episode;

  // A new episode on this env: whatever was in progress there never finished.
  if (it != partial_.end() && (state.step == 0 || !same_episode)) {
    MarkBroken(it->second);
    partial_.erase(it);
    it = partial_.end();
  }
  if (it == partial_.end()) {
    Partial fresh;
    fresh.episode.run_id = state.run_id;
    fresh.episode.env_id = state.env_id;
    fresh.episode.episode = state.episode;
    fresh.episode.seed = state.seed;
    fresh.episode.task = *ParseTask(state.task);
    fresh.episode.evaluation = state.evaluation;
    fresh.episode.eval_episode = state.eval_episode;
    fresh.episode.algorithm = state.algorithm;
    fresh.episode.bayes = state.bayes;
    it = partial_.emplace(key, std::move(fresh)).first;
    if (state.step != 0) MarkBroken(it->second);  // joined after the reset
  }

  Partial& partial = it->second;
  if (!partial.broken) {
    const int expected = static_cast<int>(partial.episode.frames.size());
    if (state.step != expected || *ParseTask(state.task) != partial.episode.task) {
      MarkBroken(partial);
    } else {
      partial.episode.frames.push_back(FrameOf(state));
    }
  }
  if (!state.last) return std::nullopt;
  std::optional<RecordedEpisode> done;
  if (!partial.broken) done = std::move(partial.episode);
  partial_.erase(it);
  return done;
}

}  // namespace bdrl::sim
