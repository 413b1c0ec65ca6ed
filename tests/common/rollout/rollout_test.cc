#include "common/rollout/rollout.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

// Target "LA" once |x| exceeds 3 (a crude fake: this tests the plumbing).
std::shared_ptr<testing::FunctionClassifier> CrudeBasins() {
  return std::make_shared<testing::FunctionClassifier>(
      testing::TwoNamedAttractors(),
      [](std::span<const double> o) { return std::abs(o[0]) > 3.0 ? 1 : 0; }, 3);
}

// pi(s) = 0.5 sign(v): pumps energy in.
class PumpPolicy final : public Policy {
 public:
  void Act(std::span<const double> obs, int d, std::span<double> a) const override {
    for (size_t i = 0; i < a.size(); ++i) a[i] = obs[i * d + 1] >= 0 ? 0.5 : -0.5;
  }
};

TEST(Rollout, EpisodesAreRepeatableAndSeedDependent) {
  auto sys = MakeSystem("duffing");
  RolloutConfig rc;
  rc.envs = 4;
  rc.seed = 5;
  PumpPolicy pi;
  RolloutWorker a(sys, CrudeBasins(), EpisodeConfig{}, rc),
      b(sys, CrudeBasins(), EpisodeConfig{}, rc);
  const auto ta = a.RunEpisodes(pi, 3), tb = b.RunEpisodes(pi, 3);
  ASSERT_EQ(ta.size(), 4u);
  for (size_t i = 0; i < ta.size(); ++i) {
    EXPECT_EQ(ta[i].SerializeAsString(), tb[i].SerializeAsString());
    EXPECT_EQ(ta[i].policy_version(), 3u);
  }
  EXPECT_NE(ta[0].seed(), ta[1].seed());
  const auto next = a.RunEpisodes(pi, 3);  // the streams move on
  EXPECT_NE(next[0].seed(), ta[0].seed());
  rc.seed = 6;
  RolloutWorker c(sys, CrudeBasins(), EpisodeConfig{}, rc);
  EXPECT_NE(c.RunEpisodes(pi, 3)[0].seed(), ta[0].seed());
}

// Recycle only lends memory: a worker that gets its trajectories back
// records the same bytes as one that never does, with episodes of
// different lengths reusing each other's steps.
TEST(Rollout, RecycledTrajectoriesDoNotChangeTheNextOnes) {
  auto sys = MakeSystem("duffing");
  RolloutConfig rc;
  rc.envs = 3;
  rc.seed = 11;
  PumpPolicy pi;
  RolloutWorker a(sys, CrudeBasins(), EpisodeConfig{}, rc),
      b(sys, CrudeBasins(), EpisodeConfig{}, rc);
  std::vector<int> lengths;
  for (int round = 0; round < 3; ++round) {
    auto ta = a.RunEpisodes(pi, 1);
    const auto tb = b.RunEpisodes(pi, 1);
    ASSERT_EQ(ta.size(), tb.size());
    for (size_t i = 0; i < ta.size(); ++i) {
      EXPECT_EQ(ta[i].SerializeAsString(), tb[i].SerializeAsString()) << round << " " << i;
      lengths.push_back(ta[i].steps_size());
    }
    a.Recycle(std::move(ta));
  }
  int finished = 0;
  for (int step = 0; step < 300; ++step) {
    auto ta = a.Step(pi, 2, nullptr);
    const auto tb = b.Step(pi, 2, nullptr);
    ASSERT_EQ(ta.size(), tb.size());
    for (size_t i = 0; i < ta.size(); ++i) {
      EXPECT_EQ(ta[i].SerializeAsString(), tb[i].SerializeAsString()) << step << " " << i;
      lengths.push_back(ta[i].steps_size());
    }
    finished += static_cast<int>(ta.size());
    a.Recycle(std::move(ta));
  }
  EXPECT_GT(finished, 3);
  // Long and short episodes both occurred, so steps were reused across lengths.
  EXPECT_LT(*std::min_element(lengths.begin(), lengths.end()),
            *std::max_element(lengths.begin(), lengths.end()));
}

