#include "common/rollout/evaluation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

class EvaluationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    system_ = MakeSystem("duffing");
    set_ = new AttractorSet(DiscoverAttractors(system_));
  }
  static void TearDownTestSuite() { delete set_; }
  EpisodeConfig SaToLa() const {
    EpisodeConfig ep;
    ep.from = set_->Find("SA");
    ep.to = set_->Find("LA");
    return ep;
  }
  static SystemPtr system_;
  static AttractorSet* set_;
};
SystemPtr EvaluationTest::system_;
AttractorSet* EvaluationTest::set_ = nullptr;

// pi(s) = sign(v): bang-bang in phase with the velocity pumps energy in.
class PumpPolicy final : public Policy {
 public:
  void Act(std::span<const double> obs, int d, std::span<double> a) const override {
    for (size_t i = 0; i < a.size(); ++i) a[i] = obs[i * d + 1] >= 0 ? 1.0 : -1.0;
  }
};

// Several policies in one batch give each one's own evaluation, bit for bit:
// episodes of different lengths, successes verified by the ground truth.
TEST_F(EvaluationTest, AllEqualsOneByOne) {
  auto reward = std::make_shared<GroundTruthLabeler>(system_, *set_);
  GroundTruthLabeler verify(system_, *set_);
  EvalConfig c;
  c.rollouts = 12;
  const PumpPolicy pump;
  const ConstantPolicy none(0.0), push(0.6);
  const Policy* policies[] = {&pump, &none, &push};
  const auto all = EvaluateAll(policies, system_, reward, verify, SaToLa(), c);
  ASSERT_EQ(all.size(), 3u);
  for (size_t p = 0; p < 3; ++p) {
    const EvalResult one = Evaluate(*policies[p], system_, reward, verify, SaToLa(), c);
    EXPECT_EQ(all[p].rollouts, one.rollouts) << p;
    EXPECT_EQ(all[p].success, one.success) << p;
    EXPECT_EQ(all[p].verified_success, one.verified_success) << p;
    EXPECT_EQ(all[p].mean_return, one.mean_return) << p;
    EXPECT_EQ(all[p].std_return, one.std_return) << p;
    EXPECT_EQ(all[p].mean_control_time, one.mean_control_time) << p;
    EXPECT_EQ(all[p].mean_impulse, one.mean_impulse) << p;
    EXPECT_EQ(all[p].max_impulse, one.max_impulse) << p;
    EXPECT_EQ(all[p].env_steps, one.env_steps) << p;
    EXPECT_EQ(all[p].example.SerializeAsString(), one.example.SerializeAsString()) << p;
  }
  // The pump switches (and ends early), doing nothing never does.
  EXPECT_GT(all[0].success, 0.0);
  EXPECT_EQ(all[1].success, 0.0);
  EXPECT_LT(all[0].env_steps, all[1].env_steps);
}

TEST_F(EvaluationTest, NoControlNeverSucceedsAndCostsNothing) {
  auto truth = std::make_shared<GroundTruthLabeler>(system_, *set_);
  GroundTruthLabeler verify(system_, *set_);
  EvalConfig c;
  c.rollouts = 10;
  const auto r = Evaluate(ConstantPolicy(0.0), system_, truth, verify, SaToLa(), c);
  EXPECT_EQ(r.rollouts, 10);
  EXPECT_EQ(r.success, 0.0);
  EXPECT_EQ(r.verified_success, 0.0);
  EXPECT_EQ(r.mean_return, 0.0);
  EXPECT_EQ(r.mean_impulse, 0.0);
  EXPECT_DOUBLE_EQ(r.mean_control_time, 20.0);  // all of T2
  EXPECT_EQ(r.env_steps, 800);
}

TEST_F(EvaluationTest, PumpingSucceedsAndTheGroundTruthAgrees) {
  auto truth = std::make_shared<GroundTruthLabeler>(system_, *set_);
  GroundTruthLabeler verify(system_, *set_);
  EvalConfig c;
  c.rollouts = 20;
  const auto r = Evaluate(PumpPolicy(), system_, truth, verify, SaToLa(), c);
  EXPECT_GE(r.success, 0.9);
  EXPECT_EQ(r.verified_success, r.success);  // the reward test is the ground truth here
  EXPECT_GT(r.mean_impulse, 0.0);
  // |a| = F = 4 at every step: impulse = 4 * control time.
  EXPECT_NEAR(r.mean_impulse, 4.0 * r.mean_control_time, 1e-9);
  EXPECT_GT(r.std_return, 0.0);
  EXPECT_GT(r.example.steps_size(), 0);
}

TEST_F(EvaluationTest, AWrongRewardClassifierIsCaughtByVerification) {
  // The reward test says "target" as soon as x > 0 (and "initial" otherwise):
  // episodes end within a half oscillation, counted as successes, but only
  // those whose state happened to be in LA's basin (about half: the liar's
  // "initial basin" x <= 0 holds both basins) are confirmed.
  auto liar = std::make_shared<testing::FunctionClassifier>(
      *set_, [](std::span<const double> o) { return o[0] > 0 ? 1 : 0; }, 3);
  GroundTruthLabeler verify(system_, *set_);
  EvalConfig c;
  c.rollouts = 30;
  EpisodeConfig ep = SaToLa();
  const auto r = Evaluate(ConstantPolicy(0.0), system_, liar, verify, ep, c);
  EXPECT_GT(r.success, 0.9);
  EXPECT_LT(r.verified_success, 0.8);
  EXPECT_LT(r.verified_success, r.success - 0.15);
}

TEST_F(EvaluationTest, SameSeedSameInitialStates) {
  auto truth = std::make_shared<GroundTruthLabeler>(system_, *set_);
  GroundTruthLabeler verify(system_, *set_);
  EvalConfig c;
  c.rollouts = 5;
  const auto a = Evaluate(ConstantPolicy(0.3), system_, truth, verify, SaToLa(), c);
  const auto b = Evaluate(ConstantPolicy(0.3), system_, truth, verify, SaToLa(), c);
  EXPECT_EQ(a.example.SerializeAsString(), b.example.SerializeAsString());
  c.rollouts = 0;
  EXPECT_THROW(Evaluate(ConstantPolicy(0.3), system_, truth, verify, SaToLa(), c), InputError);
}

}  // namespace
}  // namespace attractor
