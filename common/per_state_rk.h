// Explicit Runge–Kutta with a step size of its own for every state, many
// states at once: the "dp5-per-state" and "dop853-per-state" methods of
// BatchIntegrator (common/integrator.h), which owns the public contract.
// Internal to common/.
//
// The schemes (Hairer, Norsett, Wanner, Solving ODEs I, and their codes):
// - dp5-per-state: Dormand–Prince 5(4), DOPRI5: 7 stages, 6 right-hand sides
//   per step (the last is the next step's first), PI control (beta 0.04),
//   safety 0.9, step factor limits 0.2 and 10.
// - dop853-per-state: Dormand–Prince 8(5,3), DOP853: 12 stages and the new
//   point's derivative, 12 right-hand sides per step; its error is the 5th
//   order estimate corrected by the 3rd (err5^2 / sqrt(err5^2 + 0.01
//   err3^2)), with max norms; I control, safety 0.9, limits 1/3 and 6.
// Each state carries its own time, step size and step-size controller (max
// norm of the weighted error), so a state's trajectory does not depend on the
// other states of its batch. The stages are computed for all active states by flat
// loops over structure-of-arrays data that the compiler vectorizes, one
// batched Rhs call per stage; states that reach their end time drop out of the
// active set. The forcing phase of each stage comes from a vectorizable
// sine/cosine (PerStateSinCos).
//
// Failure: Advance and Continue throw std::runtime_error naming the cause
// (more than max_steps steps for one state, tolerances below double precision,
// step size underflow, a right-hand side that stays non-finite); x is then
// unspecified.
// Thread safety: none; one object per thread.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "common/dynamical_system.h"
#include "common/integrator.h"

namespace attractor {

// sin and cos of a (|a| < 1e5): Cody–Waite reduction by pi/2 and Taylor
// polynomials on [-pi/4, pi/4], branch-free so that loops calling it
// vectorize. Within 2.3e-16 of std::sin/std::cos for |a| <= 1e4 (measured,
// common.PerStateSinCos.AgreesWithLibm).
void PerStateSinCos(double a, double* s, double* c);

// The one-line cause of a solver failure with a SUNDIALS flag value
// (ARK_TOO_MUCH_WORK, ARK_TOO_MUCH_ACC, ARK_ERR_FAILURE, ...), naming the
// [integrator] setting it concerns. Defined in integrator.cc, which reports
// SUNDIALS' failures with it too.
std::string IntegrationFailureCause(int flag, const IntegratorOptions& options);

// The per-state method's name: "dp5-per-state" or "dop853-per-state".
bool IsPerStateMethod(const std::string& method);

class PerStateRk {
 public:
  // REQUIRES: Validate(options) passed and IsPerStateMethod(options.method).
  // Keeps a reference to system.
  PerStateRk(const DynamicalSystem& system, const IntegratorOptions& options);

  // The BatchIntegrator::Advance contract; every state starts from
  // min(options.initial_step, its duration) (or an estimated step if 0).
  void Advance(std::span<double> x, std::span<const double> phase0, std::span<const double> u,
               std::span<const double> duration);
  // The BatchIntegrator::Continue contract: state i advances a further
  // scale_i * duration, where scale_i = its last duration / the longest one,
  // with the step size and derivative it ended with.
  void Continue(std::span<double> x, double duration);

  bool has_states() const { return n_ >= 0; }
  int size() const { return n_; }
  // steps: accepted and rejected steps summed over states; rhs_evals: state
  // right-hand-side evaluations.
  const IntegratorStats& stats() const { return stats_; }

 private:
  // Integrates the states listed in index_ (original indices) from t_ to
  // tend_, in place in x; fresh: evaluate the first derivative (a new
  // Advance) instead of reusing the one each state ended with.
  void Run(std::span<double> x, bool fresh);
  // One step of the first m slots (step sizes in sh_ and shx_, first stage in
  // sk_[0]): the new states into synew_, their derivatives into
  // sk_[stages_ - 1], the weighted error norm of each slot into serr_.
  void Dp5Step(int m);
  void Dop853Step(int m);
  // Hairer's starting step for the first m slots whose step is 0.
  void EstimateInitialSteps(int m);
  void MoveSlot(int from, int to);
  [[noreturn]] void FailNonFinite(int slot);
  // The batched right-hand side of the first m slots at times tt (per slot)
  // and states y (m * dim_).
  void Rhs(int m, const double* tt, const double* y, double* dydt);
  // The same at the end of the step (t + h, or the end time for a last
  // step), right after the last stage's Rhs at t + h.
  void RhsAtStepEnd(int m, const double* y, double* dydt);
  [[noreturn]] void Fail(const std::string& cause);

  const DynamicalSystem& system_;
  IntegratorOptions options_;
  bool dop853_;
  int stages_;  // derivatives per step, the new point's included: 7 or 13
  int dim_;
  double omega_;
  int n_ = -1;
  IntegratorStats stats_;

  // Per state (original index), kept between Advance and Continue.
  std::vector<double> phase0_, u_, scale_, t_, tend_, h_, facold_, k1_;  // k1_: n * dim
  std::vector<long> steps_;

  // Per active slot (compacted), refilled by Run.
  std::vector<int> index_;
  // Flags the controller loop reads or writes are doubles (0 or 1), so that
  // it vectorizes.
  std::vector<double> st_, stend_, sh_, sfacold_, sphase_, su_, sones_, stt_, scos_, ssin_, serr_,
      shnew_, srejected_, saccept_;
  std::vector<uint8_t> slast_;
  std::vector<long> ssteps_;
  std::vector<int> snonfinite_;
  // m * dim each; stmp_[s]: the state of stage s + 2.
  std::vector<double> sy_, sk_[13], stmp_[11], shx_, synew_, sacc_, sacc3_;
};

}  // namespace attractor
