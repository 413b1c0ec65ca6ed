#include "common/constraints.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/errors.h"
#include "common/rng.h"
#include "common/systems.h"

namespace attractor {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// dt * sum_{k>=0} max(0, m - k R), summed term by term.
double RampImpulse(double m, double r, double dt) {
  double s = 0.0;
  for (double a = m; a > 0.0; a -= r) s += a * dt;
  return s;
}

TEST(Constraints, BudgetMagnitudeIsTheLargestAffordableRamp) {
  Rng rng(7);
  for (int i = 0; i < 2000; ++i) {
    const double dt = rng.Uniform(0.01, 1.0), r = rng.Uniform(0.05, 5.0);
    const double budget = rng.Uniform(0.01, 50.0), remaining = rng.Uniform(0.0, budget);
    const double m = BudgetMagnitude(remaining, budget, dt, r);
    ASSERT_GE(m, 0.0);
    EXPECT_LE(RampImpulse(m, r, dt), remaining * (1 + 1e-12) + 1e-15) << i;
    // A little more would not fit.
    EXPECT_GT(RampImpulse(m * (1 + 1e-9) + 1e-12, r, dt), remaining) << i;
  }
  EXPECT_DOUBLE_EQ(BudgetMagnitude(3.0, 10.0, 0.25, std::nullopt), 12.0);  // B / dt
  // m <= R: the ramp is the step itself.
  EXPECT_DOUBLE_EQ(BudgetMagnitude(0.1, 10.0, 0.25, 1.0), 0.4);
  // m = 1.5 with R = 1: 1.5 + 0.5 = 2 units of dt.
  EXPECT_DOUBLE_EQ(BudgetMagnitude(0.5, 10.0, 0.25, 1.0), 1.5);
  // Spent (up to rounding): nothing.
  EXPECT_EQ(BudgetMagnitude(1e-13, 1.0, 0.25, 1.0), 0.0);
  EXPECT_EQ(BudgetMagnitude(0.0, 1.0, 0.25, std::nullopt), 0.0);
}

TEST(Constraints, WithoutConstraintsTheProjectionIsTheClip) {
  const ActionInterval iv = FeasibleInterval(4.0, 3.0, std::nullopt, kInf);
  EXPECT_EQ(iv.lo, -4.0);
  EXPECT_EQ(iv.hi, 4.0);
  for (double u : {-10.0, -4.0, -0.3, 0.0, 2.5, 4.0, 7.0})
    EXPECT_EQ(ProjectAction(u, iv), std::clamp(u, -4.0, 4.0));
}

TEST(Constraints, IntervalIsTheIntersection) {
  // Bound 4, previous 3, R = 0.5, m = 3.2: [2.5, 3.2].
  const ActionInterval iv = FeasibleInterval(4.0, 3.0, 0.5, 3.2);
  EXPECT_EQ(iv.lo, 2.5);
  EXPECT_EQ(iv.hi, 3.2);
  EXPECT_EQ(ProjectAction(-4.0, iv), 2.5);
  EXPECT_EQ(ProjectAction(4.0, iv), 3.2);
  EXPECT_EQ(ProjectAction(3.0, iv), 3.0);
}

TEST(Constraints, RoundingNeverEmptiesTheInterval) {
  // m just below the ramp point |p| - R: the interval collapses to it.
  const ActionInterval iv = FeasibleInterval(4.0, 2.0, 0.5, 1.5 - 1e-15);
  EXPECT_EQ(iv.lo, iv.hi);
  EXPECT_EQ(iv.lo, 1.5);
}

// Random policies under random constraints: every applied action satisfies
// every constraint, and the interval is never empty (the comment's argument).
TEST(Constraints, RandomEpisodesStayFeasible) {
  Rng rng(11);
  for (int episode = 0; episode < 500; ++episode) {
    Constraints c;
    const double dt = 0.25, stage = rng.Uniform(0.5, 4.0);
    c.impulse_budget = rng.Uniform(0.1, 10.0);
    c.slew_limit = rng.Uniform(0.05, 2.0);
    // A schedule that never drops by more than R.
    double b = rng.Uniform(0.5, 5.0);
    for (double t = 0.0; t < 20.0; t += rng.Uniform(0.1, 3.0)) {
      c.bound_schedule.push_back({t, b});
      b = std::max(0.1, b + rng.Uniform(-*c.slew_limit, 2.0));
    }
    ASSERT_NO_THROW(Validate(c, *MakeSystem("duffing")));
    double used = 0.0, prev = 0.0;
    for (int k = 0; k < 80; ++k) {
      const double fe = EffectiveBound(c, stage, k, dt);
      const double m = BudgetMagnitude(*c.impulse_budget - used, *c.impulse_budget, dt,
                                       c.slew_limit);
      const ActionInterval iv = FeasibleInterval(fe, prev, c.slew_limit, m);
      ASSERT_LE(iv.lo, iv.hi);
      const double a = ProjectAction(rng.Uniform(-2.0 * stage, 2.0 * stage), iv);
      EXPECT_LE(std::abs(a), fe * (1 + 1e-12)) << episode << " " << k;
      EXPECT_LE(std::abs(a - prev), *c.slew_limit * (1 + 1e-12)) << episode << " " << k;
      used += std::abs(a) * dt;
      EXPECT_LE(used, *c.impulse_budget * (1 + 1e-12)) << episode << " " << k;
      prev = a;
    }
  }
}

TEST(Constraints, ScheduleBoundIsPiecewiseConstant) {
  const std::vector<BoundStep> s = {{0.0, 4.0}, {0.3, 2.0}, {5.0, 1.0}};
  EXPECT_EQ(ScheduleBound(s, 0.0, 0.1), 4.0);
  EXPECT_EQ(ScheduleBound(s, 3 * 0.1, 0.1), 2.0);  // 0.30000000000000004 and 0.3
  EXPECT_EQ(ScheduleBound(s, 0.29, 0.1), 4.0);
  EXPECT_EQ(ScheduleBound(s, 100.0, 0.1), 1.0);
  EXPECT_EQ(ScheduleBound({}, 1.0, 0.1), kInf);
  Constraints c;
  c.bound_schedule = s;
  EXPECT_EQ(EffectiveBound(c, 3.0, 0, 0.1), 3.0);  // min(stage bound, schedule)
  EXPECT_EQ(EffectiveBound(c, 3.0, 3, 0.1), 2.0);
  EXPECT_EQ(EffectiveBound(Constraints{}, 3.0, 3, 0.1), 3.0);
}

TEST(Constraints, TextRoundTrips) {
  const StateLimit l = ParseStateLimit("v=-7.5:0.1");
  EXPECT_EQ(l.name, "v");
  EXPECT_EQ(l.lo, -7.5);
  EXPECT_EQ(l.hi, 0.1);
  EXPECT_EQ(FormatStateLimit(l), "v=-7.5:0.1");
  const auto s = ParseBoundSchedule("0:4,2.5:3,1e1:1");
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[2].time, 10.0);
  EXPECT_EQ(FormatBoundSchedule(s), "0:4,2.5:3,10:1");
  EXPECT_EQ(ParseBoundSchedule(FormatBoundSchedule(s)), s);
}

