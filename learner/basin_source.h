// Where a training run gets its reward classifier and its ground truth: a
// basin model file given by the user, or the cached model for the system
// (built on first use, as `attractor-evaluator basins build` would, with
// progress on stderr). Cache: $ATTRACTOR_CACHE_DIR, else
// $XDG_CACHE_HOME/attractor-selection, else ~/.cache/attractor-selection; the
// file name carries a hash of the system spec, so other parameters never
// share a model.
#pragma once

#include <memory>
#include <string>

#include "common/basin_classifier.h"
#include "common/config.h"
#include "common/labeler.h"

namespace attractor {

struct RewardBasins {
  std::string path;                            // the model file used
  std::shared_ptr<BasinClassifier> classifier;  // the model's classifier (reward)
  std::unique_ptr<GroundTruthLabeler> truth;    // verification, with the model's attractors
};

// Cache path of the default model for this system configuration.
std::string DefaultBasinModelPath(const SystemConfig& system);
// Loads model_path (refused if made for another system), or the cached
// default, building it first if missing. Throws InputError.
RewardBasins LoadRewardBasins(const SystemConfig& system, const std::string& model_path);

}  // namespace attractor
