// The reward classifier of the "boundary-truth" variant: the model's
// classifier away from basin boundaries, and the ground-truth labeler
// (common/labeler.h: free simulation until an attractor captures the state)
// for states in grid cells whose corners disagree (the cells of a fast grid
// classifier, common/basins/fast_classifier.h: the model's own, or for an
// adaptive model of nearest neighbours its coarse raster) and for states
// outside the model's domain (where a query would be clamped to its edge).
// All of the fast classifier's errors near the boundary go, at the cost of
// one labeling (~0.2 ms) per query in a boundary cell or out of the domain.
//
// Owns the labeler and shares the fast classifier. Not thread-safe (the
// labeler is not).
#pragma once

#include <cstdint>
#include <memory>
#include <span>

#include "common/basins/basin_classifier.h"
#include "common/basins/fast_classifier.h"
#include "common/labeler.h"

namespace attractor {

class BoundaryTruthClassifier final : public BasinClassifier {
 public:
  // The parts must share their attractor set (same names, same order).
  // base: the classifier away from the boundary cells of cells (null: cells
  // itself).
  BoundaryTruthClassifier(std::shared_ptr<const FastClassifier> cells,
                          std::unique_ptr<GroundTruthLabeler> truth,
                          std::shared_ptr<BasinClassifier> base = nullptr);

  void Classify(std::span<const double> obs, std::span<int> labels) override;
  const AttractorSet& attractors() const override { return fast_->attractors(); }

  int64_t queries() const { return queries_; }
  int64_t truth_queries() const { return truth_queries_; }  // boundary cells, out of domain

 private:
  std::shared_ptr<const FastClassifier> fast_;
  std::unique_ptr<GroundTruthLabeler> truth_;
  std::shared_ptr<BasinClassifier> base_;
  int64_t queries_ = 0;
  int64_t truth_queries_ = 0;
};

}  // namespace attractor
