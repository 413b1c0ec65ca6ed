#include "common/constraints.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <set>

#include "common/errors.h"

namespace attractor {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Shortest text that reads back as v.
std::string Num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// A finite number, all of text; else InputError "<flag> '<whole>': ...".
double FiniteNumber(const std::string& text, const std::string& flag, const std::string& whole) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0')
    throw InputError(flag + " '" + whole + "': '" + text + "' is not a number");
  if (!std::isfinite(v))
    throw InputError(flag + " '" + whole + "': '" + text + "' is not a finite number");
  return v;
}

}  // namespace

void Validate(const Constraints& c, const DynamicalSystem& system) {
  auto finite_positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (c.impulse_budget && !finite_positive(*c.impulse_budget))
    throw InputError("--impulse-budget must be a finite number > 0 (got " +
                     Num(*c.impulse_budget) + ")");
  if (c.slew_limit && !finite_positive(*c.slew_limit))
    throw InputError("--slew-limit must be a finite number > 0 (got " + Num(*c.slew_limit) + ")");
  if (!std::isfinite(c.limit_penalty) || c.limit_penalty < 0.0)
    throw InputError("--limit-penalty must be a finite number >= 0 (got " + Num(c.limit_penalty) +
                     ")");
  const std::vector<std::string> vars = system.Variables();
  std::set<std::string> seen;
  for (const StateLimit& l : c.state_limits) {
    if (std::find(vars.begin(), vars.end(), l.name) == vars.end()) {
      std::string known;
      for (const auto& v : vars) known += (known.empty() ? "" : ", ") + v;
      throw InputError("--state-limit: unknown variable '" + l.name + "' (known: " + known + ")");
    }
    if (!seen.insert(l.name).second)
      throw InputError("--state-limit: variable '" + l.name + "' limited twice");
    if (!std::isfinite(l.lo) || !std::isfinite(l.hi))
      throw InputError("--state-limit " + l.name + ": limits must be finite numbers");
    if (!(l.lo < l.hi))
      throw InputError("--state-limit " + l.name + ": LO must be < HI (got " + Num(l.lo) + ":" +
                       Num(l.hi) + ")");
  }
  const auto& s = c.bound_schedule;
  for (size_t i = 0; i < s.size(); ++i) {
    if (!std::isfinite(s[i].time))
      throw InputError("--bound-schedule: times must be finite numbers");
    if (i == 0 && s[i].time != 0.0)
      throw InputError("--bound-schedule must start at time 0 (starts at " + Num(s[i].time) + ")");
    if (i > 0 && !(s[i].time > s[i - 1].time))
      throw InputError("--bound-schedule times must be strictly increasing (" + Num(s[i].time) +
                       " after " + Num(s[i - 1].time) + ")");
    if (!finite_positive(s[i].bound))
      throw InputError("--bound-schedule bound at t=" + Num(s[i].time) +
                       " must be a finite number > 0 (got " + Num(s[i].bound) + ")");
    // A drop by more than R: the previous action may be at the old bound,
    // and no action within R of it is inside the new one.
    if (i > 0 && c.slew_limit && s[i - 1].bound - s[i].bound > *c.slew_limit)
      throw InputError("--bound-schedule drops from " + Num(s[i - 1].bound) + " to " +
                       Num(s[i].bound) + " at t=" + Num(s[i].time) + ", more than --slew-limit " +
                       Num(*c.slew_limit) + " allows");
  }
}

StateLimit ParseStateLimit(const std::string& text) {
  const std::string flag = "--state-limit";
  const size_t eq = text.find('=');
  const size_t colon = eq == std::string::npos ? eq : text.find(':', eq + 1);
  if (eq == 0 || eq == std::string::npos || colon == std::string::npos)
    throw InputError(flag + " '" + text + "': expected NAME=LO:HI");
  StateLimit l;
  l.name = text.substr(0, eq);
  l.lo = FiniteNumber(text.substr(eq + 1, colon - eq - 1), flag, text);
  l.hi = FiniteNumber(text.substr(colon + 1), flag, text);
  return l;
}

