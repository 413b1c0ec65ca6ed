// The `svm` basin classifier: an RBF-kernel C-SVM (libsvm) trained on the
// labeled grid, as in the paper. Features of an observation [x..., phi]: each
// non-periodic axis scaled linearly to [-1, 1] over the grid domain, each
// periodic axis (the phase) as the pair (cos, sin) of its angle, so the
// classifier is continuous across the wrap. C and gamma are chosen by a grid
// search, each candidate trained on a random subsample of the grid points
// (search_points) and scored on a disjoint held-out subsample; the final model
// is trained on a larger random subsample (train_points, which includes the
// search subsample and excludes the held-out one) with the best pair. Undecided grid points are
// left out.
//
// The model is stored as libsvm's own model file text (pb::SvmModel). FitSvm
// (svm_fit.cc, target attractor_basin_build) trains with libsvm;
// SvmClassifier reads the text and evaluates libsvm's decision function
// itself, so that classifying needs no libsvm (an actor does not link it).
// SvmClassifier is immutable after construction: Classify may be called from
// any number of threads at once.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "attractor.pb.h"
#include "common/basins/basin_classifier.h"
#include "common/basins/basin_grid.h"

namespace attractor {

struct SvmFitOptions {
  int train_points = 40000;      // random grid points the final model trains on
  int search_points = 8000;      // the first of them, to train each (C, gamma) candidate on
  int validation_points = 4000;  // further, disjoint points to choose C and gamma
  std::vector<double> c_values{10, 100, 1000};
  std::vector<double> gamma_values{10, 30, 100};  // in the scaled feature space
  uint64_t seed = 1;
  double cache_mb = 200;  // libsvm kernel cache
};

// Throws InputError on bad options (sizes, non-positive C or gamma).
void Validate(const SvmFitOptions& options);
// Throws InputError on bad options or fewer than 2 labeled points.
pb::SvmModel FitSvm(const GridSpec& grid, std::span<const int8_t> labels,
                    const SvmFitOptions& options);

// Number of features of an observation of grid's axes.
int SvmFeatures(const GridSpec& grid);
// Features of one observation (SvmFeatures(grid) values into out).
void SvmFeaturesOf(const GridSpec& grid, const double* obs, double* out);

class SvmClassifier final : public BasinClassifier {
 public:
  // grid: the domain the features are scaled over. Throws InputError when the
  // model text does not load or does not fit the grid and attractors.
  SvmClassifier(const pb::SvmModel& model, GridSpec grid, AttractorSet attractors);

  void Classify(std::span<const double> obs, std::span<int> labels) override;
  const AttractorSet& attractors() const override { return attractors_; }
  int ClassifyOne(const double* obs) const;
  int support_vectors() const;

 private:
  GridSpec grid_;
  AttractorSet attractors_;
  int features_;
  // libsvm's decision function of an RBF C-SVC: the support vectors (dense,
  // features_ each, grouped by class: per_class_ of them from start_), the
  // one-vs-one coefficients (classes - 1 rows), rho per class pair, gamma.
  static constexpr int kMaxFeatures = 16;
  std::vector<int> labels_, per_class_, start_;
  std::vector<std::vector<double>> coef_;
  std::vector<double> sv_, rho_;
  double gamma_ = 0.0;
};

}  // namespace attractor
