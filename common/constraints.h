// Constraints beyond the action bound (issue #13), as episode options:
//   impulse budget I  sum |a| dt over Phase 2 never exceeds I; once it is
//                     spent the actuator gives 0 for the rest of the episode;
//   state limits      a box on named state variables, checked on the state
//                     after each control step: leaving it ends the episode as
//                     a failure with reward -|a| dt - P (limit_penalty);
//   slew limit R      |a_t - a_{t-1}| <= R per control step, a_{-1} = 0;
//   bound schedule    a piecewise-constant bound over the control time,
//                     T1:F1,T2:F2,... (T1 = 0); the effective bound is
//                     min(stage bound F, schedule bound).
// The applied action is the projection of the policy's output onto the
// interval every active constraint allows (FeasibleInterval, ProjectAction):
// pure functions, so the environment, the tests and the checks share them.
// Text forms (flags and config.toml): "NAME=LO:HI" and "T1:F1,T2:F2,...".
// Failure: InputError with a one-line message naming the flag.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/dynamical_system.h"

namespace attractor {

// The box [lo, hi] of one state variable (by DynamicalSystem::Variables()).
struct StateLimit {
  std::string name;
  double lo = 0.0;
  double hi = 0.0;
  bool operator==(const StateLimit&) const = default;
};

// The schedule bound from control time `time` on (until the next entry's).
struct BoundStep {
  double time = 0.0;
  double bound = 0.0;
  bool operator==(const BoundStep&) const = default;
};

struct Constraints {
  std::optional<double> impulse_budget;  // I > 0; none: unlimited
  std::optional<double> slew_limit;      // R > 0 per control step; none: unlimited
  std::vector<StateLimit> state_limits;  // any number, each variable at most once
  double limit_penalty = 100.0;          // P >= 0, paid when a limit is left
  std::vector<BoundStep> bound_schedule;  // empty: none; else starts at time 0

  bool Any() const {
    return impulse_budget || slew_limit || !state_limits.empty() || !bound_schedule.empty();
  }
  bool operator==(const Constraints&) const = default;
};

// Throws InputError (one line, naming the flag) for a non-positive or
// non-finite budget or slew limit, a negative or non-finite penalty, a state
// limit on a variable the system does not have (listing those it has) or
// given twice, LO >= HI, a schedule that does not start at 0, is not strictly
// increasing in time or has a bound that is not finite and > 0, and a
// schedule that drops by more than the slew limit (no action could then
// satisfy both).
void Validate(const Constraints& constraints, const DynamicalSystem& system);

// "NAME=LO:HI" -> StateLimit; throws InputError on malformed text or
// non-finite numbers (LO < HI is Validate's).
StateLimit ParseStateLimit(const std::string& text);
// "T1:F1,T2:F2,..." -> the schedule; throws InputError on malformed text or
// non-finite numbers (the order is Validate's).
std::vector<BoundStep> ParseBoundSchedule(const std::string& text);
// The inverses (shortest round-trip numbers): ParseX(FormatX(v)) == v.
std::string FormatStateLimit(const StateLimit& limit);
std::string FormatBoundSchedule(const std::vector<BoundStep>& schedule);

// The schedule bound at control time t (the last entry with time <= t,
// times compared with a tolerance of 1e-9 dt so that k * dt hits an entry's
// time); +infinity without a schedule.
double ScheduleBound(const std::vector<BoundStep>& schedule, double t, double dt);
// The effective bound of control step k (at time k dt) under stage bound F.
double EffectiveBound(const Constraints& constraints, double stage_bound, int step, double dt);

// The largest |a| the remaining budget B allows now, counting the ramp down
// to 0 that the slew limit R forces afterwards:
//   with R:    the largest m with dt * sum_{k>=0} max(0, m - k R) <= B,
//   without R: m = B / dt.
// 0 once B <= 1e-12 * budget (spent; rounding never leaves a crumb).
double BudgetMagnitude(double remaining, double budget, double dt,
                       std::optional<double> slew_limit);

// The interval [lo, hi] of actions every active constraint allows.
struct ActionInterval {
  double lo = 0.0;
  double hi = 0.0;
};
// [max(-Fe, prev - R, -m), min(Fe, prev + R, m)] with Fe the effective bound,
// prev the previous applied action (0 before the first step) and m the
// budget magnitude (+infinity without a budget); absent constraints drop out.
ActionInterval FeasibleInterval(double effective_bound, double previous,
                                std::optional<double> slew_limit, double budget_magnitude);
// The applied action: u clamped to the interval (std::clamp, so without
// constraints exactly clip(u, -F, F)).
double ProjectAction(double u, const ActionInterval& interval);

}  // namespace attractor
