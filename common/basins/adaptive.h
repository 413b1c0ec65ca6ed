// Adaptive sampling of basins (`basins build --method adaptive`): label a
// small space-filling sample, then, batch by batch, the states where the
// nearest-neighbour classifier of the labels so far is least certain, until
// its accuracy on held-back labeled states reaches a target or the label
// budget is spent.
//
// The algorithm (deterministic for a seed and labeler; `basins build`'s
// trajectory states are integrated in one batch per thread, so there the
// result also depends, at the integrator's tolerance, on --threads):
// 1. held_out uniform random states are labeled and never learned from (nor
//    their trajectories' states): they estimate the classifier's accuracy
//    (95% Wilson interval) after each batch.
// 2. initial states of a randomly shifted Halton sequence (space-filling) are
//    labeled.
// 3. Each batch: every labeled state and each of its kPairNeighbors nearest
//    labeled states with another label form a pair across a basin boundary;
//    the state between them (at a uniform fraction in [0.25, 0.75] of the way,
//    plus a Gaussian offset of a quarter of the pair's length on every axis,
//    which spreads the batch along the boundary) is where the classifier's
//    vote is split. The longest pairs go first (the widest uncertain band),
//    each pair once; a fraction explore of every batch is further Halton
//    states instead, which find basin pieces no pair touches yet.
// 4. Stop when the lower end of the held-out accuracy's 95% interval reaches
//    target_accuracy (after the initial sample at least), or the labels
//    (held-out included) reach max_labels. The lower end, not the estimate:
//    with 1,000 held-out states the estimate is within about 0.4 points, and
//    a build that stopped at an estimate of 0.997 measured 99.50% (Duffing).
// Distances are those of the unit box (knn_classifier.h).
//
// Pure logic: the labels come from a callback (the ground truth in
// `basins build`, a formula in the unit tests), so this file never simulates.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "common/attractors.h"
#include "common/dynamical_system.h"

namespace attractor {

struct AdaptiveOptions {
  int initial = 2000;              // space-filling sample
  int batch = 2000;                // labels per batch
  int max_labels = 25000;          // all labels, held-out ones included
  double target_accuracy = 0.997;  // in (0, 1); of the interval's lower end
  int held_out = 1000;
  int k = 1;             // neighbours voting in the classifier
  double explore = 0.1;  // share of a batch drawn space-filling, in [0, 1]
  uint64_t seed = 1;
};
inline constexpr int kPairNeighbors = 8;
// Each label brings up to ~60 trajectory states (build.h): 1 million labels
// hold ~1.5 GB of states while the model is built.
inline constexpr int kMaxAdaptiveLabels = 1000000;

// Throws InputError (one line) on options out of range: initial or batch
// < 1, held_out < 1, max_labels below held_out + initial or above
// kMaxAdaptiveLabels, target_accuracy outside (0, 1), explore outside [0, 1],
// k outside [1, KnnClassifier::kMaxNeighbors].
void Validate(const AdaptiveOptions& options);

// Labels states (ObsDim() values each) into out (one label per state:
// attractor index or kUndecided), and may add further labeled states that
// the same simulations passed through (path_states, path_labels: the
// trajectory of a state is in its basin); these are learned from but are not
// labels. Returns false when stopped (interrupt): the sampling then stops
// and returns what it has.
struct LabeledStates {
  std::vector<int8_t> labels;  // one per state given
  std::vector<double> path_states;
  std::vector<int8_t> path_labels;
};
using StateLabeler = std::function<bool(std::span<const double> states, LabeledStates& out)>;

// After each batch (and after the initial sample).
struct AdaptiveRound {
  uint64_t labels = 0;  // labels so far, held-out ones included
  int correct = 0;      // held-out states the classifier got right
  int held_out = 0;
  double estimated_accuracy = 0.0;
  double ci_lo = 0.0, ci_hi = 1.0;  // 95% Wilson interval
};

struct AdaptiveSample {
  std::vector<double> states;  // the labeled states, ObsDim() values each
  std::vector<int8_t> labels;
  std::vector<double> path_states;  // states on their trajectories
  std::vector<int8_t> path_labels;
  std::vector<double> held_out_states;
  std::vector<int8_t> held_out_labels;
  std::vector<AdaptiveRound> rounds;
  bool complete = false;  // false: the labeler was stopped
  bool reached_target = false;
};

// The adaptive sample of domain's basins (attractors: the classes; label:
// the oracle). on_round (may be empty) is called after every round.
AdaptiveSample SampleAdaptively(const Domain& domain, const AttractorSet& attractors,
                                const AdaptiveOptions& options, const StateLabeler& label,
                                const std::function<void(const AdaptiveRound&)>& on_round = {});

// The classifier of a sample: its labeled states and their paths.
class KnnClassifier;
KnnClassifier Classifier(const Domain& domain, const AttractorSet& attractors,
                         const AdaptiveSample& sample, int k);

// Point i (i >= 0) of the randomly shifted Halton sequence of seed in domain
// (first primes as bases, one per axis; shift uniform per axis from seed).
void HaltonState(const Domain& domain, uint64_t seed, uint64_t i, double* state);

}  // namespace attractor
