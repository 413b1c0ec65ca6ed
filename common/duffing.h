// The harmonically forced, hardening Duffing oscillator of the paper:
//   x'' + delta x' + alpha x + beta x^3 = gamma cos(phi) + u,  phi = omega t + phi0.
// State [x, v = x']; observation [x, v, phi]. gamma is the forcing amplitude.
#pragma once

#include <map>
#include <string>

#include "common/dynamical_system.h"

namespace attractor {

class Duffing final : public DynamicalSystem {
 public:
  // Paper defaults: delta 0.1, alpha 1, beta 0.04, gamma 1, omega 1.4.
  // Overrides by parameter name; throws InputError on an unknown name or a
  // non-finite value, or omega <= 0.
  explicit Duffing(const std::map<std::string, double>& overrides = {});

  std::string Name() const override { return "duffing"; }
  int Dim() const override { return 2; }
  std::vector<std::string> Variables() const override { return {"x", "v"}; }
  double ForcingFrequency() const override { return omega_; }
  const std::vector<Param>& Params() const override { return params_; }
  // x in [-10, 10], x' in [-15, 15], phi in [0, 2 pi): the paper's grid box.
  Domain DefaultDomain() const override;
  void Rhs(int n, const double* x, const double* u, const double* cos_phi, const double* sin_phi,
           const double* scale, double* dxdt) const override;

  double delta() const { return delta_; }
  double alpha() const { return alpha_; }
  double beta() const { return beta_; }
  double gamma() const { return gamma_; }

 private:
  std::vector<Param> params_;
  double delta_, alpha_, beta_, gamma_, omega_;
};

}  // namespace attractor
