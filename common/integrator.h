// Batched integration of a DynamicalSystem: many independent states at once.
//
// Two kinds of method. The per-state ones, "dop853-per-state" (the default)
// and "dp5-per-state" (common/per_state_rk.h), give every state its own step
// size and controller, in SIMD lanes: a state's result does not depend on its
// batch. The SUNDIALS methods ("dp5",
// "fehlberg8", "cvode-adams") are the reference and the fallback: all states
// share one N_Vector, one solver and one step size, so the solver's per-step
// overhead is paid once per batch. Each state has its own start phase,
// its own control input (held constant) and its own duration: durations that
// differ are handled exactly: per state, or (SUNDIALS) by rescaling time per
// state (tau in [0, Dmax], dx/dtau = (D_i / Dmax) f). The error test uses the
// max norm over a state's components and, for SUNDIALS, over the batch
// (instead of SUNDIALS' RMS norm), so every state in a batch is integrated at
// least as accurately as it would be alone.
//
// Determinism: the same inputs in the same batch layout give bit-identical
// results; the same state in another batch agrees within the tolerances.
// Thread safety: none; use one BatchIntegrator per thread.
#pragma once

#include <memory>
#include <span>
#include <string>

#include "common/dynamical_system.h"

namespace attractor {

struct IntegratorOptions {
  // Solver: "dop853-per-state" (Dormand-Prince 8(5,3) with a step size per
  // state, vectorized across states), "dp5-per-state" (the same with
  // Dormand-Prince 5(4)), "dp5" (ARKODE ERK Dormand-Prince 5(4), 7
  // stages, one step size per batch), "fehlberg8" (ARKODE ERK Fehlberg 8(7),
  // 13 stages), or "cvode-adams" (CVODE Adams-Moulton, fixed-point
  // iteration). The default is the one measured fastest at the default
  // accuracy (README "Integration"). ARKODE 6.4's Verner 6(5) table is not
  // offered: it missed the closed-form tests by orders of magnitude.
  std::string method = "dop853-per-state";
  // Relative and absolute tolerances (> 0). Defaults measured against a
  // rtol = atol = 1e-12 "dp5" reference: state error below 1e-6 after a whole
  // episode (Phase 1 and 80 control steps; attractor-bench BM_EnvStep) for any
  // batch. A state with a step size of its own takes larger steps than the
  // batch's smallest, so the per-state methods need a tighter tolerance than
  // "dp5" (2e-8 gives the same error there) for the same accuracy; at 1e-9
  // "dop853-per-state" is the more accurate of the two (README).
  double rtol = 1e-9;
  double atol = 1e-9;
  // Maximum internal steps per Advance call (> 0).
  long max_steps = 200000;
  // First internal step of every Advance call (capped at the call's
  // duration); 0 lets the solver estimate it, at the price of extra right-hand
  // side evaluations per call. Never taken from earlier calls, so results do
  // not depend on call history. 0.05 measured best for the Duffing defaults.
  double initial_step = 0.05;
};

// Throws InputError naming the offending field.
void Validate(const IntegratorOptions& options);

// For SUNDIALS, steps and evaluations of the whole batch (each evaluates
// every state); for dp5-per-state, summed over the states.
struct IntegratorStats {
  long steps = 0;      // internal solver steps (accepted and rejected), summed over calls
  long rhs_evals = 0;  // right-hand-side evaluations
  long calls = 0;      // Advance calls
};

class BatchIntegrator {
 public:
  // Keeps a reference to system (shared ownership).
  BatchIntegrator(SystemPtr system, IntegratorOptions options = {});
  ~BatchIntegrator();
  BatchIntegrator(const BatchIntegrator&) = delete;
  BatchIntegrator& operator=(const BatchIntegrator&) = delete;

  // Advances n = phase0.size() states in place. x holds n * Dim() values,
  // state after state; phase0[i] is state i's forcing phase at its start,
  // u[i] its control, duration[i] >= 0 its time to advance. Throws
  // std::runtime_error when the solver fails (too many steps, non-finite state).
  void Advance(std::span<double> x, std::span<const double> phase0, std::span<const double> u,
               std::span<const double> duration);
  // Same, with one duration for every state.
  void Advance(std::span<double> x, std::span<const double> phase0, std::span<const double> u,
               double duration);

  // Continues the last Advance (same states, phases, controls and scales)
  // for a further duration > 0 without restarting the solver: x must hold the
  // states that call returned. For long free runs sampled at fixed intervals.
  void Continue(std::span<double> x, double duration);

  const DynamicalSystem& system() const { return *system_; }
  const IntegratorOptions& options() const { return options_; }
  IntegratorStats stats() const;

 private:
  struct Impl;
  SystemPtr system_;
  IntegratorOptions options_;
  std::unique_ptr<Impl> impl_;
};

// Phase after advancing time t from phase phase0, wrapped into [0, 2 pi).
double AdvancePhase(double phase0, double omega, double t);

}  // namespace attractor
