#include "common/policy/mlp_policy.h"

#include <stdexcept>

namespace attractor {

ObservationScaler::ObservationScaler(const Domain& domain) {
  for (const auto& iv : domain) {
    lo_.push_back(iv.lo);
    inv_half_width_.push_back(2.0 / (iv.hi - iv.lo));
  }
}

void ObservationScaler::Scale(std::span<const double> obs, Scalar* out) const {
  for (size_t j = 0; j < lo_.size(); ++j)
    out[j] = static_cast<Scalar>((obs[j] - lo_[j]) * inv_half_width_[j] - 1.0);
}

void ObservationScaler::Scale(std::span<const double> obs, Matrix<Scalar>* out) const {
  const int d = dim();
  const Eigen::Index n = static_cast<Eigen::Index>(obs.size()) / d;
  out->resize(d, n);
  for (Eigen::Index i = 0; i < n; ++i) Scale(obs.subspan(i * d, d), out->col(i).data());
}

void MlpPolicy::Act(std::span<const double> obs, int obs_dim, std::span<double> actions) const {
  if (obs_dim != scaler_.dim() || obs.size() != actions.size() * obs_dim)
    throw std::invalid_argument("MlpPolicy::Act: observation size mismatch");
  scaler_.Scale(obs, &x_);
  const auto& y = net_.Forward(x_);
  for (size_t i = 0; i < actions.size(); ++i) actions[i] = y(0, static_cast<Eigen::Index>(i));
}

}  // namespace attractor
