#include "common/integrator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "common/errors.h"
#include "common/systems.h"

namespace attractor {
namespace {

// Closed form of x'' + d x' + a x = g cos(w t + p0) + u (beta = 0), underdamped.
struct LinearOscillator {
  double d, a, g, w, u;
  void At(double x0, double v0, double p0, double t, double* x, double* v) const {
    const std::complex<double> X = g / std::complex<double>(a - w * w, d * w);
    auto xp = [&](double tt) { return (X * std::exp(std::complex<double>(0, w * tt + p0))).real() + u / a; };
    auto vp = [&](double tt) {
      return (X * std::complex<double>(0, w) * std::exp(std::complex<double>(0, w * tt + p0))).real();
    };
    const double wd = std::sqrt(a - d * d / 4);
    const double c1 = x0 - xp(0);
    const double c2 = (v0 - vp(0) + d / 2 * c1) / wd;
    const double e = std::exp(-d / 2 * t);
    *x = xp(t) + e * (c1 * std::cos(wd * t) + c2 * std::sin(wd * t));
    *v = vp(t) + e * (-d / 2 * (c1 * std::cos(wd * t) + c2 * std::sin(wd * t)) +
                      wd * (-c1 * std::sin(wd * t) + c2 * std::cos(wd * t)));
  }
};

class IntegratorMethods : public ::testing::TestWithParam<const char*> {};

TEST_P(IntegratorMethods, LinearForcedDampedOscillatorMatchesClosedForm) {
  auto sys = MakeSystem("duffing", {{"beta", 0.0}, {"delta", 0.1}, {"alpha", 1.0}, {"gamma", 1.0}});
  IntegratorOptions o;
  o.method = GetParam();
  o.rtol = o.atol = 1e-11;
  BatchIntegrator integ(sys, o);
  const LinearOscillator lin{0.1, 1.0, 1.0, 1.4, 0.7};
  const double x0[3] = {2.0, -3.0, 0.0}, v0[3] = {0.0, 4.0, -1.0}, p0[3] = {0.0, 1.0, 5.5};
  std::vector<double> x = {x0[0], v0[0], x0[1], v0[1], x0[2], v0[2]};
  std::vector<double> phase(p0, p0 + 3), u(3, 0.7);
  double t = 0.0;
  for (int k = 0; k < 200; ++k) {  // 200 control steps: 50 time units
    integ.Advance(x, phase, u, 0.25);
    t += 0.25;
    for (int i = 0; i < 3; ++i) phase[i] = AdvancePhase(phase[i], 1.4, 0.25);
  }
  for (int i = 0; i < 3; ++i) {
    double xe, ve;
    lin.At(x0[i], v0[i], p0[i], t, &xe, &ve);
    EXPECT_NEAR(x[2 * i], xe, 1e-8) << "state " << i;
    EXPECT_NEAR(x[2 * i + 1], ve, 1e-8) << "state " << i;
  }
}

TEST_P(IntegratorMethods, UnforcedUndampedConservesEnergy) {
  auto sys = MakeSystem("duffing", {{"delta", 0.0}, {"gamma", 0.0}});
  IntegratorOptions o;
  o.method = GetParam();
  BatchIntegrator integ(sys, o);  // default tolerances
  std::vector<double> x = {1.0, 0.0, 6.0, -2.0, -0.3, 9.0};
  auto energy = [](double p, double v) { return 0.5 * v * v + 0.5 * p * p + 0.25 * 0.04 * p * p * p * p; };
  std::vector<double> e0;
  for (int i = 0; i < 3; ++i) e0.push_back(energy(x[2 * i], x[2 * i + 1]));
  const double period = 2 * M_PI / 1.4;
  std::vector<double> phase(3, 0.0), u(3, 0.0);
  integ.Advance(x, phase, u, 100 * period);  // 100 forcing periods in one call
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(energy(x[2 * i], x[2 * i + 1]) / e0[i], 1.0, 1e-5) << "state " << i;
}

INSTANTIATE_TEST_SUITE_P(All, IntegratorMethods,
                         ::testing::Values("dp5", "dp5-per-state", "fehlberg8", "cvode-adams"));

TEST(Integrator, BatchAgreesWithSingleStates) {
  auto sys = MakeSystem("duffing");
  BatchIntegrator batch(sys), single(sys);
  std::vector<double> x = {1.0, 0.5, -4.0, 8.0, 7.0, -10.0, 0.0, 0.0};
  std::vector<double> phase = {0.0, 1.0, 3.0, 6.0}, u = {0.0, 4.0, -4.0, 1.0};
  std::vector<double> d = {1.0, 0.25, 17.3, 0.0};  // own durations, one of them zero
  std::vector<double> xb = x;
  batch.Advance(xb, phase, u, d);
  for (int i = 0; i < 4; ++i) {
    std::vector<double> xi = {x[2 * i], x[2 * i + 1]};
    single.Advance(xi, std::span(&phase[i], 1), std::span(&u[i], 1), std::span(&d[i], 1));
    EXPECT_NEAR(xb[2 * i], xi[0], 1e-6) << "state " << i;
    EXPECT_NEAR(xb[2 * i + 1], xi[1], 1e-6) << "state " << i;
  }
  EXPECT_EQ(xb[6], 0.0);  // zero duration: untouched
  EXPECT_EQ(xb[7], 0.0);
}

TEST(Integrator, SameInputsGiveBitIdenticalResultsWhateverCameBefore) {
  auto sys = MakeSystem("duffing");
  BatchIntegrator fresh(sys), used(sys);
  std::vector<double> warm = {5.0, 5.0, -1.0, 2.0};
  std::vector<double> wp = {0.3, 0.1}, wu = {2.0, -2.0};
  used.Advance(warm, wp, wu, 3.7);  // history that must not matter
  std::vector<double> a = {1.0, 2.0, 3.0, -4.0}, b = a;
  std::vector<double> phase = {0.5, 2.0}, u = {1.0, -3.0};
  fresh.Advance(a, phase, u, 0.25);
  used.Advance(b, phase, u, 0.25);
  EXPECT_EQ(a, b);
}

TEST(Integrator, ContinueEqualsOneLongerAdvance) {
  auto sys = MakeSystem("duffing");
  IntegratorOptions o;
  o.rtol = o.atol = 1e-11;
  BatchIntegrator integ(sys, o);
  std::vector<double> a = {1.0, 2.0}, b = a;
  std::vector<double> phase = {0.0}, u = {0.0};
  integ.Advance(a, phase, u, 2.0);
  integ.Continue(a, 3.0);
  integ.Advance(b, phase, u, 5.0);
  EXPECT_NEAR(a[0], b[0], 1e-8);
  EXPECT_NEAR(a[1], b[1], 1e-8);
}

TEST(Integrator, DivergingStateFailsLoudly) {
  // Softening cubic: escapes to infinity from a large state.
  auto sys = MakeSystem("duffing", {{"beta", -1.0}});
  IntegratorOptions o;
  o.max_steps = 2000;
  BatchIntegrator integ(sys, o);
  std::vector<double> x = {10.0, 10.0}, phase = {0.0}, u = {0.0};
  EXPECT_THROW(integ.Advance(x, phase, u, 100.0), std::runtime_error);
}

TEST(Integrator, BadOptionsAreRefusedByName) {
  auto bad = [](auto edit, const char* name) {
    IntegratorOptions o;
    edit(o);
    try {
      Validate(o);
      ADD_FAILURE() << name << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  bad([](IntegratorOptions& o) { o.rtol = 0.0; }, "rtol");
  bad([](IntegratorOptions& o) { o.rtol = -1e-6; }, "rtol");
  bad([](IntegratorOptions& o) { o.atol = NAN; }, "atol");
  bad([](IntegratorOptions& o) { o.max_steps = 0; }, "max_steps");
  bad([](IntegratorOptions& o) { o.initial_step = -1.0; }, "initial_step");
  bad([](IntegratorOptions& o) { o.method = "euler"; }, "euler");
}

TEST(Integrator, AdvancePhaseWraps) {
  EXPECT_NEAR(AdvancePhase(6.0, 1.4, 1.0), std::fmod(7.4, 2 * M_PI), 1e-15);
  const double p = AdvancePhase(0.0, 1.4, 2 * M_PI / 1.4);
  EXPECT_TRUE(p < 1e-12 || p > 2 * M_PI - 1e-12);
  EXPECT_GE(AdvancePhase(0.1, 1.0, -0.2), 0.0);
}

}  // namespace
}  // namespace attractor
