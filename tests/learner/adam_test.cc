#include "learner/adam.h"

#include <gtest/gtest.h>

namespace attractor::learner {
namespace {

using AdamD = BasicAdam<double>;

// f(p) = 0.5 sum c_i (p_i - t_i)^2, optimum p = t.
TEST(Adam, ConvergesToTheOptimumOfAQuadratic) {
  Eigen::VectorXd c(4), t(4);
  c << 1.0, 10.0, 0.1, 3.0;
  t << 1.0, -2.0, 0.5, 3.0;
  Eigen::VectorXd p = Eigen::VectorXd::Zero(4);
  AdamD adam(4, {.lr = 1e-2});
  for (int k = 0; k < 5000; ++k) adam.Step(&p, c.cwiseProduct(p - t));
  EXPECT_LT((p - t).cwiseAbs().maxCoeff(), 1e-3) << p.transpose();
  EXPECT_EQ(adam.step(), 5000);
}

TEST(Adam, FloatConvergesToo) {
  Vector<float> p = Vector<float>::Zero(2), t(2);
  t << 0.25f, -0.75f;
  Adam adam(2, {.lr = 1e-2});
  for (int k = 0; k < 3000; ++k) adam.Step(&p, p - t);
  EXPECT_LT((p - t).cwiseAbs().maxCoeff(), 1e-3f);
}

// With bias correction the first step is lr * g / (|g| + eps): lr in size.
TEST(Adam, FirstStepHasSizeLr) {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(3), g(3);
  g << 5.0, -1e-3, 100.0;
  AdamD adam(3, {.lr = 0.01});
  adam.Step(&p, g);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(p(i), -0.01 * g(i) / (std::abs(g(i)) + 1e-8), 1e-15);
  EXPECT_NEAR(adam.m()(0), 0.5, 1e-15);
  EXPECT_NEAR(adam.v()(0), 0.025, 1e-15);
}

TEST(Adam, StateRestoreContinuesIdentically) {
  Eigen::VectorXd g(2);
  g << 1.0, -2.0;
  Eigen::VectorXd p1 = Eigen::VectorXd::Zero(2), p2 = p1;
  AdamD a(2, {}), b(2, {});
  for (int k = 0; k < 3; ++k) a.Step(&p1, g * (k + 1));
  p2 = p1;
  b.SetState(a.m(), a.v(), a.step());
  a.Step(&p1, g);
  b.Step(&p2, g);
  EXPECT_EQ(p1, p2);
  EXPECT_THROW(b.SetState(Eigen::VectorXd::Zero(3), b.v(), 1), std::invalid_argument);
  EXPECT_THROW(b.SetState(b.m(), b.v(), -1), std::invalid_argument);
  EXPECT_THROW(b.Step(&p2, Eigen::VectorXd::Zero(3)), std::invalid_argument);
}

}  // namespace
}  // namespace attractor::learner
