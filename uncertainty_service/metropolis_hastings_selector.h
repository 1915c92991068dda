// MetropolisHastingsSelector (docs/method.md, "The selector"): a short Metropolis-Hastings chain
// over candidate actions per env step. The chain starts at the policy's action a_pi; each of
// J proposals a' (drawn from the Bayesian predictive distribution) is accepted with
//   min(1, exp((f(a') - f(a_cur)) / tau)),
// tau annealed from tau_start toward tau_end over training episodes. The final state is executed.
// With advantage_score (the default) the server scores the initial state a_pi as the margin m
// and each proposal by g(a'), the lower confidence bound of its advantage over a_pi, so a'
// replaces a_pi with probability min(1, exp((g(a') - m) / tau)).
// Choose() is the whole per-step rule: a_pi while warming up, greedy a_hat-or-a_pi in
// evaluation, the chain otherwise.
#pragma once

#include <cstdint>

#include "common/nn/rng.h"

namespace bdrl::uncertainty {

struct SelectorConfig {
  int proposals = 4;   // J per step
  float kappa = 1.0f;  // score penalty on the spread over MC samples
  // Temperatures in return units. The spec's 1 -> 0.1 accepted ~80 % of proposals on
  // FetchReach (a one-step action change moves E[G] by well under 1): docs/method.md.
  float tau_start = 0.1f;               // temperature at episode 0
  float tau_end = 0.01f;                // temperature approached late in training
  double tau_anneal_episodes = 1000.0;  // time constant of the exponential anneal
  // true: the chain runs on g(a), the lower confidence bound of a's paired advantage over a_pi
  // (g(a_pi) = 0), and evaluation takes a_hat only when g(a_hat) > 0; false: f(a) of the
  // baseline design (docs/method.md, "The selector").
  bool advantage_score = true;
  // m, in return units: a Bayesian action must beat a_pi by g(a) > m to be preferred, i.e. the
  // chain and the evaluation use g(a) - m. Default: one bin of the return support (the return
  // head's resolution; on [-50, 0] with 51 bins, one step's reward).
  float advantage_margin = 1.0f;
  // Thompson sampling (selector "thompson"): no chain; proposal 0, the episode's sampled action
  // a_omega, runs when its advantage under the same omega beats m, else a_pi. Draws nothing.
  bool greedy = false;
};

struct ChainResult {
  int state = -1;     // index of the executed proposal; -1: the initial state (the policy's)
  int accepted = 0;   // accepted proposals
  int proposals = 0;  // proposals tried
  double acceptance_rate() const {
    return proposals > 0 ? static_cast<double>(accepted) / proposals : 0.0;
  }
};

// One env step's candidate scores (UncertaintyEstimator's).
struct CandidateScores {
  float policy_score = 0.0f;                   // f(a_pi)
  float mean_score = 0.0f;                     // f(a_hat)
  float mean_advantage = 0.0f;                 // g(a_hat)
  const float* proposal_scores = nullptr;      // f(a'_j), J values
  const float* proposal_advantages = nullptr;  // g(a'_j), J values
  int num_proposals = 0;                       // J
};

// What the selector executes for one env step.
struct ActionChoice {
  static constexpr int kPolicy = -1;  // a_pi
  static constexpr int kMean = -2;    // a_hat (evaluation)
  int candidate = kPolicy;            // kPolicy, kMean or proposal j >= 0
  float acceptance = 0.0f;            // the chain's acceptance rate (0 without a chain)
  int accepted = 0, proposals = 0;    // the chain's counts
  bool bayes() const { return candidate != kPolicy; }
};

class MetropolisHastingsSelector {
 public:
  /// @throws std::invalid_argument on J < 1 or a non-positive temperature.
  explicit MetropolisHastingsSelector(const SelectorConfig& config);

  const SelectorConfig& config() const { return config_; }
  /// tau(episode) = tau_end + (tau_start - tau_end) exp(-episode / tau_anneal_episodes).
  float Temperature(int64_t episode) const;

  /// Runs the chain from the initial state's score over the J proposal scores.
  static ChainResult RunChain(float initial_score, const float* proposal_scores, int num_proposals,
                              float tau, nn::Rng& rng);

  /// The executed action. Not `active` (warming up): a_pi. Evaluation: a_hat if it scores
  /// better (g(a_hat) > m, or f(a_hat) > f(a_pi)), else a_pi. Greedy (Thompson): proposal 0 if
  /// its advantage > m, else a_pi. Otherwise the chain from a_pi
  /// over the J proposals, scored by g - m or f. Only the chain draws from `rng`.
  ActionChoice Choose(const CandidateScores& scores, bool active, bool evaluation, float tau,
                      nn::Rng& rng) const;

  /// Probability that the chain moves from score f_cur to f_new.
  static double AcceptanceProbability(float f_cur, float f_new, float tau);

 private:
  SelectorConfig config_;
};

}  // namespace bdrl::uncertainty
