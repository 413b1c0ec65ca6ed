// In-memory fakes for unit tests and benchmarks of pure logic (the one place
// they live). Real classifiers are tested against real simulation elsewhere.
#pragma once

#include <functional>
#include <span>

#include "common/basins/basin_classifier.h"

namespace attractor::testing {

// Labels by a user function of the observation; attractors from the caller.
class FunctionClassifier final : public BasinClassifier {
 public:
  FunctionClassifier(AttractorSet set, std::function<int(std::span<const double>)> f, int obs_dim)
      : set_(std::move(set)), f_(std::move(f)), obs_dim_(obs_dim) {}
  void Classify(std::span<const double> obs, std::span<int> labels) override {
    ++calls_;
    for (size_t i = 0; i < labels.size(); ++i) labels[i] = f_(obs.subspan(i * obs_dim_, obs_dim_));
  }
  const AttractorSet& attractors() const override { return set_; }
  long calls() const { return calls_; }

 private:
  AttractorSet set_;
  std::function<int(std::span<const double>)> f_;
  int obs_dim_;
  long calls_ = 0;
};

// Two named attractors without orbit data (for classifiers that never need it).
inline AttractorSet TwoNamedAttractors() {
  AttractorSet s;
  s.attractors.resize(2);
  s.attractors[0].name = "SA";
  s.attractors[1].name = "LA";
  s.attractors[0].points = {{-1.0, 0.0}};
  s.attractors[1].points = {{3.0, 7.0}};
  return s;
}

}  // namespace attractor::testing
