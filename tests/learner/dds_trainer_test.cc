// The distributed learner's loop on fakes (tests/fakes/fake_channels.h): the
// DDPG rate limiter, staleness, CEM's batch of the current version. A
// scripted actor answers the learner's waits with real Duffing rollouts of
// the newest published policy; no DDS.
#include "learner/dds_trainer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <set>

#include "common/policy/mlp_policy.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
#include "common/rollout/rollout.h"
#include "common/systems.h"
#include "fakes/fake_channels.h"
#include "fakes/fake_classifiers.h"

namespace attractor::learner {
namespace {

using attractor::testing::FakeClock;
using attractor::testing::FakeInbox;
using attractor::testing::FakeOutbox;

class LearnerLoop : public ::testing::Test {
 protected:
  LearnerLoop()
      : system_(MakeSystem("duffing")),
        // LA from x = la_from_ on; by default never: every episode runs its 80 steps.
        reward_(std::make_shared<attractor::testing::FunctionClassifier>(
            attractor::testing::TwoNamedAttractors(),
            [this](std::span<const double> o) { return o[0] < la_from_ ? 0 : 1; }, 3)),
        truth_(system_, attractor::testing::TwoNamedAttractors()),
        trajectories_(&clock_),
        other_learners_(&clock_) {
    config_.bounds = {4.0};
    config_.evaluate = false;
    config_.seed = 3;
    trajectories_.on_empty = [this] { Answer(); };
    trajectories_.pop_seconds = 1e-6;  // the learner's work after a pop comes later
  }

  // The newest snapshot on the Policy topic.
  const pb::PolicySnapshot& Newest() const { return policies_.sent.back(); }
  std::set<uint64_t> DistinctVersions() const {
    std::set<uint64_t> v;
    for (const auto& s : policies_.sent) v.insert(s.version());
    return v;
  }

  // One rollout of snapshot s (its episode config), tagged with its version.
  pb::Trajectory Rollout(const pb::PolicySnapshot& s) {
    Domain domain;
    SystemFromProto(s.system(), &domain);
    const EpisodeConfig ep = FromProto(s.episode(), reward_->attractors(), domain);
    RolloutConfig rc;
    rc.seed = 100 + rollouts_++;
    RolloutWorker worker(system_, reward_, ep, rc);
    const MlpPolicy policy(MlpFromProto(s.actor()), ObservationScaler(domain));
    auto done = worker.RunEpisodes(policy, s.version());
    return done.at(0);
  }

  // The scripted actor: by default one rollout of the newest policy.
  void Answer() {
    if (policies_.sent.empty()) return;
    if (script_ && script_()) return;
    trajectories_.Push(Rollout(Newest()));
  }

  DdsTrainResult Run() {
    const LearnerChannels channels{
        policies_, episode_policies_, reports_, trajectories_, other_learners_, clock_, {}};
    return TrainOverChannels(system_, reward_, truth_, config_, options_, channels, nullptr);
  }

