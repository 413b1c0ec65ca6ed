// The actor's loop on fakes (tests/fakes/fake_channels.h): version handling,
// the rate limit and its throttle, the idle timeout. Real Duffing rollouts,
// a fake reward classifier and a fake clock; no DDS.
#include "actor/actor_process.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <span>
#include <sstream>

#include "common/policy/mlp.h"
#include "common/policy/mlp_policy.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
#include "common/systems.h"
#include "fakes/fake_channels.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

using testing::FakeClock;
using testing::FakeInbox;
using testing::FakeOutbox;

class ActorLoop : public ::testing::Test {
 protected:
  ActorLoop() : system_(MakeSystem("duffing")), policies_(&clock_) {
    // SA left of x = 1, LA right of it: episodes start in SA and end at T2
    // or when pushed across.
    basins_.system = system_;
    basins_.classifier = std::make_shared<testing::FunctionClassifier>(
        testing::TwoNamedAttractors(), [](std::span<const double> o) { return o[0] < 1.0 ? 0 : 1; },
        3);
    options_.envs = 1;
    options_.idle_timeout = 5.0;
    options_.throttle_wait = 1.0;
    net_.Init(3);
  }

  pb::PolicySnapshot Snapshot(uint64_t version, double bound = 4.0, uint32_t limit = 1) const {
    pb::PolicySnapshot s;
    s.set_version(version);
    s.set_algorithm("ddpg");
    *s.mutable_system() = ToProto(*system_, system_->DefaultDomain());
    EpisodeConfig ep;
    ep.bound = bound;
    *s.mutable_episode() = ToProto(ep, basins_.classifier->attractors());
    *s.mutable_actor() = ToProto(net_);
    s.set_max_trajectories_per_version(limit);
    return s;
  }
  pb::PolicySnapshot Final() const {
    pb::PolicySnapshot s = Snapshot(999);
    s.set_final(true);
    return s;
  }

  ActorExit Run() {
    return RunActorLoop(system_, basins_, options_, policies_, trajectories_, clock_, nullptr,
                        &stats_, nullptr);
  }
  std::vector<uint64_t> Versions() const {
    std::vector<uint64_t> v;
    for (const auto& t : trajectories_.sent) v.push_back(t.policy_version());
    return v;
  }

  SystemPtr system_;
  RewardBasins basins_;
  ActorOptions options_;
  Mlp net_{{3, 8, 1}, Activation::kTanh};
  FakeClock clock_;
  FakeInbox<pb::PolicySnapshot> policies_;
  FakeOutbox<pb::Trajectory> trajectories_;
  ActorStats stats_;
};

// An older version is ignored, a newer one replaces the policy: trajectories
// carry 5, then 7, never 3.
TEST_F(ActorLoop, TakesNewerVersionsIgnoresOlderOnes) {
  policies_.Push(Snapshot(5));
  int step = 0;
  policies_.on_empty = [&] {  // the actor waits at its limit of 1 per version
    if (step == 0) {
      policies_.Push(Snapshot(3));
      policies_.Push(Snapshot(7));
    } else {
      policies_.Push(Final());
    }
    ++step;
  };
  EXPECT_EQ(Run(), ActorExit::kFinal);
  EXPECT_EQ(Versions(), (std::vector<uint64_t>{5, 7}));
  EXPECT_EQ(stats_.versions, 2);
  EXPECT_EQ(stats_.first_version, 5u);
  EXPECT_EQ(stats_.last_version, 7u);
  EXPECT_EQ(stats_.stage_changes, 0);
  for (const auto& t : trajectories_.sent) {
    EXPECT_GT(t.steps_size(), 0);
    for (const auto& s : t.steps()) EXPECT_LE(std::abs(s.action()), 4.0);
  }
}

