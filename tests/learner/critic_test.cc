#include "learner/critic.h"

#include <gtest/gtest.h>

#include "common/rng.h"
#include "testing/gradient_check.h"

namespace attractor::learner {
namespace {

using testing::MaxGradientError;
using CriticD = BasicCritic<double>;

Eigen::MatrixXd RandomMatrix(int rows, int cols, uint64_t seed, double scale = 1.0) {
  Rng rng(seed);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m(i) = rng.Uniform(-scale, scale);
  return m;
}

CriticD RandomCritic() {
  CriticD q(3, 1, 9, 7);
  q.Init(4);
  q.params() += RandomMatrix(static_cast<int>(q.num_params()), 1, 8, 0.1);
  return q;
}

double Loss(CriticD& q, const Eigen::MatrixXd& s, const Eigen::MatrixXd& a,
            const Eigen::MatrixXd& c) {
  return q.Forward(s, a).cwiseProduct(c).sum();
}

TEST(Critic, ParameterGradientMatchesFiniteDifferences) {
  CriticD q = RandomCritic();
  const Eigen::MatrixXd s = RandomMatrix(3, 6, 1, 3.0), a = RandomMatrix(1, 6, 2);
  const Eigen::MatrixXd c = RandomMatrix(1, 6, 3);
  q.Forward(s, a);
  Eigen::VectorXd grad;
  q.Backward(c, &grad);
  ASSERT_EQ(grad.size(), q.num_params());
  EXPECT_LT(MaxGradientError(
                &q.params(), [&] { return Loss(q, s, a, c); }, grad),
            1e-7);
}

TEST(Critic, ActionGradientMatchesFiniteDifferences) {
  CriticD q = RandomCritic();
  const Eigen::MatrixXd s = RandomMatrix(3, 6, 1, 3.0), c = RandomMatrix(1, 6, 3);
  Eigen::MatrixXd a = RandomMatrix(1, 6, 2);
  q.Forward(s, a);
  const Eigen::MatrixXd da = q.Backward(c, nullptr);
  ASSERT_EQ(da.rows(), 1);
  ASSERT_EQ(da.cols(), 6);
  Eigen::VectorXd av = a.reshaped();
  const Eigen::VectorXd analytic = da.reshaped();
  EXPECT_LT(MaxGradientError(
                &av, [&] { return Loss(q, s, av.reshaped(1, 6), c); }, analytic),
            1e-7);
}

TEST(Critic, GradientCheckDetectsAWrongGradient) {
  CriticD q = RandomCritic();
  const Eigen::MatrixXd s = RandomMatrix(3, 6, 1, 3.0), a = RandomMatrix(1, 6, 2);
  const Eigen::MatrixXd c = RandomMatrix(1, 6, 3);
  q.Forward(s, a);
  Eigen::VectorXd grad;
  q.Backward(c, &grad);
  grad(3) += 1e-3;  // a first-layer weight
  EXPECT_GT(MaxGradientError(
                &q.params(), [&] { return Loss(q, s, a, c); }, grad),
            1e-5);
}

TEST(Critic, PaperShape) {
  Critic q;
  EXPECT_EQ(q.state_dim(), 3);
  EXPECT_EQ(q.action_dim(), 1);
  EXPECT_EQ(q.num_params(), (3 * 128 + 128) + (129 * 128 + 128) + (128 + 1));
}

TEST(Critic, FloatMatchesDoubleAndInitIsDeterministic) {
  CriticD d = RandomCritic();
  BasicCritic<float> f(3, 1, 9, 7);
  f.params() = d.params().cast<float>();
  const Eigen::MatrixXd s = RandomMatrix(3, 10, 5, 5.0), a = RandomMatrix(1, 10, 6);
  const Eigen::MatrixXd qd = d.Forward(s, a);
  const Eigen::MatrixXd qf = f.Forward(s.cast<float>(), a.cast<float>()).cast<double>();
  EXPECT_LT((qd - qf).cwiseAbs().maxCoeff(), 1e-5);
  Critic x, y;
  x.Init(3);
  y.Init(3);
  EXPECT_EQ(x.params(), y.params());
}

TEST(Critic, RejectsBadShapes) {
  Critic q;
  EXPECT_THROW(q.Forward(Matrix<float>::Zero(2, 4), Matrix<float>::Zero(1, 4)),
               std::invalid_argument);
  EXPECT_THROW(q.Forward(Matrix<float>::Zero(3, 4), Matrix<float>::Zero(1, 3)),
               std::invalid_argument);
}

}  // namespace
}  // namespace attractor::learner
