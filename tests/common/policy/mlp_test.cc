#include "common/policy/mlp.h"

#include <gtest/gtest.h>

#include "common/errors.h"
#include "common/rng.h"
#include "testing/gradient_check.h"

namespace attractor::learner {
namespace {

using testing::MaxGradientError;
using MlpD = BasicMlp<double>;

Eigen::MatrixXd RandomMatrix(int rows, int cols, uint64_t seed, double scale = 1.0) {
  Rng rng(seed);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m(i) = rng.Uniform(-scale, scale);
  return m;
}

// A network with random (non-zero) biases, so no ReLU sits exactly at a kink.
MlpD RandomNet(Activation out) {
  MlpD net({3, 8, 7, 2}, out);
  net.Init(5);
  net.params() += RandomMatrix(static_cast<int>(net.num_params()), 1, 6, 0.1);
  return net;
}

// L = sum(c .* net(x)) for fixed random weights c, so dL/dy = c.
double Loss(MlpD& net, const Eigen::MatrixXd& x, const Eigen::MatrixXd& c) {
  return net.Forward(x).cwiseProduct(c).sum();
}

class MlpGradient : public ::testing::TestWithParam<Activation> {};

TEST_P(MlpGradient, ParameterGradientMatchesFiniteDifferences) {
  MlpD net = RandomNet(GetParam());
  const Eigen::MatrixXd x = RandomMatrix(3, 5, 1, 2.0), c = RandomMatrix(2, 5, 2);
  net.Forward(x);
  Eigen::VectorXd grad;
  net.Backward(c, &grad);
  ASSERT_EQ(grad.size(), net.num_params());
  EXPECT_LT(MaxGradientError(
                &net.params(), [&] { return Loss(net, x, c); }, grad),
            1e-7);
}

TEST_P(MlpGradient, InputGradientMatchesFiniteDifferences) {
  MlpD net = RandomNet(GetParam());
  Eigen::MatrixXd x = RandomMatrix(3, 5, 1, 2.0);
  const Eigen::MatrixXd c = RandomMatrix(2, 5, 2);
  net.Forward(x);
  const Eigen::MatrixXd dx = net.Backward(c, nullptr);
  Eigen::VectorXd xv = x.reshaped();
  const Eigen::VectorXd analytic = dx.reshaped();
  EXPECT_LT(MaxGradientError(
                &xv, [&] { return Loss(net, xv.reshaped(3, 5), c); }, analytic),
            1e-7);
}

// L = sum(c .* net(x)) + sum(k .* z^2 / 2), z the output pre-activation:
// Backward's extra dL/dz = k .* z reaches the parameters.
TEST_P(MlpGradient, PreActivationGradientMatchesFiniteDifferences) {
  MlpD net = RandomNet(GetParam());
  const Eigen::MatrixXd x = RandomMatrix(3, 5, 1, 2.0), c = RandomMatrix(2, 5, 2),
                        k = RandomMatrix(2, 5, 3);
  auto loss = [&] {
    const double out = net.Forward(x).cwiseProduct(c).sum();
    return out + 0.5 * net.OutputPreActivation().array().square().cwiseProduct(k.array()).sum();
  };
  loss();
  const Eigen::MatrixXd dz = k.cwiseProduct(net.OutputPreActivation());
  Eigen::VectorXd grad;
  net.Backward(c, &grad, &dz);
  EXPECT_LT(MaxGradientError(&net.params(), loss, grad), 1e-7);
}

INSTANTIATE_TEST_SUITE_P(Output, MlpGradient,
                         ::testing::Values(Activation::kTanh, Activation::kIdentity),
                         [](const auto& info) { return ActivationName(info.param); });

TEST(Mlp, GradientCheckDetectsAWrongGradient) {
  MlpD net = RandomNet(Activation::kTanh);
  const Eigen::MatrixXd x = RandomMatrix(3, 5, 1, 2.0), c = RandomMatrix(2, 5, 2);
  net.Forward(x);
  Eigen::VectorXd grad;
  net.Backward(c, &grad);
  grad(10) = grad(10) * 1.01 + 1e-4;
  EXPECT_GT(MaxGradientError(
                &net.params(), [&] { return Loss(net, x, c); }, grad),
            1e-5);
}

TEST(Mlp, ParameterLayoutAndCount) {
  MlpD net({3, 64, 64, 1}, Activation::kTanh);
  EXPECT_EQ(net.num_params(), 3 * 64 + 64 + 64 * 64 + 64 + 64 + 1);
  EXPECT_EQ(net.input_size(), 3);
  EXPECT_EQ(net.output_size(), 1);
  // Zero weights: the output is tanh(b_out).
  net.params()(net.num_params() - 1) = 0.5;
  const Eigen::MatrixXd y = net.Forward(Eigen::MatrixXd::Ones(3, 2));
  EXPECT_DOUBLE_EQ(y(0, 0), std::tanh(0.5));
}

TEST(Mlp, ColumnsAreIndependentSamples) {
  MlpD net = RandomNet(Activation::kTanh);
  const Eigen::MatrixXd x = RandomMatrix(3, 4, 9, 2.0);
  const Eigen::MatrixXd y = net.Forward(x);
  for (int j = 0; j < 4; ++j) {
    const Eigen::MatrixXd yj = net.Forward(x.col(j));
    EXPECT_NEAR((yj - y.col(j)).norm(), 0.0, 1e-14);
  }
}

TEST(Mlp, InitIsDeterministicSeedDependentAndBounded) {
  Mlp a({3, 128, 128, 1}, Activation::kTanh), b = a, c = a;
  a.Init(1);
  b.Init(1);
  c.Init(2);
  EXPECT_EQ(a.params(), b.params());
  EXPECT_NE(a.params(), c.params());
  // First layer: He uniform, limit sqrt(6 / 3).
  const float limit = std::sqrt(2.0f);
  EXPECT_LE(a.params().head(3 * 128).cwiseAbs().maxCoeff(), limit);
  EXPECT_GT(a.params().head(3 * 128).cwiseAbs().maxCoeff(), 0.9f * limit);
  EXPECT_EQ(a.params().segment(3 * 128, 128).cwiseAbs().maxCoeff(), 0.0f);  // biases
}

TEST(Mlp, FloatMatchesDouble) {
  MlpD d = RandomNet(Activation::kTanh);
  Mlp f(d.sizes(), Activation::kTanh);
  f.params() = d.params().cast<float>();
  const Eigen::MatrixXd x = RandomMatrix(3, 16, 3, 5.0);
  const Eigen::MatrixXd yd = d.Forward(x);
  const Eigen::MatrixXd yf = f.Forward(x.cast<float>()).cast<double>();
  EXPECT_LT((yd - yf).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(Mlp, RejectsBadShapes) {
  EXPECT_THROW(MlpD({3}, Activation::kTanh), std::invalid_argument);
  EXPECT_THROW(MlpD({3, 0, 1}, Activation::kTanh), std::invalid_argument);
  MlpD net({3, 4, 1}, Activation::kTanh);
  EXPECT_THROW(net.Forward(Eigen::MatrixXd::Zero(2, 5)), std::invalid_argument);
  net.Forward(Eigen::MatrixXd::Zero(3, 5));
  EXPECT_THROW(net.Backward(Eigen::MatrixXd::Zero(1, 4), nullptr), std::invalid_argument);
}

TEST(Activation, NamesRoundTrip) {
  for (Activation a : {Activation::kIdentity, Activation::kTanh, Activation::kRelu})
    EXPECT_EQ(ParseActivation(ActivationName(a)), a);
  EXPECT_THROW(ParseActivation("sigmoid"), InputError);
}

}  // namespace
}  // namespace attractor::learner
