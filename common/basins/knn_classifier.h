// Nearest-neighbour basin classification over labeled states, in any number
// of dimensions and for any number of attractors: the classifier behind the
// `adaptive` basin model (common/basins/adaptive.h), also used while that
// model is built to find where it is least certain.
//
// States are compared in the unit box: every axis of the domain is scaled to
// [0, 1], so that a phase and a velocity weigh the same per domain width; a
// periodic axis (the phase) wraps, by copies of the states within
// kPeriodicMargin of either end (ghosts). A query takes the k nearest labeled
// states (kd-tree, Debian libnanoflann-dev) and the attractor with the largest
// sum of weights 1 / (distance + 1e-9) (the lowest index on a tie).
//
// Immutable after construction: Classify may be called from any number of
// threads at once. Owns copies of the states (as floats) and their labels.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "common/basins/basin_classifier.h"
#include "common/dynamical_system.h"

namespace attractor {

class KnnClassifier final : public BasinClassifier {
 public:
  static constexpr int kMaxNeighbors = 64;
  static constexpr double kPeriodicMargin = 0.1;  // of the period

  // What the k nearest say about a state.
  struct Vote {
    int label = kUndecided;  // the winner
    double agreement = 1.0;  // the winner's share of the weight, in (0, 1]
    double nearest = 0.0;    // unit-box distance to the nearest labeled state
  };

  // Labeled states: labels.size() observations of domain.size() values each
  // in states; labels are attractor indices (kUndecided states are left out).
  struct Labeled {
    std::span<const double> states;
    std::span<const int8_t> labels;
  };
  // The states of all parts, in order. Throws InputError on a size mismatch,
  // k outside [1, kMaxNeighbors], a label out of range, no decided state, or
  // a bad domain.
  KnnClassifier(Domain domain, std::span<const Labeled> parts, AttractorSet attractors, int k);
  // One part.
  KnnClassifier(Domain domain, std::span<const double> states, std::span<const int8_t> labels,
                AttractorSet attractors, int k);
  // The same from unit-box coordinates (as UnitPoint gives them; every value
  // in [0, 1]), e.g. those of a model file.
  static KnnClassifier FromUnitBox(Domain domain, std::span<const float> unit,
                                   std::span<const int8_t> labels, AttractorSet attractors, int k);
  ~KnnClassifier() override;
  KnnClassifier(KnnClassifier&&) noexcept;

  void Classify(std::span<const double> obs, std::span<int> labels) override;
  const AttractorSet& attractors() const override { return attractors_; }
  // One observation (domain.size() values).
  Vote VoteOf(const double* obs) const;
  int k() const { return k_; }
  size_t size() const { return decided_; }  // decided states, without ghosts

  // The stored points (the decided states, then the ghosts) in unit-box
  // coordinates (a ghost's periodic coordinate lies outside [0, 1)).
  size_t stored() const { return labels_.size(); }
  const float* UnitPoint(size_t i) const;
  int8_t LabelOf(size_t i) const { return labels_[i]; }
  // The up to k (<= kMaxNeighbors) stored points nearest to the unit-box
  // point unit, nearest first: their indices and squared distances. Returns
  // how many.
  size_t Nearest(const float* unit, int k, uint32_t* index, float* d2) const;

 private:
  struct Index;
  KnnClassifier(Domain domain, AttractorSet attractors, int k);
  // Keeps the decided states, adds the ghosts, builds the tree.
  void Store(std::vector<float> unit, std::span<const int8_t> labels);

  Domain domain_;
  AttractorSet attractors_;
  int k_;
  std::vector<int8_t> labels_;  // per stored point, ghosts included
  size_t decided_ = 0;
  std::unique_ptr<Index> index_;
};

// Observation -> unit-box coordinates (domain order; periodic axes wrapped to
// [0, 1)).
void ToUnitBox(const Domain& domain, const double* obs, float* unit);

}  // namespace attractor
