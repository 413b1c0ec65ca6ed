// A dynamical system with one scalar control input, forced or autonomous:
//   forced:      dx/dt = f(x, u, phi),  phi = omega * t + phi0 (mod 2 pi),
//   autonomous:  dx/dt = f(x, u)        (ForcingFrequency() == 0, no phase),
// where x is the continuous state (dimension Dim()) and phi the forcing phase.
// The observation an agent sees is [x..., phi] for a forced system and [x...]
// for an autonomous one: ObsDim() values.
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
  // Names of the state variables, Dim() of them, in state order ("x", "v").
  virtual std::vector<std::string> Variables() const = 0;
  // Forcing angular frequency omega > 0 (rad per time unit) of a forced
  // system, 0 for an autonomous one. A forced system's stroboscopic map
  // samples the state at phi = 0 once per forcing period 2 pi / omega.
  virtual double ForcingFrequency() const = 0;
  bool Forced() const { return ForcingFrequency() > 0.0; }
  // Observation dimension: Dim() + 1 (the phase) if forced, else Dim().
  int ObsDim() const { return Dim() + (Forced() ? 1 : 0); }
  // The sampling period: one forcing period for a forced system, the
  // system's sampling interval (default 1 time unit) for an autonomous one.
  // Attractor discovery and ground-truth labeling look at the state once per
  // period; Phase 1 lasts t1 + U(0, SamplingPeriod()).
  virtual double SamplingPeriod() const;
  // Parameters with their current values, in a fixed order.
  virtual const std::vector<Param>& Params() const = 0;
  // Default sampling domain of observations; ObsDim() intervals.
  virtual Domain DefaultDomain() const = 0;
  // Canonical text of a file-defined system (variables, parameters,
  // equations, forcing or sampling period, domain; common/system_file.h),
  // empty for a built-in one. It is
  // carried in the SystemSpec and hashed, so peers and files of another
  // system are refused.
  virtual std::string Definition() const { return {}; }

  // Batched right-hand side. For i in [0, n):
  //   dxdt[i*Dim() .. ] = scale[i] * f(x[i*Dim() ..], u[i], phi_i)
  // with the forcing phase given as cos_phi[i] = cos(phi_i), sin_phi[i] =
  // sin(phi_i) so that a batch shares its trigonometry (autonomous systems
  // ignore both). scale is the time
  // rescaling factor the integrator uses to give each state its own duration.
  virtual void Rhs(int n, const double* x, const double* u, const double* cos_phi,
                   const double* sin_phi, const double* scale, double* dxdt) const = 0;

  // One line on why f is not finite at state x (Dim() values), control u and
  // phase phi (0 if autonomous), for error messages: BatchIntegrator calls it
  // for the first offending state when Rhs gave a non-finite derivative, and
  // throws it if the step then fails. Default: "right-hand side of 'NAME' is
  // not finite at x=..., v=..., phi=..., a=..."; file systems name the equation.
  virtual std::string ExplainNonFinite(const double* x, double u, double phi) const;
};

using SystemPtr = std::shared_ptr<const DynamicalSystem>;

inline double DynamicalSystem::SamplingPeriod() const {
  return Forced() ? 2.0 * 3.14159265358979323846 / ForcingFrequency() : 1.0;
}

// "x=1.5, v=-2, phi=0.3, a=0" (phi only if forced; %g). Defined in integrator.cc,
// with DynamicalSystem::ExplainNonFinite.
std::string DescribeState(const DynamicalSystem& system, const double* x, double u, double phi);

// The forcing phase of an observation: its last value for a forced system,
// 0 for an autonomous one.
inline double ObsPhase(const DynamicalSystem& system, const double* obs) {
  return system.Forced() ? obs[system.Dim()] : 0.0;
}

}  // namespace attractor
