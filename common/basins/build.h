// Building a basin model: the one function behind `attractor-evaluator basins
// build`, the learner's and actors' cached model (reward_basins.h) and
// deploy/train. Discovers the attractors, labels a grid with the ground truth
// (resumable), refines boundary cells (fast) or fits an SVM (svm), measures
// the classifier against the ground truth and writes the model file
// (basin_model.h) atomically.
#pragma once

#include <atomic>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "common/basins/adaptive.h"
#include "common/basins/basin_grid.h"
#include "common/basins/basin_model.h"
#include "common/basins/reward_basins.h"
#include "common/basins/svm_classifier.h"
#include "common/config.h"

namespace attractor {

struct BasinBuildOptions {
  SystemConfig system;
  std::string out_path;
  // "N" (every axis), "N1,N2,...", or "auto": 50 per axis up to 3
  // observation dimensions; beyond, a full 50^d grid is out of reach (50^5 =
  // 312 million labels) and auto is the largest N with N^d <= 200,000 (its
  // accuracy, measured and printed, says what that costs). A grid of more
  // than 20 million points is refused.
  std::string grid = "auto";
  std::vector<std::string> domain;  // "NAME=LO:HI" overrides
  std::string classifier = "fast";  // fast, svm or truth (method grid)
  // "grid": label a full grid (then refine it or fit an SVM); "adaptive":
  // adaptive sampling (adaptive.h) with the settings below; the grid option
  // is then unused.
  std::string method = "grid";
  // max_labels 0: auto (25,000 up to 3 observation dimensions, 100,000 beyond).
  AdaptiveOptions adaptive{.max_labels = 0};
  // States kept from each labeled trajectory: path_samples_per_period per
  // forcing (or sampling) period over its first path_periods periods, those
  // inside the domain (0: none; -1: auto, 64 up to 3 observation dimensions,
  // 4 beyond, where each state costs more memory and query time).
  int path_samples_per_period = -1;
  int path_periods = 2;
  int threads = 2;
  int check_samples = 2000;  // random and near-boundary states in the accuracy check
  uint64_t seed = 1;
  int chunk = 4096;
  // fast: boundary cells refined this many times per axis (1: none), their
  // new points labeled by the ground truth (grid_refinement.h).
  // 0: auto, 2 up to 3 observation dimensions, 1 (none) beyond.
  int refine = 0;
  // svm: training subsample and hyperparameter search (svm_classifier.h).
  SvmFitOptions svm;
  bool progress = true;
  // Not owned; may be null.
  const std::atomic<bool>* stop = nullptr;
  // Tests: stop (as on *stop) after this many chunks; < 0: never.
  int64_t max_chunks = -1;
};

// Builds the model of options: progress on err, the figures (labels, refined
// points, accuracy with 95% intervals, latency) on out, the model to
// options.out_path. While labeling, the partial grid is saved to out_path +
// ".partial" every few seconds; a rerun with the same options continues it (a
// partial for other options is refused). When *stop becomes set, labeling
// stops between chunks, the partial grid is saved and 130 is returned (after a
// message on err); 0 otherwise. Labels use the labeler's integrator tolerances
// (LabelerOptions, looser than the episode's) unless the integrator options
// were changed from their defaults. Throws InputError on bad options.
int BuildBasinModel(const BasinBuildOptions& options, std::ostream& out, std::ostream& err);

// LoadRewardBasins (reward_basins.h), building the cached default model of
// the system first if it does not exist (progress on stderr; Ctrl-C keeps the
// labels for a rerun). Throws InputError.
RewardBasins PrepareRewardBasins(const SystemConfig& system, const std::string& model_path);

// The ground-truth labeler's integrator options: its own defaults (looser
// than the episode's, labeler.h), except where the user changed a setting.
IntegratorOptions LabelerIntegrator(const IntegratorOptions& given);

// "N" (every axis) or "N1,N2,...": one size per axis. Throws InputError.
std::vector<int> ParseGridSizes(const std::string& text, size_t axes);
// "50x50x50".
std::string SizesText(const GridSpec& grid);

// 95% Wilson score interval of a binomial proportion k / n (n > 0).
struct ProportionInterval {
  double lo = 0.0;
  double hi = 1.0;
};
ProportionInterval WilsonInterval(int k, int n, double z = 1.959963984540054);
// "0.9966 (1993/2000, 95% CI [0.9928, 0.9984])".
std::string AccuracyText(const Accuracy& a);

}  // namespace attractor