  double la_from_ = 100.0;
  SystemPtr system_;
  std::shared_ptr<attractor::testing::FunctionClassifier> reward_;
  GroundTruthLabeler truth_;
  TrainerConfig config_;
  DdsRunOptions options_;
  FakeClock clock_;
  FakeOutbox<pb::PolicySnapshot> policies_, episode_policies_;
  FakeOutbox<pb::EvalReport> reports_;
  FakeInbox<pb::Trajectory> trajectories_;
  FakeInbox<pb::PolicySnapshot> other_learners_;
  std::function<bool()> script_;  // true: it answered instead of the default
  int rollouts_ = 0;
};

// updates_per_step updates per used environment step, once the replay buffer
// holds min_replay (64) transitions: with 1, every step from the 64th on.
TEST_F(LearnerLoop, DdpgAppliesOneUpdatePerUsedStepAfterWarmUp) {
  config_.algo = "ddpg";
  config_.episodes = 3;
  const DdsTrainResult r = Run();
  EXPECT_EQ(r.stats.used, 3);
  EXPECT_EQ(r.stats.used_env_steps, 3 * 80);
  EXPECT_EQ(r.stats.updates, r.stats.used_env_steps - 63);
  EXPECT_EQ(r.stats.stale, 0);
  ASSERT_EQ(r.train.stages.size(), 1u);
  EXPECT_EQ(r.train.stages[0].env_steps, 3 * 80);
  // The actors explore with the learner's noise (the default OU here).
  EXPECT_EQ(policies_.sent.front().noise().kind(), "ou");
  EXPECT_EQ(policies_.sent.front().noise().sigma(), 0.3);
  // Every episode's policy went to the evaluator, then one flagged final.
  ASSERT_EQ(episode_policies_.sent.size(), 4u);
  EXPECT_TRUE(episode_policies_.sent.back().final());
  EXPECT_TRUE(policies_.sent.back().final());
}

// With 0.5, every second step (the credit carries over).
TEST_F(LearnerLoop, DdpgHalfAnUpdatePerStep) {
  config_.algo = "ddpg";
  config_.episodes = 3;
  config_.updates_per_step = 0.5;
  const DdsTrainResult r = Run();
  EXPECT_EQ(r.stats.used_env_steps, 240);
  // Calls at steps 2, 4, ..., 240; those from step 64 on update.
  EXPECT_EQ(r.stats.updates, 120 - 31);
}

// A trajectory more than max_staleness publications behind, one of an earlier
// learner incarnation and one of another stage are dropped (stale), never
// learned from; the rest are used.
TEST_F(LearnerLoop, DdpgDropsStaleTrajectories) {
  config_.algo = "ddpg";
  config_.episodes = 8;
  options_.max_staleness = 4;
  options_.publish_every = 20;
  bool sent_old = false, sent_other = false;
  script_ = [&] {
    const auto versions = DistinctVersions();
    if (!sent_old && versions.size() > 6) {
      pb::Trajectory t = Rollout(policies_.sent.front());  // 6+ publications behind
      trajectories_.Push(t);
      t.set_policy_version((uint64_t{1} << 40) | t.policy_version());  // another incarnation
      trajectories_.Push(t);
      pb::Trajectory other = Rollout(Newest());
      other.mutable_episode()->set_bound(2.0);  // another stage
      trajectories_.Push(other);
      sent_old = sent_other = true;
      return true;
    }
    return false;
  };
  const DdsTrainResult r = Run();
  ASSERT_TRUE(sent_old && sent_other);
  EXPECT_EQ(r.stats.stale, 3);
  EXPECT_EQ(r.stats.stale_other_stage, 1);  // the one of another stage
  EXPECT_EQ(r.stats.used, 8);
  EXPECT_EQ(r.stats.trajectories, 11);
  EXPECT_LE(r.stats.max_staleness, 4);
}

// An actor behind a slow link: every trajectory of actor 7 is rolled out
// with the policy 6 publications older than the newest (its round trip), and
// arrives at once. Staleness counts only publications beyond the least lag
// of its last 16 trajectories, so once its window holds that lag (the first
// trajectories came when fewer versions existed) every one is used; a
// trajectory 6 behind among an actor's fresh ones is still stale
// (DdpgDropsStaleTrajectories).
TEST_F(LearnerLoop, DdpgAllowsAnActorsSteadyLinkLag) {
  config_.algo = "ddpg";
  config_.episodes = 40;
  options_.max_staleness = 4;
  options_.publish_every = 20;
  int pushed = 0;
  script_ = [&] {
    if (++pushed > 200) return true;  // then the learner's idle timeout ends a failing run
    std::vector<const pb::PolicySnapshot*> distinct;
    for (const auto& s : policies_.sent)
      if (distinct.empty() || distinct.back()->version() != s.version()) distinct.push_back(&s);
    const size_t lag = std::min<size_t>(6, distinct.size() - 1);
    pb::Trajectory t = Rollout(*distinct[distinct.size() - 1 - lag]);
    t.set_actor_id(7);
    trajectories_.Push(t);
    return true;
  };
  const DdsTrainResult r = Run();
  EXPECT_EQ(r.stats.used, 40);
  EXPECT_GT(r.stats.stale, 0) << "the lag came before the window knew it";
  EXPECT_LE(r.stats.stale, 16);
  EXPECT_GT(r.stats.mean_link_lag, 3.0);
  EXPECT_GE(r.stats.max_staleness, 6);
}

// The DDPG production budget: six scripted actors answer each wait with one
// trajectory each, except those the newest snapshot pauses. An 80-step
// episode feeds 1.6 publications of 50 updates, so six at a time would mostly
// go stale; the budget pauses the recently used actors instead. Against the
// same run without a per-version limit (no budget, nobody paused): fewer
// stale trajectories, a paused actor is always one used before, and the
// producers rotate (every actor is used).
TEST_F(LearnerLoop, DdpgBudgetPausesRecentlyUsedActors) {
  config_.algo = "ddpg";
  config_.episodes = 30;
  trajectories_.peers = 6;
  for (int id = 0; id < 6; ++id)
    trajectories_.peers_by_name["attractor-actor-" + std::to_string(id)] = 1;
  std::set<uint32_t> answered;
  int paused_snapshots = 0;
  bool paused_unused = false;
  script_ = [&] {
    const pb::PolicySnapshot& s = Newest();
    if (s.paused_actors_size() > 0) ++paused_snapshots;
    for (uint32_t id = 0; id < 6; ++id) {
      const auto& p = s.paused_actors();
      if (std::find(p.begin(), p.end(), id) != p.end()) {
        paused_unused = paused_unused || !answered.count(id);
        continue;
      }
      pb::Trajectory t = Rollout(s);
      t.set_actor_id(id);
      trajectories_.Push(t);
      answered.insert(id);
    }
    return true;
  };
  options_.max_trajectories_per_version = 0;  // no limit: no budget
  const DdsTrainResult unlimited = Run();
  EXPECT_EQ(paused_snapshots, 0);
  policies_.sent.clear();
  answered.clear();
  options_.max_trajectories_per_version = 1;
  const DdsTrainResult budget = Run();
  std::printf("stale: %lld of %lld without the budget, %lld of %lld with it (%d snapshots paused)\n",
              static_cast<long long>(unlimited.stats.stale),
              static_cast<long long>(unlimited.stats.trajectories),
              static_cast<long long>(budget.stats.stale),
              static_cast<long long>(budget.stats.trajectories), paused_snapshots);
  EXPECT_GT(paused_snapshots, 0);
  EXPECT_FALSE(paused_unused);
  EXPECT_LT(budget.stats.stale * unlimited.stats.trajectories,
            unlimited.stats.stale * budget.stats.trajectories);  // a smaller stale share
  EXPECT_EQ(budget.stats.used_per_actor.size(), 6u);
}

// CEM: the episode's batch is the first N trajectories of the published
// version; a trajectory of the previous version is stale.
TEST_F(LearnerLoop, CemBatchIsTheCurrentVersionOnly) {
  config_.algo = "cem";
  config_.episodes = 2;
  config_.cem.trajectories = 4;
  la_from_ = 1.0;  // reachable: successful trajectories make an elite, the fit a new version
  std::optional<pb::PolicySnapshot> first;
  bool sent_stale = false;
  script_ = [&] {
    if (!first) first = Newest();
    if (!sent_stale && Newest().version() != first->version()) {
      trajectories_.Push(Rollout(*first));  // the previous version
      sent_stale = true;
      return true;
    }
    return false;
  };
  const DdsTrainResult r = Run();
  ASSERT_TRUE(sent_stale);
  EXPECT_EQ(r.stats.used, 8);
  EXPECT_EQ(r.stats.stale, 1);
  EXPECT_EQ(r.stats.stale_other_stage, 0);  // of this stage, another version
  // Actors are asked for ceil(N / actors) = 4 trajectories per version (one actor).
  EXPECT_EQ(policies_.sent.front().max_trajectories_per_version(), 4u);
}

// --min-actors 2: nothing is published while one actor has joined; once the
// second one's writer matches, the run goes as usual.
TEST_F(LearnerLoop, MinActorsWaitsForTheActors) {
  config_.algo = "ddpg";
  config_.episodes = 2;
  options_.min_actors = 2;
  trajectories_.peers_by_name = {{"attractor-actor-0", 1}, {"someone-else", 1}};
  int published_while_waiting = 0;
  clock_.on_sleep = [&] {
    published_while_waiting += static_cast<int>(policies_.sent.size());
    if (clock_.sleeps == 5) trajectories_.peers_by_name["attractor-actor-1"] = 1;
  };
  const DdsTrainResult r = Run();
  EXPECT_EQ(clock_.sleeps, 5);
  EXPECT_EQ(published_while_waiting, 0);
  EXPECT_EQ(r.stats.used, 2);
  EXPECT_EQ(r.stats.max_actors, 2);
}

// Too few actors for idle_timeout (fake time): the learner fails, naming how
// many joined, having published nothing.
TEST_F(LearnerLoop, MinActorsTimesOut) {
  config_.algo = "cem";
  config_.episodes = 1;
  options_.min_actors = 3;
  options_.idle_timeout = 2.0;
  trajectories_.peers_by_name = {{"attractor-actor-0", 1}, {"attractor-actor-1", 1}};
  try {
    Run();
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("only 2 of 3 actors (--min-actors) joined in 2 s"),
              std::string::npos)
        << e.what();
  }
  EXPECT_GE(clock_.sleeps, 40);  // 2 s in steps of 50 ms
  EXPECT_TRUE(policies_.sent.empty());
}

// No trajectory for idle_timeout (fake time): the learner fails, naming it.
TEST_F(LearnerLoop, NoActorsTimesOut) {
  config_.algo = "ddpg";
  config_.episodes = 1;
  options_.idle_timeout = 3.0;
  script_ = [] { return true; };  // the actor never answers
  try {
    Run();
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no trajectory arrived for 3 s"), std::string::npos)
        << e.what();
  }
  // The actors are told to stop anyway.
  ASSERT_FALSE(policies_.sent.empty());
  EXPECT_TRUE(policies_.sent.back().final());
}

}  // namespace
}  // namespace attractor::learner
