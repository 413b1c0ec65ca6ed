#include "common/per_state_rk.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "common/integrator.h"
#include "common/rng.h"
#include "common/system_file.h"
#include "common/systems.h"

namespace attractor {
namespace {

// Each per-state method: the tests below run for both.
class PerStateMethod : public ::testing::TestWithParam<const char*> {
 protected:
  IntegratorOptions PerState() const {
    IntegratorOptions o;
    o.method = GetParam();
    return o;
  }
};

TEST(PerStateSinCos, AgreesWithLibm) {
  // Random angles over the range the integrator meets (phases plus omega t
  // for t up to a few thousand), and the quadrant boundaries k pi / 4.
  Rng rng(7);
  double worst_s = 0.0, worst_c = 0.0;
  auto check = [&](double a) {
    double s, c;
    PerStateSinCos(a, &s, &c);
    worst_s = std::max(worst_s, std::abs(s - std::sin(a)));
    worst_c = std::max(worst_c, std::abs(c - std::cos(a)));
  };
  for (int i = 0; i < 1000000; ++i) check(rng.Uniform(-1e4, 1e4));
  for (int k = -4000; k <= 4000; ++k)
    for (double d : {-1e-9, 0.0, 1e-9}) check(k * M_PI / 4 + d);
  std::printf("max |error| against libm: sin %.3g, cos %.3g\n", worst_s, worst_c);
  EXPECT_LE(worst_s, 4.5e-16);
  EXPECT_LE(worst_c, 4.5e-16);
}

TEST_P(PerStateMethod, AStateDoesNotDependOnItsBatch) {
  // 64 states with their own durations and controls, then each alone: the
  // per-state method gives the same bits.
  auto sys = MakeSystem("duffing");
  const int n = 64;
  Rng rng(3);
  std::vector<double> x(2 * n), phase(n), u(n), d(n);
  for (int i = 0; i < n; ++i) {
    x[2 * i] = rng.Uniform(-10, 10);
    x[2 * i + 1] = rng.Uniform(-15, 15);
    phase[i] = rng.Uniform(0, 2 * M_PI);
    u[i] = rng.Uniform(-4, 4);
    d[i] = i % 7 == 0 ? 0.0 : rng.Uniform(0.1, 20.0);
  }
  BatchIntegrator batch(sys, PerState()), single(sys, PerState());
  std::vector<double> xb = x, xc = x;
  batch.Advance(xb, phase, u, d);
  for (int i = 0; i < n; ++i) {
    std::vector<double> xi = {x[2 * i], x[2 * i + 1]};
    single.Advance(xi, std::span(&phase[i], 1), std::span(&u[i], 1), std::span(&d[i], 1));
    EXPECT_EQ(xb[2 * i], xi[0]) << "state " << i;
    EXPECT_EQ(xb[2 * i + 1], xi[1]) << "state " << i;
  }
  // And continued, with one duration for all.
  batch.Advance(xc, phase, u, 2.5);
  batch.Continue(xc, 3.0);
  for (int i = 0; i < n; ++i) {
    std::vector<double> xi = {x[2 * i], x[2 * i + 1]};
    single.Advance(xi, std::span(&phase[i], 1), std::span(&u[i], 1), 2.5);
    single.Continue(xi, 3.0);
    EXPECT_EQ(xc[2 * i], xi[0]) << "state " << i;
    EXPECT_EQ(xc[2 * i + 1], xi[1]) << "state " << i;
  }
}

// 200 random states over a whole Phase 1 (15 to 19.5 time units) and 20
// control steps with varying actions: the states at the end, and the
// right-hand sides it took (rhs_evals, if not null).
std::vector<double> PhaseOneAndControlSteps(const IntegratorOptions& o, long* rhs_evals = nullptr) {
  auto sys = MakeSystem("duffing");
  const int n = 200;
  Rng rng(5);
  std::vector<double> x(2 * n), phase(n), u(n, 0.0), d(n);
  for (int i = 0; i < n; ++i) {
    x[2 * i] = rng.Uniform(-10, 10);
    x[2 * i + 1] = rng.Uniform(-15, 15);
    phase[i] = rng.Uniform(0, 2 * M_PI);
    d[i] = 15.0 + rng.Uniform(0, 2 * M_PI / 1.4);
  }
  BatchIntegrator integ(sys, o);
  integ.Advance(x, phase, u, d);
  for (int k = 0; k < 20; ++k) {
    for (int i = 0; i < n; ++i) {
      phase[i] = AdvancePhase(phase[i], 1.4, k == 0 ? d[i] : 0.25);
      u[i] = 4.0 * std::sin(0.37 * k + i);
    }
    integ.Advance(x, phase, u, 0.25);
  }
  if (rhs_evals) *rhs_evals = integ.stats().rhs_evals;
  return x;
}

IntegratorOptions Reference() {
  IntegratorOptions ref;
  ref.method = "dp5";
  ref.rtol = ref.atol = 1e-12;
  return ref;
}

double WorstDifference(const std::vector<double>& a, const std::vector<double>& b) {
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

TEST_P(PerStateMethod, MatchesTheSundialsReference) {
  // The default per-state tolerance against dp5 at 1e-12.
  const double worst =
      WorstDifference(PhaseOneAndControlSteps(PerState()), PhaseOneAndControlSteps(Reference()));
  std::printf("worst state error against dp5 at 1e-12: %.3g\n", worst);
  EXPECT_LT(worst, 1e-6);
}

TEST_P(PerStateMethod, ShortContinuesMatchTheSundialsReference) {
  // The basin builder's path sampling: one short Advance, then many short
  // Continues (32 per forcing period over two periods), from states all over
  // the domain; every sample against dp5 at 1e-12.
  auto sys = MakeSystem("duffing");
  const int n = 200;
  Rng rng(11);
  std::vector<double> x(2 * n), phase(n), u(n, 0.0);
  for (int i = 0; i < n; ++i) {
    x[2 * i] = rng.Uniform(-10, 10);
    x[2 * i + 1] = rng.Uniform(-15, 15);
    phase[i] = rng.Uniform(0, 2 * M_PI);
  }
  BatchIntegrator fast(sys, PerState()), tight(sys, Reference());
  std::vector<double> a = x, b = x;
  const double dt = 2 * M_PI / 1.4 / 32;
  double worst = 0.0;
  for (int step = 0; step < 64; ++step) {
    if (step == 0) {
      fast.Advance(a, phase, u, dt);
      tight.Advance(b, phase, u, dt);
    } else {
      fast.Continue(a, dt);
      tight.Continue(b, dt);
    }
    for (int i = 0; i < 2 * n; ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  }
  std::printf("worst sample error against dp5 at 1e-12: %.3g\n", worst);
  EXPECT_LT(worst, 1e-6);
}

TEST_P(PerStateMethod, EstimatedFirstStepAgreesWithTheGivenOne) {
  auto sys = MakeSystem("duffing");
  IntegratorOptions given = PerState(), estimated = PerState();
  given.rtol = given.atol = estimated.rtol = estimated.atol = 1e-11;
  estimated.initial_step = 0.0;
  BatchIntegrator g(sys, given), e(sys, estimated);
  std::vector<double> a = {1.0, 2.0, -7.0, 3.0}, b = a;
  std::vector<double> phase = {0.3, 4.0}, u = {1.0, -2.0};
  g.Advance(a, phase, u, 9.0);
  e.Advance(b, phase, u, 9.0);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a[i], b[i], 1e-8) << i;
}

std::string FailureOf(SystemPtr sys, IntegratorOptions o, std::vector<double> x, double t) {
  BatchIntegrator integ(sys, o);
  std::vector<double> phase(x.size() / sys->Dim(), 0.0), u(phase.size(), 0.0);
  try {
    integ.Advance(x, phase, u, t);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST_P(PerStateMethod, FailuresNameTheirCause) {
  auto duffing = MakeSystem("duffing");
  IntegratorOptions o = PerState();
  o.rtol = o.atol = 1e-300;
  EXPECT_NE(FailureOf(duffing, o, {1.0, 2.0}, 1.0).find("too much accuracy requested"),
            std::string::npos);
  o = PerState();
  o.max_steps = 10;
  EXPECT_NE(FailureOf(duffing, o, {1.0, 2.0}, 100.0).find("max_steps = 10"), std::string::npos);
  // sqrt of a negative x: not finite once x crosses zero.
  auto root = SystemFromDefinition(R"([system]
name = "root"
variables = ["x"]
[equations]
x = "-sqrt(x) - 1"
[domain]
x = [0, 4]
)");
  const std::string why = FailureOf(root, PerState(), {1.0}, 5.0);
  EXPECT_NE(why.find("equation x = '-sqrt(x) - 1' is nan at x="), std::string::npos) << why;
  EXPECT_EQ(why.find('\n'), std::string::npos) << why;
  // After a failure there is nothing to continue.
  BatchIntegrator integ(root, PerState());
  std::vector<double> x = {1.0}, phase = {0.0}, u = {0.0};
  EXPECT_THROW(integ.Advance(x, phase, u, 5.0), std::runtime_error);
  EXPECT_THROW(integ.Continue(x, 1.0), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Methods, PerStateMethod,
                         ::testing::Values("dp5-per-state", "dop853-per-state"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           std::string name = info.param;
                           for (char& c : name)
                             if (c == '-') c = '_';
                           return name;
                         });

// The reason for the default: over a Phase 1 and 20 control steps, DOP853 at
// the default tolerance is more accurate than DOPRI5 at the same tolerance,
// with fewer right-hand-side evaluations.
TEST(PerStateRk, Dop853IsMoreAccurateWithFewerEvaluations) {
  IntegratorOptions dp5, dop853;
  dp5.method = "dp5-per-state";
  dop853.method = "dop853-per-state";
  long evals_dp5 = 0, evals_dop853 = 0;
  const std::vector<double> ref = PhaseOneAndControlSteps(Reference());
  const double ea = WorstDifference(PhaseOneAndControlSteps(dp5, &evals_dp5), ref);
  const double eb = WorstDifference(PhaseOneAndControlSteps(dop853, &evals_dop853), ref);
  std::printf("worst error: dp5-per-state %.3g (%ld evaluations), dop853-per-state %.3g (%ld)\n",
              ea, evals_dp5, eb, evals_dop853);
  EXPECT_LT(eb, ea);
  EXPECT_LT(evals_dop853, evals_dp5);
}

}  // namespace
}  // namespace attractor
