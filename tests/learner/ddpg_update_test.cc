#include "learner/ddpg_update.h"

#include <gtest/gtest.h>

#include <limits>

#include "common/rng.h"

namespace attractor::learner {
namespace {

// A synthetic minibatch: states in the paper's domain, actions in [-1, 1],
// reward r = -|a| + x / 10, s' a small perturbation of s.
template <typename T>
BasicTransitionBatch<T> MakeBatch(int n, uint64_t seed, double done = 0.0) {
  Rng rng(seed);
  BasicTransitionBatch<T> b;
  b.s.resize(3, n);
  b.s2.resize(3, n);
  b.a.resize(1, n);
  b.r.resize(1, n);
  b.done = Matrix<T>::Constant(1, n, static_cast<T>(done));
  for (int j = 0; j < n; ++j) {
    const double x = rng.Uniform(-10, 10), v = rng.Uniform(-15, 15), phi = rng.Uniform(0, 6.28);
    const double a = rng.Uniform(-1, 1);
    b.s.col(j) << T(x), T(v), T(phi);
    b.s2.col(j) << T(x + 0.25 * v / 15), T(v + a), T(phi + 0.35);
    b.a(0, j) = T(a);
    b.r(0, j) = T(-std::abs(a) + x / 10);
  }
  return b;
}

DdpgOptions SmallOptions() {
  DdpgOptions o;
  o.actor_hidden = {16, 16};
  o.critic_hidden1 = o.critic_hidden2 = 16;
  o.seed = 3;
  return o;
}

TEST(Ddpg, PaperDefaults) {
  const DdpgOptions o;
  EXPECT_EQ(o.gamma, 0.9);
  EXPECT_EQ(o.tau, 0.1);
  EXPECT_EQ(o.actor_lr, 1e-4);
  EXPECT_EQ(o.critic_lr, 1e-3);
  EXPECT_EQ(o.minibatch, 64);
  Ddpg ddpg(o);
  EXPECT_EQ(ddpg.actor().sizes(), (std::vector<int>{3, 128, 128, 1}));
  EXPECT_EQ(ddpg.actor().output_activation(), Activation::kTanh);
  EXPECT_EQ(ddpg.critic().hidden1(), 128);
  EXPECT_EQ(ddpg.critic().hidden2(), 128);
  EXPECT_EQ(ddpg.target_actor().params(), ddpg.actor().params());
  EXPECT_EQ(ddpg.target_critic().params(), ddpg.critic().params());
}

// done = 1: y = r, a fixed regression target, so the critic loss must fall.
TEST(Ddpg, TerminalTransitionsCriticLossFalls) {
  Ddpg ddpg(SmallOptions());
  const TransitionBatch b = MakeBatch<float>(64, 1, 1.0);
  const double first = ddpg.Update(b).critic_loss;
  double last = first;
  for (int k = 0; k < 500; ++k) last = ddpg.Update(b).critic_loss;
  EXPECT_LT(last, 0.1 * first) << first << " -> " << last;
  EXPECT_EQ(ddpg.applied(), 501);
  EXPECT_EQ(ddpg.refused(), 0);
}

// Bootstrapped targets: with s' = s, done = 0 and r = x / 10 whatever the
// action, Q*(s, a) = r / (1 - gamma) = x. The critic must approach it.
TEST(Ddpg, BootstrappedCriticConvergesToKnownFixedPoint) {
  Ddpg ddpg(SmallOptions());
  TransitionBatch probe;
  double first_loss = 0, last_loss = 0;
  const int kUpdates = 3000, kWindow = 100;
  for (int k = 0; k < kUpdates; ++k) {
    TransitionBatch b = MakeBatch<float>(64, 100 + k);
    b.s2 = b.s;
    b.r = b.s.row(0) / 10;
    const DdpgUpdateResult r = ddpg.Update(b);
    ASSERT_EQ(r.status, UpdateStatus::kApplied);
    if (k < kWindow) first_loss += r.critic_loss;
    if (k >= kUpdates - kWindow) last_loss += r.critic_loss;
    probe = b;
  }
  const Matrix<float> err = ddpg.critic().Forward(probe.s, probe.a) - probe.s.row(0);
  const double rms = std::sqrt(err.squaredNorm() / 64.0);
  EXPECT_LT(rms, 0.5) << "Q* = x has rms 5.8 over the batch";
  EXPECT_LT(last_loss, first_loss);
}

// O(1) network inputs: the domain scaled to [-1, 1] (raw states of size 10
// saturate the tanh output at initialization).
Matrix<float> Normalized(const Matrix<float>& s) {
  return Eigen::Vector3f(0.1f, 1 / 15.0f, 1 / 3.14f).asDiagonal() * s;
}

// done = 1, r = -(a - 0.5)^2: the actor must move pi(s) towards 0.5.
TEST(Ddpg, ActorMovesTowardsTheBestAction) {
  DdpgOptions o = SmallOptions();
  o.actor_lr = 1e-3;
  o.critic_hidden1 = o.critic_hidden2 = 64;  // 16 units locate the maximum only to ~0.1
  Ddpg ddpg(o);
  for (int k = 0; k < 3000; ++k) {
    TransitionBatch b = MakeBatch<float>(64, 100 + k, 1.0);
    b.s = Normalized(b.s);
    b.s2 = Normalized(b.s2);
    b.r = -(b.a.array() - 0.5f).square();
    ASSERT_EQ(ddpg.Update(b).status, UpdateStatus::kApplied);
  }
  const TransitionBatch test = MakeBatch<float>(256, 7);
  const Matrix<float> pi = ddpg.actor().Forward(Normalized(test.s));
  EXPECT_NEAR(pi.mean(), 0.5, 0.1);
  EXPECT_LT((pi.array() - 0.5f).abs().maxCoeff(), 0.3);
}

// The preact_penalty variant. An actor whose tanh output is saturated (its
// pre-activation z = 15 everywhere, beyond float32's ~9 where tanh' rounds to 0)
// while the critic prefers a = 0.5: with the paper's loss it never moves (the
// collapse of the boundary-truth DDPG runs); with the penalty it comes back.
TEST(Ddpg, PreactPenaltyUnsaturatesTheActor) {
  auto run = [](double penalty) {
    DdpgOptions o = SmallOptions();
    o.actor_lr = 1e-2;
    o.critic_hidden1 = o.critic_hidden2 = 64;
    o.preact_penalty = penalty;
    Ddpg ddpg(o);
    // Saturate: output layer weights 0, bias 15.
    auto& p = ddpg.actor().params();
    p.tail(17).setZero();
    p(p.size() - 1) = 15.0f;
    ddpg.target_actor().params() = p;
    for (int k = 0; k < 2000; ++k) {
      TransitionBatch b = MakeBatch<float>(64, 100 + k, 1.0);
      b.s = Normalized(b.s);
      b.s2 = Normalized(b.s2);
      b.r = -(b.a.array() - 0.5f).square();
      const DdpgUpdateResult r = ddpg.Update(b);
      EXPECT_EQ(r.status, UpdateStatus::kApplied);
      if (penalty == 0.0) {
        EXPECT_EQ(r.actor_penalty, 0.0);
      }
    }
    const TransitionBatch test = MakeBatch<float>(256, 7);
    return Matrix<float>(ddpg.actor().Forward(Normalized(test.s)));
  };
  const Matrix<float> paper = run(0.0), variant = run(1e-2);
  EXPECT_GT(paper.minCoeff(), 0.999f) << "the saturated actor should stay at +1";
  EXPECT_NEAR(variant.mean(), 0.5, 0.15);
  EXPECT_LT(variant.maxCoeff(), 0.95f);
}

// The penalty's loss is lambda mean z^2 and it is 0 by default (the paper's).
TEST(Ddpg, PreactPenaltyReportedAndOffByDefault) {
  EXPECT_EQ(DdpgOptions{}.preact_penalty, 0.0);
  DdpgOptions o = SmallOptions();
  o.preact_penalty = 0.5;
  BasicDdpg<double> ddpg(o);
  const BasicTransitionBatch<double> b = MakeBatch<double>(16, 4);
  BasicMlp<double> linear(ddpg.actor().sizes(), Activation::kIdentity);
  linear.params() = ddpg.actor().params();
  const double expected = 0.5 * linear.Forward(b.s).array().square().mean();
  const DdpgUpdateResult r = ddpg.Update(b);
  ASSERT_EQ(r.status, UpdateStatus::kApplied);
  EXPECT_NEAR(r.actor_penalty, expected, 1e-12 * std::max(1.0, expected));
  EXPECT_GT(r.actor_penalty, 0.0);
}

TEST(Ddpg, SoftUpdateMovesTargetsByTau) {
  BasicDdpg<double> ddpg(SmallOptions());
  // Make the targets differ from the online networks first.
  ddpg.target_actor().params().setConstant(0.5);
  ddpg.target_critic().params().setConstant(-0.25);
  const Eigen::VectorXd ta = ddpg.target_actor().params(), tc = ddpg.target_critic().params();
  ASSERT_EQ(ddpg.Update(MakeBatch<double>(8, 2)).status, UpdateStatus::kApplied);
  const Eigen::VectorXd& a = ddpg.actor().params();
  const Eigen::VectorXd& c = ddpg.critic().params();
  EXPECT_LT((ddpg.target_actor().params() - (0.1 * a + 0.9 * ta)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((ddpg.target_critic().params() - (0.1 * c + 0.9 * tc)).cwiseAbs().maxCoeff(), 1e-15);
}

// The target uses the target networks: y = r + gamma (1 - done) Q'(s', pi'(s')).
TEST(Ddpg, CriticLossUsesTheTargetNetworks) {
  BasicDdpg<double> ddpg(SmallOptions());
  const BasicTransitionBatch<double> b = MakeBatch<double>(16, 4);
  BasicMlp<double> actor = ddpg.target_actor();
  BasicCritic<double> target = ddpg.target_critic(), online = ddpg.critic();
  const Eigen::MatrixXd a2 = actor.Forward(b.s2);
  const Eigen::MatrixXd y = b.r + 0.9 * target.Forward(b.s2, a2);
  const double expected = (online.Forward(b.s, b.a) - y).squaredNorm() / 16;
  EXPECT_NEAR(ddpg.Update(b).critic_loss, expected, 1e-12);
}

TEST(Ddpg, NonFiniteRewardIsRefusedAndChangesNothing) {
  for (float bad :
       {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), 1e30f}) {
    Ddpg ddpg(SmallOptions());
    ddpg.Update(MakeBatch<float>(64, 5));
    const Ddpg before = ddpg;
    TransitionBatch b = MakeBatch<float>(64, 6);
    b.r(0, 7) = bad;
    const DdpgUpdateResult r = ddpg.Update(b);
    EXPECT_EQ(r.status, UpdateStatus::kRefusedNonFinite) << bad;
    EXPECT_EQ(ddpg.refused(), 1);
    EXPECT_EQ(ddpg.applied(), 1);
    EXPECT_EQ(ddpg.actor().params(), before.actor().params());
    EXPECT_EQ(ddpg.critic().params(), before.critic().params());
    EXPECT_EQ(ddpg.target_actor().params(), before.target_actor().params());
    EXPECT_EQ(ddpg.target_critic().params(), before.target_critic().params());
    EXPECT_EQ(ddpg.critic_optimizer().step(), 1);
    EXPECT_EQ(ddpg.actor_optimizer().step(), 1);
    // The learner is still usable afterwards.
    EXPECT_EQ(ddpg.Update(MakeBatch<float>(64, 7)).status, UpdateStatus::kApplied);
  }
}

TEST(Ddpg, NonFiniteStateIsRefused) {
  Ddpg ddpg(SmallOptions());
  TransitionBatch b = MakeBatch<float>(64, 6);
  b.s2(1, 3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(ddpg.Update(b).status, UpdateStatus::kRefusedNonFinite);
  EXPECT_EQ(ddpg.refused(), 1);
}

TEST(Ddpg, SameSeedGivesBitIdenticalParameters) {
  Ddpg a(DdpgOptions{.seed = 11}), b(DdpgOptions{.seed = 11}), c(DdpgOptions{.seed = 12});
  for (int k = 0; k < 20; ++k) {
    const TransitionBatch batch = MakeBatch<float>(64, 1000 + k);
    a.Update(batch);
    b.Update(batch);
    c.Update(batch);
  }
  EXPECT_EQ(a.actor().params(), b.actor().params());
  EXPECT_EQ(a.critic().params(), b.critic().params());
  EXPECT_EQ(a.target_actor().params(), b.target_actor().params());
  EXPECT_EQ(a.target_critic().params(), b.target_critic().params());
  EXPECT_EQ(a.actor_optimizer().m(), b.actor_optimizer().m());
  EXPECT_NE(a.actor().params(), c.actor().params());
}

TEST(Ddpg, RejectsInconsistentBatch) {
  Ddpg ddpg(SmallOptions());
  TransitionBatch b = MakeBatch<float>(8, 1);
  b.r.resize(1, 7);
  EXPECT_THROW(ddpg.Update(b), std::invalid_argument);
}

}  // namespace
}  // namespace attractor::learner
