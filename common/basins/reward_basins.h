// Where a training run gets its reward classifier and its ground truth: a
// basin model file given by the user, or the cached model for the system
// (built on first use by the learner and the evaluator: PrepareRewardBasins,
// common/basins/build.h; an actor only loads it). Cache: $ATTRACTOR_CACHE_DIR, else
// $XDG_CACHE_HOME/attractor-selection, else ~/.cache/attractor-selection; the
// file name carries a hash of the system spec, so other parameters never
// share a model.
#pragma once

#include <memory>
#include <string>

#include "common/basins/basin_classifier.h"
#include "common/basins/fast_classifier.h"
#include "common/config.h"
#include "common/labeler.h"

namespace attractor {

// The reward settings of an episode (EpisodeConfig::reward): "" (or
// "model"): the basin model's classifier; "boundary-truth": the model's
// classifier away from basin boundaries and the ground truth in boundary
// cells and outside the model's domain (common/basins/boundary_truth.h; fast
// and adaptive models).
inline constexpr char kRewardBoundaryTruth[] = "boundary-truth";
// Throws InputError for an unknown setting.
void ValidateReward(const std::string& reward);

struct RewardBasins {
  std::string path;                             // the model file used
  std::shared_ptr<BasinClassifier> classifier;  // the model's classifier (reward)
  std::unique_ptr<GroundTruthLabeler> truth;    // verification, with the model's attractors
  SystemPtr system;
  LabelerOptions labeler;  // the model's labeler settings
  // The model's grid classifier when it is not the reward classifier itself
  // (an adaptive model of nearest neighbours: its coarse raster); it only
  // locates boundary cells for boundary-truth. Null otherwise.
  std::shared_ptr<const FastClassifier> cells;

  // The reward classifier of a reward setting (built on first use, then
  // shared; like the labeler, not thread-safe). Throws InputError for an
  // unknown setting or boundary-truth on a model that is not a grid.
  std::shared_ptr<BasinClassifier> For(const std::string& reward);

 private:
  std::shared_ptr<BasinClassifier> boundary_truth_;
};

// Cache path of the default model for this system configuration.
std::string DefaultBasinModelPath(const SystemConfig& system);
// Loads model_path (refused if made for another system), or the cached
// default. Throws InputError (also when the cached default does not exist
// yet: PrepareRewardBasins in build.h builds it).
RewardBasins LoadRewardBasins(const SystemConfig& system, const std::string& model_path);

}  // namespace attractor
