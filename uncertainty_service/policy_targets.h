// PolicyTargets: the targets of the mechanism's variants that read the agent's own networks
// (docs/method.md, "Variants of the mechanism"), computed from a PolicySnapshot of them.
//   uncertainty.return_target critic: the return head learns the agent's bootstrapped target
//     y = clip(r + gamma min_j Q'_j(s', g', pi(s', g')), -1/(1-gamma), 0)
//     (the clip of BellmanTargets; gamma the agent's; a critic with M outputs, TQC's quantiles,
//     reads as their mean).
//   uncertainty.action_target policy: the action head learns pi(s, g').
// pi is the action the agent's own target uses: SAC and TQC the deterministic tanh(mu), TD3
// and DDPG the target actor (no target-policy noise). The snapshot's networks read inputs
// normalised with the agent's statistics, which the snapshot carries: the service's own
// normalisers draw their HER goals from another stream, so they are close but not equal.
// No LCM here; the server converts policy_snapshot_t.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/nn/mlp.h"
#include "common/nn/tensor.h"

namespace bdrl::uncertainty {

// The agent's networks as its Bellman target reads them. params: the actor's, then each
// critic's, in nn::Mlp::parameters() order (per layer W, in x out in nn::Matrix's row-major
// order, then b).
struct PolicySnapshot {
  std::string run_id;
  int64_t episode = 0;  // training episodes the agent had finished
  int64_t counter = 0;  // the agent's update count: grows from one snapshot to the next
  std::string algorithm;
  float gamma = 0.0f;
  std::vector<int> actor_sizes;   // [in, hidden..., out]
  std::vector<int> critic_sizes;  // [in + k, hidden..., outputs], every critic
  int num_critics = 0;
  std::vector<double> obs_mean, obs_std, goal_mean, goal_std;  // the agent's normalisers
  std::vector<float> params;
};

// Why a snapshot was refused (UncertaintyServer counts each kind).
enum class SnapshotProblem { kNone, kBadLayout, kNotFinite, kForeign, kStale };

// The parameter count of an MLP of these layer sizes.
int64_t MlpParameterCount(const std::vector<int>& sizes);

class PolicyTargets {
 public:
  PolicyTargets(int obs_dim, int goal_dim, int action_dim);

  // Checks s against this service's sizes, its run id ("" = any) and the counter held, without
  // changing anything; the reason in *error.
  SnapshotProblem Check(const PolicySnapshot& s, const std::string& run_id,
                        std::string* error) const;
  // Check, then adopts s. Returns the problem (kNone: adopted).
  SnapshotProblem Load(const PolicySnapshot& s, const std::string& run_id, std::string* error);
  bool ready() const { return ready_; }
  // The adopted snapshot (for checkpoints); only when ready().
  const PolicySnapshot& snapshot() const { return snapshot_; }

  // pi(s, g) for n rows of raw observations and goals into actions (n x k). One batched pass;
  // allocation-free once a batch this large has run.
  void PolicyActions(const float* obs, const float* goal, int n, float* actions);
  // y for n rows of raw next observations o_{t+1}, goals g' and rewards r(ag_{t+1}, g').
  void BootstrappedTargets(const float* next_obs, const float* goal, const float* reward, int n,
                           float* y);

 private:
  // x = [norm(o), norm(g)] with the snapshot's statistics (rl::ObservationNormalizer's rule).
  void Normalize(const float* obs, const float* goal, int n);
  // pi on the rows of inputs_ into pi_ (n x k).
  void Act(int n);

  int obs_dim_, goal_dim_, action_dim_;
  bool ready_ = false, gaussian_ = false;
  PolicySnapshot snapshot_;
  std::vector<nn::Mlp> actor_, critics_;  // actor_: 0 or 1 network
  nn::Workspace inputs_, pi_, sa_, next_q_;
};

}  // namespace bdrl::uncertainty
