// The `svm` basin classifier: an RBF-kernel C-SVM (libsvm) trained on the
// labeled grid, as in the paper. Features of an observation [x..., phi]: each
// non-periodic axis scaled linearly to [-1, 1] over the grid domain, each
// periodic axis (the phase) as the pair (cos, sin) of its angle, so the
// classifier is continuous across the wrap. C and gamma are chosen by a grid
// search, each candidate trained on a random subsample of the grid points
// (search_points) and scored on a disjoint held-out subsample; the final model
// is trained on a larger random subsample (train_points, which includes the
// search subsample and excludes the held-out one) with the best pair. Undecided grid points are left out.
//
// The model is stored as libsvm's own model file text (pb::SvmModel).
// SvmClassifier is immutable after construction: Classify may be called from
// any number of threads at once. It owns its libsvm model.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "attractor.pb.h"
#include "common/basin_classifier.h"
#include "evaluator/basin_grid.h"

struct svm_model;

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
  ~SvmClassifier() override;
  SvmClassifier(const SvmClassifier&) = delete;
  SvmClassifier& operator=(const SvmClassifier&) = delete;

  void Classify(std::span<const double> obs, std::span<int> labels) override;
  const AttractorSet& attractors() const override { return attractors_; }
  int ClassifyOne(const double* obs) const;
  int support_vectors() const;

 private:
  GridSpec grid_;
  AttractorSet attractors_;
  int features_;
  svm_model* model_ = nullptr;
  // Two-class fast path: dense support vectors (features_ each), their
  // coefficients, rho and gamma of the decision function
  // sum_i coef_i exp(-gamma |sv_i - x|^2) - rho (> 0: label_[0], else label_[1]).
  bool binary_ = false;
  std::vector<double> sv_, coef_;
  double rho_ = 0.0, gamma_ = 0.0;
  int label_[2] = {0, 0};
};

}  // namespace attractor
