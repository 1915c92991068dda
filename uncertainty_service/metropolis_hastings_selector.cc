#include "uncertainty_service/metropolis_hastings_selector.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace bdrl::uncertainty {

MetropolisHastingsSelector::MetropolisHastingsSelector(const SelectorConfig& config)
    : config_(config) {
  if (config.proposals < 1) throw std::invalid_argument("selector: proposals must be >= 1");
  if (!(config.tau_start > 0.0f && config.tau_end > 0.0f)) {
    throw std::invalid_argument("selector: temperatures must be > 0");
  }
  if (!(config.tau_anneal_episodes > 0.0)) {
    throw std::invalid_argument("selector: tau_anneal_episodes must be > 0");
  }
}

float MetropolisHastingsSelector::Temperature(int64_t episode) const {
  const double decay =
      std::exp(-static_cast<double>(std::max<int64_t>(episode, 0)) / config_.tau_anneal_episodes);
  return static_cast<float>(config_.tau_end + (config_.tau_start - config_.tau_end) * decay);
}

double MetropolisHastingsSelector::AcceptanceProbability(float f_cur, float f_new, float tau) {
  return std::min(1.0, std::exp((static_cast<double>(f_new) - f_cur) / tau));
}

ChainResult MetropolisHastingsSelector::RunChain(float initial_score, const float* proposal_scores,
                                                 int num_proposals, float tau, nn::Rng& rng) {
  ChainResult result;
  float current = initial_score;
  for (int j = 0; j < num_proposals; ++j) {
    ++result.proposals;
    const double p = AcceptanceProbability(current, proposal_scores[j], tau);
    if (static_cast<double>(nn::UniformFloat(rng)) < p) {
      current = proposal_scores[j];
      result.state = j;
      ++result.accepted;
    }
  }
  return result;
}

ActionChoice MetropolisHastingsSelector::Choose(const CandidateScores& s, bool active,
                                                bool evaluation, float tau, nn::Rng& rng) const {
  ActionChoice choice;
  if (!active) return choice;
  const bool advantage = config_.advantage_score;
  const float margin = config_.advantage_margin;
  if (evaluation) {
    // Greedy between a_pi and a_hat: by g (a_hat only if confidently better), or by f.
    if (advantage ? s.mean_advantage > margin : s.mean_score > s.policy_score) {
      choice.candidate = ActionChoice::kMean;
    }
    return choice;
  }
  if (config_.greedy) {
    // Thompson sampling: proposal 0 is the episode's sampled a_omega; act greedily on it.
    if (s.num_proposals > 0 && s.proposal_advantages[0] > margin) choice.candidate = 0;
    return choice;
  }
  const ChainResult chain =
      advantage ? RunChain(margin, s.proposal_advantages, s.num_proposals, tau, rng)
                : RunChain(s.policy_score, s.proposal_scores, s.num_proposals, tau, rng);
  if (chain.state >= 0) choice.candidate = chain.state;
  choice.acceptance = static_cast<float>(chain.acceptance_rate());
  choice.accepted = chain.accepted;
  choice.proposals = chain.proposals;
  return choice;
}

}  // namespace bdrl::uncertainty