// Several policies split the envs in equal blocks, or are refused.
TEST(Rollout, PoliciesMustSplitTheEnvsEvenly) {
  RolloutConfig rc;
  rc.envs = 3;
  RolloutWorker w(MakeSystem("duffing"), CrudeBasins(), EpisodeConfig{}, rc);
  PumpPolicy pi;
  const Policy* two[] = {&pi, &pi};
  EXPECT_THROW(w.RunEpisodes(two, 0), std::invalid_argument);
  EXPECT_THROW(w.RunEpisodes(std::span<const Policy* const>{}, 0), std::invalid_argument);
}

TEST(Rollout, NoiseStaysWithinTheBoundAndChangesActions) {
  auto sys = MakeSystem("duffing");
  RolloutConfig rc;
  rc.envs = 2;
  rc.noise.sigma = 2.0;  // large: clipping must hold
  EpisodeConfig ep;
  ep.bound = 2.0;
  RolloutWorker w(sys, CrudeBasins(), ep, rc);
  ConstantPolicy zero(0.0);
  const auto ts = w.RunEpisodes(zero, 0);
  int nonzero = 0, at_bound = 0;
  for (const auto& t : ts)
    for (const auto& s : t.steps()) {
      EXPECT_LE(std::abs(s.action()), 2.0);
      // The action before the clipping travels with the applied one.
      ASSERT_TRUE(s.has_unclipped_action());
      EXPECT_EQ(s.action(), std::clamp(s.unclipped_action(), -2.0, 2.0));
      nonzero += s.action() != 0.0;
      at_bound += std::abs(s.action()) == 2.0;
    }
  EXPECT_GT(nonzero, 0);
  EXPECT_GT(at_bound, 0);
}

TEST(Rollout, ContinuousStepsGiveConsistentTransitions) {
  auto sys = MakeSystem("duffing");
  RolloutConfig rc;
  rc.envs = 2;
  rc.noise.kind = "none";
  PumpPolicy pi;
  EpisodeConfig ep;
  RolloutWorker w(sys, CrudeBasins(), ep, rc);
  std::vector<Transition> transitions;
  std::vector<pb::Trajectory> done;
  for (int k = 0; k < 300 && done.size() < 4; ++k)
    for (auto& t : w.Step(pi, 1, &transitions)) done.push_back(std::move(t));
  ASSERT_GE(done.size(), 4u);
  EXPECT_EQ(w.env_steps(), static_cast<long>(transitions.size()));
  for (const auto& t : transitions) {
    EXPECT_EQ(t.obs.size(), 3u);
    EXPECT_NEAR(t.reward, -std::abs(t.action) * ep.bound * ep.dt + (t.terminal ? 100.0 : 0.0),
                1e-12);
    EXPECT_LE(std::abs(t.action), 1.0);
  }
  // Finished trajectories: rewards add up to the return; the ones that ended
  // early reached the target.
  for (const auto& t : done)
    EXPECT_TRUE(t.reached_target() || t.steps_size() == MaxControlSteps(ep));
  const auto& t = done.front();
  double total = 0.0;
  for (const auto& s : t.steps()) total += s.reward();
  EXPECT_DOUBLE_EQ(total, t.total_reward());
}

// The distributed learner replays a published trajectory: its transitions
// are the ones Step() produced online.
TEST(Rollout, TrajectoryTransitionsMatchTheOnlineOnes) {
  auto sys = MakeSystem("duffing");
  RolloutConfig rc;
  rc.envs = 1;
  PumpPolicy pi;
  RolloutWorker w(sys, CrudeBasins(), EpisodeConfig{}, rc);
  std::vector<Transition> online;
  std::vector<pb::Trajectory> done;
  for (int k = 0; k < 300 && done.empty(); ++k) done = w.Step(pi, 7, &online);
  ASSERT_EQ(done.size(), 1u);
  const auto replayed = ToTransitions(done.front());
  ASSERT_EQ(replayed.size(), online.size());
  for (size_t k = 0; k < online.size(); ++k) {
    EXPECT_EQ(replayed[k].obs, online[k].obs);
    EXPECT_DOUBLE_EQ(replayed[k].action, online[k].action);
    EXPECT_EQ(replayed[k].reward, online[k].reward);
    EXPECT_EQ(replayed[k].next_obs, online[k].next_obs);
    EXPECT_EQ(replayed[k].terminal, online[k].terminal);
  }
}

}  // namespace
}  // namespace attractor
