// Ground-truth basin labels by free simulation: a state is followed period by
// period on the stroboscopic map until it is captured by a known attractor (its
// stroboscopic point stays within capture_radius of the attractor's points and
// moves closer, for capture_periods consecutive periods) or the horizon passes
// (kUndecided). Captured states leave the batch at once (early exit). An
// autonomous system is sampled once per SamplingPeriod() instead.
#pragma once

#include <span>
#include <vector>

#include "common/attractors.h"
#include "common/basins/basin_classifier.h"
#include "common/integrator.h"

namespace attractor {

struct LabelerOptions {
  double horizon = 1000.0;      // max free-simulation time per state
  double capture_radius = 0.5;  // distance to an attractor's stroboscopic point
  int capture_periods = 3;      // consecutive captured, contracting periods needed
  int batch = 512;              // states integrated together
  // Labels need the basin, not a precise state: looser than the episode
  // default (measured: no label changes against a 1e-11 reference on 2000
  // random states, at 2.5x the speed; README).
  IntegratorOptions integrator{.method = "dp5-per-state", .rtol = 1e-6, .atol = 1e-6};
};

void Validate(const LabelerOptions& options);

struct Label {
  int attractor = kUndecided;  // index into the AttractorSet
  double time = 0.0;           // simulated time until the decision
};

class GroundTruthLabeler final : public BasinClassifier {
 public:
  // Throws InputError on bad options or an empty attractor set. The capture
  // radius is capped at a tenth of the distance between the closest points of
  // two different attractors.
  GroundTruthLabeler(SystemPtr system, AttractorSet attractors, LabelerOptions options = {});

  // obs: n observations [x..., phi]; out: n labels.
  void Label(std::span<const double> obs, std::span<attractor::Label> out);
  void Classify(std::span<const double> obs, std::span<int> labels) override;
  const AttractorSet& attractors() const override { return attractors_; }
  double capture_radius() const { return radius_; }

 private:
  void LabelChunk(std::span<const double> obs, std::span<attractor::Label> out);

  SystemPtr system_;
  AttractorSet attractors_;
  LabelerOptions options_;
  double radius_;
  BatchIntegrator integrator_;
};

}  // namespace attractor
