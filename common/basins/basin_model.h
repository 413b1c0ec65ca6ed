// The basin model file (pb::BasinModel) and the partial-grid file
// (pb::PartialGrid) of `basins build`, the classifiers a model makes, and
// their accuracy against the ground truth.
//
// Files are written atomically (common/atomic_file.h) and carry a content
// hash: FNV-1a 64 of the serialized message with content_hash cleared, as 8
// bytes big-endian. Readers refuse, with an InputError naming the file and the
// reason, a file that does not parse, has another schema version, fails its
// hash (truncated or corrupted), is inconsistent (labels vs grid), or was made
// for another system or other parameters.
// Stateless functions; safe from any thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "attractor.pb.h"
#include "common/attractors.h"
#include "common/basins/basin_classifier.h"
#include "common/basins/basin_grid.h"
#include "common/labeler.h"

namespace attractor {

inline constexpr uint32_t kBasinModelSchema = 1;
inline constexpr uint32_t kPartialGridSchema = 1;

// Kinds of classifier a model makes.
enum class ClassifierKind { kFast, kTruth, kSvm, kAdaptive };
// Throws InputError naming the known kinds.
ClassifierKind ParseClassifierKind(const std::string& name);
std::string ClassifierKindName(ClassifierKind kind);

std::vector<pb::Attractor> ToProto(const AttractorSet& set);
AttractorSet AttractorsFromProto(const google::protobuf::RepeatedPtrField<pb::Attractor>& list,
                                 int dim);

pb::LabelerSpec ToProto(const LabelerOptions& labeler, const DiscoveryOptions& discovery);
LabelerOptions LabelerFromProto(const pb::LabelerSpec& spec);

// Sets the content hash and writes the model atomically.
void SaveBasinModel(const std::string& path, pb::BasinModel model);
// Reads and checks a model (see above). expected: the system the caller
// works with; nullptr skips that check.
pb::BasinModel LoadBasinModel(const std::string& path, const pb::SystemSpec* expected);

// The hash identifying what a partial grid is for (its system, grid, labeler,
// chunk and adaptive settings; labels and done are not part of it).
std::string PartialSpecHash(const pb::PartialGrid& partial);
void SavePartialGrid(const std::string& path, pb::PartialGrid partial);
// Reads a partial grid and checks its hash; throws InputError when it is
// corrupted or made for another system (naming the parameter), grid, labeler
// settings or chunk size (compared with expected, whose labels are ignored).
pb::PartialGrid LoadPartialGrid(const std::string& path, const pb::PartialGrid& expected);

// The classifier a model describes: kFast from its grid (refined where the
// model says so), kTruth a GroundTruthLabeler with the model's attractors and
// labeler settings, kSvm an SvmClassifier of the model's svm field.
std::unique_ptr<BasinClassifier> MakeClassifier(const pb::BasinModel& model);

// The cells "near the boundary" of a model refers to: those with mixed
// corner labels in its grid; for an adaptive model of up to 3 observation
// dimensions, in a grid of kBoundaryCellsPerAxis points per axis labeled by
// classifier (the same cells as a 50^d grid model's), since its raster is
// finer.
inline constexpr int kBoundaryCellsPerAxis = 50;
class FastClassifier;
FastClassifier BoundaryCells(const pb::BasinModel& model, BasinClassifier& classifier);

struct Accuracy {
  int samples = 0;
  int correct = 0;
  double accuracy() const { return samples > 0 ? static_cast<double>(correct) / samples : 0.0; }
};
struct AccuracyReport {
  Accuracy random;               // uniform random states of the grid domain
  Accuracy boundary;             // random states whose grid cell has mixed corner labels
  double latency_ns = 0.0;       // mean time of one single-observation Classify call
  uint64_t undecided_truth = 0;  // samples the ground truth left undecided
};
// Compares classifier with the ground truth (labeler settings of the model,
// threads workers) on samples fresh random states of each kind, drawn from
// seed. Boundary states are found by rejection from BoundaryCells.
AccuracyReport MeasureAccuracy(const pb::BasinModel& model, BasinClassifier& classifier,
                               int samples, uint64_t seed, int threads);

}  // namespace attractor
