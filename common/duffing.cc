#include "common/duffing.h"

#include <cmath>

#include "common/errors.h"

namespace attractor {

Duffing::Duffing(const std::map<std::string, double>& overrides) {
  params_ = {
      {"delta", 0.1, "linear damping"},
      {"alpha", 1.0, "linear stiffness"},
      {"beta", 0.04, "cubic (hardening) stiffness"},
      {"gamma", 1.0, "forcing amplitude"},
      {"omega", 1.4, "forcing angular frequency (rad per time unit), > 0"},
  };
  for (const auto& [name, value] : overrides) {
    Param* found = nullptr;
    for (auto& p : params_)
      if (p.name == name) found = &p;
    if (!found)
      throw InputError("unknown duffing parameter '" + name +
                       "' (known: delta, alpha, beta, gamma, omega)");
    if (!std::isfinite(value))
      throw InputError("duffing parameter '" + name + "' must be finite");
    found->value = value;
  }
  delta_ = params_[0].value;
  alpha_ = params_[1].value;
  beta_ = params_[2].value;
  gamma_ = params_[3].value;
  omega_ = params_[4].value;
  if (!(omega_ > 0.0)) throw InputError("duffing parameter 'omega' must be > 0");
}

Domain Duffing::DefaultDomain() const {
  return {{"x", -10.0, 10.0, false}, {"v", -15.0, 15.0, false}, {"phi", 0.0, 2.0 * M_PI, true}};
}

void Duffing::Rhs(int n, const double* x, const double* u, const double* cos_phi,
                  const double* /*sin_phi*/, const double* scale, double* dxdt) const {
  for (int i = 0; i < n; ++i) {
    const double p = x[2 * i];
    const double v = x[2 * i + 1];
    const double acc = -delta_ * v - (alpha_ + beta_ * p * p) * p + gamma_ * cos_phi[i] + u[i];
    dxdt[2 * i] = scale[i] * v;
    dxdt[2 * i + 1] = scale[i] * acc;
  }
}

}  // namespace attractor
