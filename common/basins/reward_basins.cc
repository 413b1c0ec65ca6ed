#include "common/basins/reward_basins.h"

#include <cstdlib>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/basins/basin_model.h"
#include "common/basins/boundary_truth.h"
#include "common/errors.h"
#include "common/proto_convert.h"

namespace attractor {

std::string DefaultBasinModelPath(const SystemConfig& system) {
  std::filesystem::path dir;
  if (const char* d = std::getenv("ATTRACTOR_CACHE_DIR"); d && *d) {
    dir = d;
  } else if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) {
    dir = std::filesystem::path(x) / "attractor-selection";
  } else {
    const char* home = std::getenv("HOME");
    dir = std::filesystem::path(home && *home ? home : ".") / ".cache" / "attractor-selection";
  }
  SystemPtr sys = BuildSystem(system);
  const Domain domain = ResolveDomain(*sys, system);
  const std::string spec = ToProto(*sys, domain).SerializeAsString();
  char name[64];
  std::snprintf(name, sizeof name, "basins-%s-%016llx.pb", sys->Name().c_str(),
                static_cast<unsigned long long>(Fnv1a64(spec)));
  return (dir / name).string();
}

RewardBasins LoadRewardBasins(const SystemConfig& system, const std::string& model_path) {
  RewardBasins r;
  r.path = model_path.empty() ? DefaultBasinModelPath(system) : model_path;
  if (model_path.empty() && !std::filesystem::exists(r.path))
    throw InputError("no basin model for this system yet ('" + r.path +
                     "'): build it first (attractor-learner --prepare-basins), or give "
                     "--basin-model FILE");
  SystemPtr sys = BuildSystem(system);
  const pb::SystemSpec expected = ToProto(*sys, ResolveDomain(*sys, system));
  const pb::BasinModel model = LoadBasinModel(r.path, &expected);
  r.classifier = MakeClassifier(model);
  if (!std::dynamic_pointer_cast<const FastClassifier>(r.classifier) &&
      ParseClassifierKind(model.classifier_kind()) == ClassifierKind::kAdaptive)
    r.cells = std::make_shared<const FastClassifier>(
        GridFromProto(model.grid()),
        std::vector<int8_t>(model.labels().begin(), model.labels().end()),
        AttractorsFromProto(model.attractors(), sys->Dim()));
  r.system = sys;
  r.labeler = LabelerFromProto(model.labeler());
  r.truth = std::make_unique<GroundTruthLabeler>(
      sys, AttractorsFromProto(model.attractors(), sys->Dim()), r.labeler);
  return r;
}

void ValidateReward(const std::string& reward) {
  if (!reward.empty() && reward != "model" && reward != kRewardBoundaryTruth)
    throw InputError("unknown reward classifier '" + reward + "' (known: model, " +
                     kRewardBoundaryTruth + ")");
}

std::shared_ptr<BasinClassifier> RewardBasins::For(const std::string& reward) {
  ValidateReward(reward);
  if (reward != kRewardBoundaryTruth) return classifier;
  if (!boundary_truth_) {
    auto fast = std::dynamic_pointer_cast<const FastClassifier>(classifier);
    if (!fast && !cells)
      throw InputError("reward " + std::string(kRewardBoundaryTruth) +
                       " needs a grid (fast) or adaptive basin model; '" + path +
                       "' is another kind");
    auto truth = std::make_unique<GroundTruthLabeler>(system, classifier->attractors(), labeler);
    boundary_truth_ =
        fast ? std::make_shared<BoundaryTruthClassifier>(fast, std::move(truth))
             : std::make_shared<BoundaryTruthClassifier>(cells, std::move(truth), classifier);
  }
  return boundary_truth_;
}

}  // namespace attractor
