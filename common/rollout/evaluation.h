// Evaluation of a policy as in the paper: rollouts of the deterministic
// policy (no exploration noise) from random initial states in the initial
// attractor's basin. Success has two meanings, both reported:
//   success          - the reward classifier said the target basin was reached;
//   verified_success - and the ground truth agrees: free simulation from the
//                      episode's final state settles on the target attractor.
// The initial states depend only on EvalConfig::seed, so successive
// evaluations of a run compare policies on the same states.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "attractor.pb.h"
#include "common/basins/basin_classifier.h"
#include "common/episode.h"
#include "common/labeler.h"
#include "common/policy/policy.h"

namespace attractor {

// Rollouts of one evaluation run as one batch, so their number is limited:
// 10^8 exhausted this machine's 24 GiB after 21 s.
inline constexpr int kMaxEvalRollouts = 100000;

struct EvalConfig {
  int rollouts = 100;      // 1..kMaxEvalRollouts
  uint64_t seed = 424242;  // base seed of the initial states
  // The truth labeler's index of the target attractor, when the labeler is
  // of another system than the reward classifier (a perturbed plant, whose
  // attractors are matched to the model's: evaluator robustness); -1: the
  // episode's `to`. An index the labeler never gives (e.g. -2: the plant has
  // no such attractor) verifies nothing.
  int verify_target = -1;
};

struct EvalResult {
  int rollouts = 0;
  double success = 0.0;           // fraction, by the reward classifier
  double verified_success = 0.0;  // fraction, confirmed by ground truth
  double mean_return = 0.0;
  double std_return = 0.0;
  double mean_control_time = 0.0;         // Phase 2 time used, time units
  double mean_impulse = 0.0;              // integral of |a| dt over Phase 2
  double max_impulse = 0.0;               // the largest of one rollout
  double limit_violation_fraction = 0.0;  // rollouts ended by leaving a state limit
  // The episode's state-limited variables, in its order, and for each the
  // largest |value| over the rollouts' Phase 2 states (observations and final).
  std::vector<std::string> limited_variables;
  std::vector<double> max_abs;
  long env_steps = 0;      // control steps taken by the rollouts
  pb::Trajectory example;  // the first rollout (for time-series figures)
};

// truth is used for verification only; reward_basins gives the reward.
// Throws InputError unless 1 <= rollouts <= kMaxEvalRollouts (naming --eval-rollouts).
void Validate(const EvalConfig& config);

EvalResult Evaluate(const Policy& policy, SystemPtr system,
                    std::shared_ptr<BasinClassifier> reward_basins, GroundTruthLabeler& truth,
                    const EpisodeConfig& episode, const EvalConfig& config,
                    IntegratorOptions integrator = {});

// Several policies under the same episode settings in one batch of
// policies.size() * rollouts environments, each policy from the same
// initial states on its own block: result i is Evaluate(*policies[i], ...)'s
// bit for bit (a state's integration and label do not depend on its batch;
// common.Evaluation.AllEqualsOneByOne), with more states per SIMD batch.
// REQUIRES: policies not empty.
std::vector<EvalResult> EvaluateAll(std::span<const Policy* const> policies, SystemPtr system,
                                    std::shared_ptr<BasinClassifier> reward_basins,
                                    GroundTruthLabeler& truth, const EpisodeConfig& episode,
                                    const EvalConfig& config, IntegratorOptions integrator = {});

}  // namespace attractor
