// The CEM policy fit of the paper: MSE regression of the policy (3-64-64-1,
// ReLU, tanh out) on elite (s, a / F) pairs with Adam (lr 1e-3) and minibatches
// of 128, shuffled each epoch with a seeded attractor::Rng.
//
// Default length: 10 epochs (passes over the elite set). One episode's elite
// set is ~1,900 pairs (30 trajectories x up to 80 steps x 0.8), i.e. 15
// minibatches per pass and 150 Adam steps per fit; the fit warm-starts from
// the current policy each episode, so a few passes suffice, and 10 passes keep a
// fit within the 20 ms budget (tests/bench BM_CemFit). The last minibatch of a
// pass may be smaller. A step whose loss or gradient is not finite is skipped
// and counted (parameters unchanged).
//
// Thread safety: none; the caller owns the policy, optimizer and Rng.
#pragma once

#include <cstdint>
#include <vector>

#include "common/policy/mlp.h"
#include "common/policy/scalar.h"
#include "common/rng.h"
#include "learner/adam.h"

namespace attractor::learner {

struct CemFitOptions {
  int epochs = 10;  // passes over the elite set
  int minibatch = 128;
};

struct CemFitResult {
  double first_epoch_mse = 0.0;  // mean minibatch loss during the first pass
  double last_epoch_mse = 0.0;   // ... during the last pass
  int64_t steps = 0;             // Adam steps taken
  int64_t refused = 0;           // steps skipped for non-finite loss/gradient
};

// The paper's CEM policy network: obs_dim-64-64-1 (3-64-64-1 for Duffing),
// tanh output.
inline std::vector<int> CemPolicySizes(int obs_dim = 3) { return {obs_dim, 64, 64, 1}; }

// states: input_size x n, targets: 1 x n (a / F in [-1, 1]); n >= 1. Fits
// *policy in place with *adam (which keeps its state across calls). Throws
// std::invalid_argument on shape mismatches.
template <typename T>
CemFitResult FitCemPolicy(const Matrix<T>& states, const Matrix<T>& targets,
                          const CemFitOptions& options, BasicMlp<T>* policy, BasicAdam<T>* adam,
                          Rng* rng);

}  // namespace attractor::learner
