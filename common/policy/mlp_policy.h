// A network policy for rollouts: a copy of an actor MLP's parameters plus the
// observation scaling both training and acting use. Observations are mapped
// to [-1, 1] per coordinate by the sampling domain (s' = 2 (s - lo) / (hi - lo)
// - 1) before the network sees them: raw Duffing states (|v| up to 15) would
// saturate the tanh output at initialization.
//
// Ownership: owns its copy of the network. Not thread-safe (Act reuses the
// network's workspace): one MlpPolicy per thread.
#pragma once

#include <span>
#include <vector>

#include "common/dynamical_system.h"
#include "common/policy/mlp.h"
#include "common/policy/policy.h"

namespace attractor {

class ObservationScaler {
 public:
  explicit ObservationScaler(const Domain& domain);
  int dim() const { return static_cast<int>(lo_.size()); }
  // obs: n observations of dim() values; out: dim() x n.
  void Scale(std::span<const double> obs, Matrix<Scalar>* out) const;
  void Scale(std::span<const double> obs, Scalar* out) const;  // one observation

 private:
  std::vector<double> lo_, inv_half_width_;
};

class MlpPolicy final : public Policy {
 public:
  MlpPolicy(const Mlp& network, ObservationScaler scaler) : net_(network), scaler_(scaler) {}
  void Act(std::span<const double> obs, int obs_dim, std::span<double> actions) const override;
  // Replaces the parameters (same shape) with those of network.
  void Assign(const Mlp& network) { net_.params() = network.params(); }
  const Mlp& network() const { return net_; }

 private:
  mutable Mlp net_;
  ObservationScaler scaler_;
  mutable Matrix<Scalar> x_;
};

}  // namespace attractor
