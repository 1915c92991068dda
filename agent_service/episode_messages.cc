#include "agent_service/episode_messages.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <type_traits>
#include <vector>

#include "rl/action_selector.h"

namespace bdrl::agent {

double SpearmanCorrelation(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = x.size();
  if (n < 3 || y.size() != n) return 0.0;
  // Average ranks (ties share the mean of their positions), then Pearson on the ranks.
  const auto ranks = [n](const std::vector<double>& v) {
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t{0});
    std::sort(order.begin(), order.end(), [&v](size_t a, size_t b) { return v[a] < v[b]; });
    std::vector<double> r(n);
    for (size_t i = 0; i < n;) {
      size_t j = i;
      while (j + 1 < n && v[order[j + 1]] == v[order[i]]) ++j;
      const double mean_rank = 0.5 * static_cast<double>(i + j);
      for (size_t m = i; m <= j; ++m) r[order[m]] = mean_rank;
      i = j + 1;
    }
    return r;
  };
  const std::vector<double> rx = ranks(x), ry = ranks(y);
  const double mean = 0.5 * static_cast<double>(n - 1);
  double sxy = 0.0, sxx = 0.0, syy = 0.0;
  for (size_t i = 0; i < n; ++i) {
    sxy += (rx[i] - mean) * (ry[i] - mean);
    sxx += (rx[i] - mean) * (rx[i] - mean);
    syy += (ry[i] - mean) * (ry[i] - mean);
  }
  return sxx > 0.0 && syy > 0.0 ? sxy / std::sqrt(sxx * syy) : 0.0;
}

episode_summary_t MakeEpisodeSummary(const EpisodeBatch& b, int i, bool evaluation,
                                     const EpisodeLabels& labels, int64_t env_steps,
                                     double wall_time_s, int64_t utime) {
  const int steps = b.steps;
  episode_summary_t s{};
  s.utime = utime;
  s.run_id = labels.run_id;
  s.task = labels.task;
  s.algorithm = labels.algorithm;
  s.bayes = labels.bayes;
  s.seed = labels.seed;
  s.episode = b.episode[static_cast<size_t>(i)];
  s.env_id = i;
  s.evaluation = evaluation;
  s.episode_return = EpisodeReturn(b, i);
  s.success = b.success[static_cast<size_t>(i)] != 0;
  s.length = steps;
  s.env_steps = env_steps;
  s.wall_time_s = wall_time_s;
  double um = 0, ua = 0, ur = 0, bayes = 0;
  for (int t = 0; t < steps; ++t) {
    const size_t cell = static_cast<size_t>(i * steps + t);
    um += b.u_model[cell] / steps;
    ua += b.u_aleatoric[cell] / steps;
    ur += b.u_reward[cell] / steps;
    bayes += (b.source[cell] == rl::kSourceBayes ? 1.0 : 0.0) / steps;
  }
  s.mean_u_model = um;
  s.mean_u_aleatoric = ua;
  s.mean_u_reward = ur;
  s.bayes_action_fraction = bayes;
  // The mechanism's diagnostics: over the Bayesian steps (gap, random and noise shares) and
  // over the steps the return head scored (rank correlation with the critic).
  if (!b.q_gap.empty()) {
    double gap = 0.0, noise_bayes = 0.0, noise_all = 0.0;
    int bayes_steps = 0, random_steps = 0;
    std::vector<double> head, critic;
    for (int t = 0; t < steps; ++t) {
      const size_t cell = static_cast<size_t>(i * steps + t);
      noise_all += b.noise[cell];
      if (b.has_critic && b.bayes_adv[cell] != 0.0f) {
        head.push_back(b.bayes_adv[cell]);
        critic.push_back(b.critic_adv[cell]);
      }
      if (b.source[cell] != rl::kSourceBayes) continue;
      ++bayes_steps;
      gap += b.q_gap[cell];
      noise_bayes += b.noise[cell];
      random_steps += b.random[cell] != 0 ? 1 : 0;
    }
    if (bayes_steps > 0) {
      s.bayes_q_gap = b.has_critic ? gap / bayes_steps : 0.0;
      s.bayes_replaced_random = static_cast<double>(random_steps) / bayes_steps;
      s.bayes_replaced_noise =
          noise_all > 0.0 ? (noise_bayes / bayes_steps) / (noise_all / steps) : 0.0;
    }
    s.bayes_rank_corr = SpearmanCorrelation(head, critic);
  }
  s.grasped_start = b.grasped[static_cast<size_t>(i)] != 0;
  return s;
}

episode_data_t MakeEpisodeData(const EpisodeBatch& b, int i, const std::string& run_id,
                               int64_t utime) {
  const int od = b.obs_dim, gd = b.goal_dim, ad = b.action_dim, steps = b.steps;
  episode_data_t d{};
  d.utime = utime;
  d.run_id = run_id;
  d.episode = b.episode[static_cast<size_t>(i)];
  d.env_id = i;
  d.num_steps = steps;
  d.obs_dim = od;
  d.num_states = steps + 1;
  d.action_dim = ad;
  d.observation.resize(static_cast<size_t>(steps + 1));
  d.achieved_goal.resize(static_cast<size_t>(steps + 1));
  for (int t = 0; t <= steps; ++t) {
    const size_t row = static_cast<size_t>(i * (steps + 1) + t);
    d.observation[static_cast<size_t>(t)].assign(&b.obs[row * od], &b.obs[row * od] + od);
    d.achieved_goal[static_cast<size_t>(t)].assign(&b.achieved[row * gd],
                                                   &b.achieved[row * gd] + gd);
  }
  for (int k = 0; k < 3 && k < gd; ++k) d.desired_goal[k] = b.goal[static_cast<size_t>(i * gd + k)];
  d.action.resize(static_cast<size_t>(steps));
  for (int t = 0; t < steps; ++t) {
    const size_t row = static_cast<size_t>(i * steps + t);
    d.action[static_cast<size_t>(t)].assign(&b.action[row * ad], &b.action[row * ad] + ad);
  }
  d.reward.assign(&b.reward[static_cast<size_t>(i * steps)],
                  &b.reward[static_cast<size_t>(i * steps)] + steps);
  const auto cells = [&](const auto& v) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    return std::vector<T>(v.begin() + i * steps, v.begin() + (i + 1) * steps);
  };
  d.source = cells(b.source);
  d.u_model = cells(b.u_model);
  d.u_aleatoric = cells(b.u_aleatoric);
  d.u_reward = cells(b.u_reward);
  return d;
}

}  // namespace bdrl::agent
