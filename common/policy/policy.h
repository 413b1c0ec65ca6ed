// A deterministic control policy: for each observation [x..., phi], a
// normalized action in [-1, 1]; the environment applies bound * action
// (clipped to [-F, F]). Implementations: neural-network policies (learner/),
// constant or scripted policies in tests and tools.
#pragma once

#include <span>

namespace attractor {

class Policy {
 public:
  virtual ~Policy() = default;
  // actions[i] for observation i; obs holds actions.size() * obs_dim values.
  // Thread safety: Act may be called concurrently only if the implementation
  // says so; the learner's policies are immutable snapshots and say so.
  virtual void Act(std::span<const double> obs, int obs_dim, std::span<double> actions) const = 0;
};

// The same action everywhere (tests, baselines, the `episode` tool).
class ConstantPolicy final : public Policy {
 public:
  explicit ConstantPolicy(double action) : action_(action) {}
  void Act(std::span<const double>, int, std::span<double> actions) const override {
    for (double& a : actions) a = action_;
  }

 private:
  double action_;
};

}  // namespace attractor