TEST(Constraints, BadTextIsOneLineNamingTheFlag) {
  for (const char* bad : {"v", "=1:2", "v=1", "v=a:2", "v=1:", "v=nan:1", "v=1:inf"})
    EXPECT_THROW(ParseStateLimit(bad), InputError) << bad;
  for (const char* bad : {"", "0", "0:4,", "0:4;1:2", "0:x", "0:inf"})
    EXPECT_THROW(ParseBoundSchedule(bad), InputError) << bad;
  try {
    ParseStateLimit("v=1");
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "--state-limit 'v=1': expected NAME=LO:HI");
  }
}

TEST(Constraints, ValidateNamesWhatIsWrong) {
  const SystemPtr duffing = MakeSystem("duffing");
  auto message = [&](const Constraints& c) {
    try {
      Validate(c, *duffing);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  Constraints c;
  EXPECT_EQ(message(c), "accepted");
  c.impulse_budget = 0.0;
  EXPECT_EQ(message(c), "--impulse-budget must be a finite number > 0 (got 0)");
  c = {};
  c.slew_limit = kInf;
  EXPECT_EQ(message(c), "--slew-limit must be a finite number > 0 (got inf)");
  c = {};
  c.state_limits = {{"y", 0, 1}};
  EXPECT_EQ(message(c), "--state-limit: unknown variable 'y' (known: x, v)");
  c.state_limits = {{"x", 1, 1}};
  EXPECT_EQ(message(c), "--state-limit x: LO must be < HI (got 1:1)");
  c = {};
  c.limit_penalty = -1;
  EXPECT_EQ(message(c), "--limit-penalty must be a finite number >= 0 (got -1)");
  c = {};
  c.bound_schedule = {{1, 4}};
  EXPECT_EQ(message(c), "--bound-schedule must start at time 0 (starts at 1)");
  c.bound_schedule = {{0, 4}, {2, 3}, {1, 2}};
  EXPECT_EQ(message(c), "--bound-schedule times must be strictly increasing (1 after 2)");
  c.bound_schedule = {{0, 4}, {2, -3}};
  EXPECT_EQ(message(c), "--bound-schedule bound at t=2 must be a finite number > 0 (got -3)");
  c.bound_schedule = {{0, 4}, {2, 2.5}};
  c.slew_limit = 1.0;
  EXPECT_EQ(message(c), "--bound-schedule drops from 4 to 2.5 at t=2, more than --slew-limit 1 allows");
  c.slew_limit = 1.5;  // a drop of exactly R is allowed; rises always are
  c.bound_schedule.push_back({3, 9});
  EXPECT_EQ(message(c), "accepted");
}

}  // namespace
}  // namespace attractor