// The same version published again lets a rate-limited actor go on at once.
TEST_F(ActorLoop, RepublishedVersionLetsItGoOn) {
  policies_.Push(Snapshot(5));
  int step = 0;
  policies_.on_empty = [&] { policies_.Push(step++ < 2 ? Snapshot(5) : Final()); };
  EXPECT_EQ(Run(), ActorExit::kFinal);
  EXPECT_EQ(Versions(), (std::vector<uint64_t>{5, 5, 5}));
  EXPECT_EQ(stats_.versions, 1);  // one distinct version
}

// At its limit with nothing new, the actor waits throttle_wait, then goes on
// with the same version (a learner that waits for more never deadlocks).
TEST_F(ActorLoop, ThrottleWaitThenGoesOn) {
  policies_.Push(Snapshot(5));
  const double start = clock_.Now();
  policies_.on_empty = [&] {
    if (trajectories_.sent.size() >= 2) policies_.Push(Final());
  };
  EXPECT_EQ(Run(), ActorExit::kFinal);
  EXPECT_EQ(Versions(), (std::vector<uint64_t>{5, 5}));
  EXPECT_GT(clock_.Now() - start, options_.throttle_wait);  // it waited for the second
  EXPECT_LT(clock_.Now() - start, options_.idle_timeout);
}

// DDPG: an actor that a publication pauses (paused_actors) publishes
// nothing under it and waits for the next one; under the others it
// publishes (publications come at once here, so it never reaches
// throttle_wait).
TEST_F(ActorLoop, PausedByAPublicationItWaitsForTheNext) {
  options_.actor_id = 1;
  uint64_t publication = 0;
  auto next = [&] {
    pb::PolicySnapshot s = Snapshot(10 + publication);
    if (publication % 3 != 0) {  // publications 0, 3, 6 leave actor 1 alone
      s.add_paused_actors(0);
      s.add_paused_actors(1);
    } else {
      s.add_paused_actors(2);
    }
    ++publication;
    return s;
  };
  policies_.Push(next());
  policies_.on_empty = [&] { policies_.Push(publication < 9 ? next() : Final()); };
  const double start = clock_.Now();
  EXPECT_EQ(Run(), ActorExit::kFinal);
  EXPECT_EQ(Versions(), (std::vector<uint64_t>{10, 13, 16}));
  EXPECT_LT(clock_.Now() - start, options_.throttle_wait);
}

// Paused, with no publication after it (the producers it waits for may be
// gone): after throttle_wait the actor goes on.
TEST_F(ActorLoop, PausedWaitsAtMostThrottleWait) {
  options_.actor_id = 1;
  pb::PolicySnapshot s = Snapshot(5);
  s.add_paused_actors(1);
  policies_.Push(s);
  const double start = clock_.Now();
  policies_.on_empty = [&] {
    if (!trajectories_.sent.empty()) policies_.Push(Final());
  };
  EXPECT_EQ(Run(), ActorExit::kFinal);
  EXPECT_EQ(Versions(), (std::vector<uint64_t>{5}));
  EXPECT_GT(clock_.Now() - start, options_.throttle_wait);
}

// No Trajectory reader matched: nothing is published (it would reach
// nobody); once one matches, the actor goes on. --log-published logs each.
TEST_F(ActorLoop, PublishesOnlyWithAMatchedReader) {
  trajectories_.peers = 0;
  options_.log_published = true;
  policies_.Push(Snapshot(5));
  int waits = 0;
  policies_.on_empty = [&] {
    EXPECT_TRUE(trajectories_.sent.empty() || trajectories_.peers == 1);
    if (++waits == 3) trajectories_.peers = 1;  // the learner's reader matched
    if (trajectories_.sent.size() >= 1) policies_.Push(Final());
  };
  std::ostringstream log;
  EXPECT_EQ(RunActorLoop(system_, basins_, options_, policies_, trajectories_, clock_, &log,
                         &stats_, nullptr),
            ActorExit::kFinal);
  EXPECT_GE(waits, 3);
  ASSERT_FALSE(trajectories_.sent.empty());
  EXPECT_NE(log.str().find("published trajectory 0 (1 in all)"), std::string::npos) << log.str();
}

