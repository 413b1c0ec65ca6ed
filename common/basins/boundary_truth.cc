#include "common/basins/boundary_truth.h"

#include <vector>

#include "common/errors.h"

namespace attractor {

BoundaryTruthClassifier::BoundaryTruthClassifier(std::shared_ptr<const FastClassifier> cells,
                                                 std::unique_ptr<GroundTruthLabeler> truth,
                                                 std::shared_ptr<BasinClassifier> base)
    : fast_(std::move(cells)), truth_(std::move(truth)), base_(std::move(base)) {
  if (!fast_ || !truth_) throw InputError("boundary-truth classifier: missing part");
  if (fast_->attractors().Names() != truth_->attractors().Names() ||
      (base_ && base_->attractors().Names() != truth_->attractors().Names()))
    throw InputError("boundary-truth classifier: the grid and the labeler know other attractors");
}

void BoundaryTruthClassifier::Classify(std::span<const double> obs, std::span<int> labels) {
  const size_t d = static_cast<size_t>(fast_->axes());
  // The boundary states go to the labeler together (it batches).
  std::vector<double> hard;
  std::vector<size_t> where;
  for (size_t i = 0; i < labels.size(); ++i) {
    const double* o = obs.data() + i * d;
    if (fast_->OnBoundary(o) || fast_->OutsideDomain(o)) {
      hard.insert(hard.end(), o, o + d);
      where.push_back(i);
    } else if (base_) {
      base_->Classify(std::span<const double>(o, d), labels.subspan(i, 1));
    } else {
      labels[i] = fast_->ClassifyOne(o);
    }
  }
  queries_ += static_cast<int64_t>(labels.size());
  if (where.empty()) return;
  std::vector<int> truth(where.size());
  truth_->Classify(hard, truth);
  for (size_t k = 0; k < where.size(); ++k) labels[where[k]] = truth[k];
  truth_queries_ += static_cast<int64_t>(where.size());
}

}  // namespace attractor
