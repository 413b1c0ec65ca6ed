// The target-basin test behind the reward: which attractor's basin an
// observation (ObsDim() values: [x..., phi], or [x...] if autonomous) lies in. Implementations: the
// ground-truth labeler (common/labeler.h) and, later, trained classifiers.
#pragma once

#include <span>

#include "common/attractors.h"

namespace attractor {

inline constexpr int kUndecided = -1;

class BasinClassifier {
 public:
  virtual ~BasinClassifier() = default;
  // labels[i] = index into attractors() of the basin holding observation i
  // (obs holds labels.size() * ObsDim() values), or kUndecided.
  // Not thread-safe unless an implementation says so.
  virtual void Classify(std::span<const double> obs, std::span<int> labels) = 0;
  virtual const AttractorSet& attractors() const = 0;
};

}  // namespace attractor