// Another episode config is a new stage: the worker is rebuilt, and the new
// stage's version is taken even if it is not higher.
TEST_F(ActorLoop, NewStageRebuildsTheWorker) {
  policies_.Push(Snapshot(5, 4.0));
  int step = 0;
  policies_.on_empty = [&] { policies_.Push(step++ == 0 ? Snapshot(2, 2.0) : Final()); };
  EXPECT_EQ(Run(), ActorExit::kFinal);
  EXPECT_EQ(Versions(), (std::vector<uint64_t>{5, 2}));
  EXPECT_EQ(stats_.stage_changes, 1);
  for (const auto& s : trajectories_.sent.back().steps()) EXPECT_LE(std::abs(s.action()), 2.0);
}

// No learner at all: kNoLearner after idle_timeout (of fake time).
TEST_F(ActorLoop, NoLearnerTimesOut) {
  EXPECT_EQ(Run(), ActorExit::kNoLearner);
  EXPECT_TRUE(trajectories_.sent.empty());
  EXPECT_GE(policies_.waits, 50);  // 5 s in 0.1 s waits
}

// A learner that stops publishing: kIdle after idle_timeout without a new version.
TEST_F(ActorLoop, SilentLearnerIsIdle) {
  options_.throttle_wait = 100.0;  // stays at the limit
  policies_.Push(Snapshot(5));
  EXPECT_EQ(Run(), ActorExit::kIdle);
  EXPECT_EQ(Versions(), (std::vector<uint64_t>{5}));
}

// The snapshot's noise is what the actor explores with: with "none" from the
// learner every step's action before clipping is F pi(s) exactly; with no
// noise field (an older learner) the actor's own --noise (OU) is added. A
// noise the actor cannot run is refused.
TEST_F(ActorLoop, RollsOutWithTheLearnersNoise) {
  const MlpPolicy policy(net_, ObservationScaler(system_->DefaultDomain()));
  auto max_deviation = [&] {
    double worst = 0.0;
    for (const auto& t : trajectories_.sent)
      for (const auto& step : t.steps()) {
        double a = 0.0;
        policy.Act(std::span<const double>(step.observation().data(), 3), 3,
                   std::span<double>(&a, 1));
        worst = std::max(worst, std::abs(step.unclipped_action() - 4.0 * a));
      }
    return worst;
  };
  pb::PolicySnapshot quiet = Snapshot(5);
  NoiseConfig none;
  none.kind = "none";
  *quiet.mutable_noise() = ToProto(none);
  policies_.Push(quiet);
  policies_.on_empty = [&] { policies_.Push(Final()); };
  EXPECT_EQ(Run(), ActorExit::kFinal);
  ASSERT_FALSE(trajectories_.sent.empty());
  EXPECT_LT(max_deviation(), 1e-9);

  trajectories_.sent.clear();
  policies_.Push(Snapshot(5));  // no noise field
  EXPECT_EQ(Run(), ActorExit::kFinal);
  ASSERT_FALSE(trajectories_.sent.empty());
  EXPECT_GT(max_deviation(), 0.1);

  pb::PolicySnapshot bad = Snapshot(5);
  NoiseConfig pink;
  pink.kind = "pink";
  *bad.mutable_noise() = ToProto(pink);
  policies_.Push(bad);
  EXPECT_THROW(Run(), InputError);
}

// A snapshot of another system (other parameters) is refused, not rolled out.
TEST_F(ActorLoop, SnapshotOfAnotherSystemRefused) {
  pb::PolicySnapshot s = Snapshot(5);
  s.mutable_system()->mutable_params(0)->set_value(0.123);
  policies_.Push(s);
  EXPECT_THROW(Run(), InputError);
  EXPECT_TRUE(trajectories_.sent.empty());
}

}  // namespace
}  // namespace attractor
