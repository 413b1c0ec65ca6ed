#include "learner/cem_fit.h"

#include <gtest/gtest.h>

#include "common/rng.h"

namespace attractor::learner {
namespace {

// An elite set whose action is a simple function of the state: a / F = tanh(x).
struct EliteSet {
  Matrix<float> s, a;
};
EliteSet MakeElite(int n, uint64_t seed) {
  Rng rng(seed);
  EliteSet e{Matrix<float>(3, n), Matrix<float>(1, n)};
  for (int j = 0; j < n; ++j) {
    const double x = rng.Uniform(-3, 3), v = rng.Uniform(-3, 3), phi = rng.Uniform(0, 6.28);
    e.s.col(j) << float(x), float(v), float(phi);
    e.a(0, j) = float(std::tanh(x));
  }
  return e;
}

double Mse(Mlp& policy, const EliteSet& e) {
  return (policy.Forward(e.s) - e.a).squaredNorm() / static_cast<double>(e.s.cols());
}

TEST(CemFit, DefaultsAreThePapers) {
  const CemFitOptions o;
  EXPECT_EQ(o.minibatch, 128);
  EXPECT_EQ(o.epochs, 10);
  EXPECT_EQ(CemPolicySizes(), (std::vector<int>{3, 64, 64, 1}));
}

TEST(CemFit, ReducesMseAndReproducesTanhX) {
  Mlp policy(CemPolicySizes(), Activation::kTanh);
  policy.Init(1);
  Adam adam(policy.num_params(), {.lr = 1e-3});
  Rng rng(2);
  const EliteSet train = MakeElite(1900, 3), test = MakeElite(500, 4);
  const double before = Mse(policy, test);
  const CemFitResult r = FitCemPolicy(train.s, train.a, {}, &policy, &adam, &rng);
  EXPECT_EQ(r.steps, 10 * 15);  // ceil(1900 / 128) = 15 minibatches a pass
  EXPECT_EQ(r.refused, 0);
  EXPECT_LT(r.last_epoch_mse, r.first_epoch_mse);
  EXPECT_LT(Mse(policy, test), 0.5 * before);
  // Longer: the fit reproduces the target function on unseen states.
  FitCemPolicy(train.s, train.a, {.epochs = 200}, &policy, &adam, &rng);
  EXPECT_LT(Mse(policy, test), 1e-3);
  Matrix<float> probe(3, 1);
  probe << 0.5f, 1.0f, 2.0f;
  EXPECT_NEAR(policy.Forward(probe)(0, 0), std::tanh(0.5f), 0.05);
}

TEST(CemFit, SameSeedBitIdenticalOtherSeedDifferent) {
  const EliteSet e = MakeElite(300, 5);
  auto fit = [&](uint64_t shuffle_seed) {
    Mlp policy(CemPolicySizes(), Activation::kTanh);
    policy.Init(7);
    Adam adam(policy.num_params(), {});
    Rng rng(shuffle_seed);
    FitCemPolicy(e.s, e.a, {.epochs = 3}, &policy, &adam, &rng);
    return Vector<float>(policy.params());
  };
  EXPECT_EQ(fit(1), fit(1));
  EXPECT_NE(fit(1), fit(2));
}

TEST(CemFit, NonFiniteTargetsAreSkippedNotApplied) {
  EliteSet e = MakeElite(200, 6);
  e.a(0, 0) = std::numeric_limits<float>::quiet_NaN();
  Mlp policy(CemPolicySizes(), Activation::kTanh);
  policy.Init(1);
  Adam adam(policy.num_params(), {});
  Rng rng(1);
  const CemFitResult r =
      FitCemPolicy(e.s, e.a, {.epochs = 1, .minibatch = 200}, &policy, &adam, &rng);
  EXPECT_EQ(r.refused, 1);
  EXPECT_EQ(r.steps, 0);
  EXPECT_TRUE(policy.params().allFinite());
}

TEST(CemFit, RejectsMismatchedShapes) {
  Mlp policy(CemPolicySizes(), Activation::kTanh);
  Adam adam(policy.num_params(), {});
  Rng rng(1);
  EXPECT_THROW(FitCemPolicy(Matrix<float>(3, 5), Matrix<float>(1, 4), {}, &policy, &adam, &rng),
               std::invalid_argument);
  EXPECT_THROW(FitCemPolicy(Matrix<float>(2, 5), Matrix<float>(1, 5), {}, &policy, &adam, &rng),
               std::invalid_argument);
}

}  // namespace
}  // namespace attractor::learner