std::vector<BoundStep> ParseBoundSchedule(const std::string& text) {
  const std::string flag = "--bound-schedule";
  std::vector<BoundStep> out;
  size_t pos = 0;
  do {
    const size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    const size_t colon = item.find(':');
    if (colon == std::string::npos)
      throw InputError(flag + " '" + text + "': '" + item + "' is not T:F (expected T1:F1,T2:F2,...)");
    out.push_back({FiniteNumber(item.substr(0, colon), flag, text),
                   FiniteNumber(item.substr(colon + 1), flag, text)});
    pos = comma + 1;
  } while (pos <= text.size());
  return out;
}

std::string FormatStateLimit(const StateLimit& l) {
  return l.name + "=" + Num(l.lo) + ":" + Num(l.hi);
}

std::string FormatBoundSchedule(const std::vector<BoundStep>& schedule) {
  std::string out;
  for (const BoundStep& s : schedule) out += (out.empty() ? "" : ",") + Num(s.time) + ":" + Num(s.bound);
  return out;
}

double ScheduleBound(const std::vector<BoundStep>& schedule, double t, double dt) {
  double bound = kInf;
  for (const BoundStep& s : schedule) {
    if (s.time > t + 1e-9 * dt) break;
    bound = s.bound;
  }
  return bound;
}

double EffectiveBound(const Constraints& c, double stage_bound, int step, double dt) {
  if (c.bound_schedule.empty()) return stage_bound;
  return std::min(stage_bound, ScheduleBound(c.bound_schedule, step * dt, dt));
}

// With R: S(m) = sum_{k>=0} max(0, m - k R) is continuous and increasing; on
// ((n-1) R, n R] it is n m - R n (n-1) / 2, and S(n R) = R n (n+1) / 2. So m
// lies on the piece of the smallest n with R n (n+1) / 2 >= b = B / dt, and
// m = (b + R n (n-1) / 2) / n.
double BudgetMagnitude(double remaining, double budget, double dt,
                       std::optional<double> slew_limit) {
  if (!(remaining > 1e-12 * budget)) return 0.0;
  const double b = remaining / dt;
  if (!slew_limit) return b;
  const double r = *slew_limit;
  double n = std::max(1.0, std::ceil((std::sqrt(1.0 + 8.0 * b / r) - 1.0) / 2.0));
  while (n > 1.0 && r * (n - 1.0) * n / 2.0 >= b) n -= 1.0;  // rounding of the root
  while (r * n * (n + 1.0) / 2.0 < b) n += 1.0;
  return std::min(b, (b + r * n * (n - 1.0) / 2.0) / n);
}

// Why the interval is never empty when the previous action p was feasible.
// Invariant before each step, with B the remaining budget: the ramp down from
// p is affordable, dt * sum_{k>=1} max(0, |p| - k R) <= B (true at the start:
// p = 0). Then the next ramp point a* = sign(p) max(0, |p| - R) lies in every
// constraint's interval: |a* - p| <= R (slew); |a*| <= m, because
// dt * sum_{k>=0} max(0, |a*| - k R) = dt * sum_{k>=1} max(0, |p| - k R) <= B
// and S is increasing (budget; without R, a* = 0); |a*| <= Fe, because
// |p| <= Fe_prev and Validate refuses a schedule drop Fe_prev - Fe > R (and
// |a*| = 0 <= Fe if |p| <= R). Any a the projection applies keeps the
// invariant: |a| <= m means dt * sum_{k>=0} max(0, |a| - k R) <= B, i.e. the
// ramp after a fits in B - |a| dt. Rounding can still leave hi < lo by an ulp
// (m just below |p| - R): then the interval collapses to a*, the action the
// argument shows feasible.
ActionInterval FeasibleInterval(double effective_bound, double previous,
                                std::optional<double> slew_limit, double budget_magnitude) {
  ActionInterval iv{-effective_bound, effective_bound};
  if (slew_limit) {
    iv.lo = std::max(iv.lo, previous - *slew_limit);
    iv.hi = std::min(iv.hi, previous + *slew_limit);
  }
  iv.lo = std::max(iv.lo, -budget_magnitude);
  iv.hi = std::min(iv.hi, budget_magnitude);
  if (iv.lo > iv.hi) {
    const double step = slew_limit ? std::max(0.0, std::abs(previous) - *slew_limit) : 0.0;
    iv.lo = iv.hi = std::copysign(step, previous);
  }
  return iv;
}

double ProjectAction(double u, const ActionInterval& iv) { return std::clamp(u, iv.lo, iv.hi); }

}  // namespace attractor
