// A periodically forced dynamical system with one scalar control input:
//   dx/dt = f(x, u, phi),  phi = omega * t + phi0 (mod 2 pi),
// where x is the continuous state (dimension Dim()) and phi the forcing phase.
// The observation an agent sees is [x..., phi]: Dim() + 1 values.
//
// A system is an immutable model: construct it with its parameters, then share
// it (const) between any number of integrators and threads.
// Units: time in the system's own time units, phases in radians.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace attractor {

// A named scalar parameter of a system (for Duffing: delta, alpha, ...).
struct Param {
  std::string name;
  double value = 0.0;
  std::string doc;
};

// A closed interval [lo, hi] of one observation coordinate. A periodic
// coordinate (the phase) is the half-open [lo, hi).
struct Interval {
  std::string name;
  double lo = 0.0;
  double hi = 0.0;
  bool periodic = false;
};

// Box of observations [x..., phi] from which initial states are sampled and on
// which basins are labeled.
using Domain = std::vector<Interval>;

class DynamicalSystem {
 public:
  virtual ~DynamicalSystem() = default;

  // Stable identifier, used in files and on the wire ("duffing").
  virtual std::string Name() const = 0;
  // Continuous state dimension (the phase is not counted).
  virtual int Dim() const = 0;
  // Forcing angular frequency omega (rad per time unit); the forcing period is
  // 2 pi / omega and the stroboscopic map samples the state at phi = 0.
  virtual double ForcingFrequency() const = 0;
  // Parameters with their current values, in a fixed order.
  virtual const std::vector<Param>& Params() const = 0;
  // Default sampling domain of observations [x..., phi]; Dim() + 1 intervals.
  virtual Domain DefaultDomain() const = 0;

  // Batched right-hand side. For i in [0, n):
  //   dxdt[i*Dim() .. ] = scale[i] * f(x[i*Dim() ..], u[i], phi_i)
  // with the forcing phase given as cos_phi[i] = cos(phi_i), sin_phi[i] =
  // sin(phi_i) so that a batch shares its trigonometry. scale is the time
  // rescaling factor the integrator uses to give each state its own duration.
  virtual void Rhs(int n, const double* x, const double* u, const double* cos_phi,
                   const double* sin_phi, const double* scale, double* dxdt) const = 0;
};

using SystemPtr = std::shared_ptr<const DynamicalSystem>;

}  // namespace attractor
