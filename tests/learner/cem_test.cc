#include "learner/cem.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"
#include "common/policy/policy.h"
#include "common/rollout/rollout.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor::learner {
namespace {

// A trajectory of n steps at observation (x, 0, 0) with action a (bound 4).
pb::Trajectory Make(int n, double x, double a, bool reached, double ret, uint64_t version) {
  pb::Trajectory t;
  t.mutable_episode()->set_bound(4.0);
  for (int i = 0; i < n; ++i) {
    auto* s = t.add_steps();
    s->add_observation(x);
    s->add_observation(0.0);
    s->add_observation(1.0);
    s->set_action(a);
    s->set_reward(ret / n);
  }
  for (double v : {x, 0.0, 1.0}) t.add_final_observation(v);
  t.set_reached_target(reached);
  t.set_total_reward(ret);
  t.set_policy_version(version);
  return t;
}

ObservationScaler Scaler() { return ObservationScaler(MakeSystem("duffing")->DefaultDomain()); }

// The policy's action a / F at the observation (5, 0, 1) the tests fit at.
double ActionAtFive(const CemLearner& cem) {
  MlpPolicy pi(cem.policy(), Scaler());
  const std::vector<double> obs = {5.0, 0.0, 1.0};
  double a = 0.0;
  pi.Act(obs, 3, std::span(&a, 1));
  return a;
}

TEST(Cem, FitsTheEliteOfTheSuccessfulTrajectories) {
  CemOptions o;
  o.elite_fraction = 0.5;
  o.fit.epochs = 200;
  CemLearner cem(o, Scaler());
  // Two successful trajectories, the better one pushes +4 at x = 5; the worse
  // one (outside the elite half) pushes -4 at x = -5; the failed one is ignored.
  const std::vector<pb::Trajectory> ts = {Make(20, 5.0, 4.0, true, 90.0, 0),
                                          Make(20, -5.0, -4.0, true, 50.0, 0),
                                          Make(20, 0.0, -4.0, false, -20.0, 0)};
  const auto r = cem.Learn(ts);
  EXPECT_TRUE(r.fitted);
  EXPECT_EQ(r.used, 3);
  EXPECT_EQ(r.successful, 2);
  EXPECT_EQ(r.elite_pairs, 20);
  EXPECT_EQ(cem.version(), 1u);
  const double a = ActionAtFive(cem);
  EXPECT_GT(a, 0.9);  // fitted to a / F = 1
}

// The archive variant chooses the elite across episodes: an earlier, better
// trajectory outranks this episode's worse one.
TEST(Cem, ArchiveKeepsTheElitePairsOfEarlierEpisodes) {
  for (int archive : {1, 2}) {
    CemOptions o;
    o.elite_fraction = 0.5;
    o.fit.epochs = 200;
    o.archive_episodes = archive;
    CemLearner cem(o, Scaler());
    ASSERT_TRUE(cem.Learn({Make(20, 5.0, 4.0, true, 90.0, 0)}).fitted);
    const auto r = cem.Learn({Make(20, 5.0, -4.0, true, 10.0, 1)});
    ASSERT_TRUE(r.fitted);
    EXPECT_EQ(r.elite_pairs, archive == 1 ? 10 : 20);
    const double a = ActionAtFive(cem);
    if (archive == 1)
      EXPECT_LT(a, -0.5) << "the paper's CEM fits this episode's pairs only";
    else
      EXPECT_GT(a, 0.5) << "the archive's better pairs should win";
    cem.ClearArchive();
    EXPECT_EQ(cem.Learn({Make(20, 5.0, -4.0, true, 10.0, 2)}).elite_pairs, 10);
  }
}

// The unclipped target (the default): two successful trajectories at the
// same state, one clipped at +F (its actor's pi + noise was 1.5 F), one at
// -F / 2. The clipped target ("action" its old name) averages the clipped
// actions, (1 - 0.5) / 2 = 0.25; the unclipped one the actor's actions before
// the clipping, (1.5 - 0.5) / 2 = 0.5.
TEST(Cem, UnclippedTargetFitsTheActionsBeforeTheClipping) {
  EXPECT_EQ(CemOptions{}.target, "unclipped")
      << "the paper variant's target (README, CEM ablation)";
  for (const std::string target : {"clipped", "action", "unclipped"}) {
    CemOptions o;
    o.elite_fraction = 1.0;
    o.fit.epochs = 300;
    o.target = target;
    CemLearner cem(o, Scaler());
    auto clipped = Make(20, 5.0, 4.0, true, 80.0, 0);
    for (auto& s : *clipped.mutable_steps()) s.set_unclipped_action(6.0);
    auto inside = Make(20, 5.0, -2.0, true, 80.0, 0);
    for (auto& s : *inside.mutable_steps()) s.set_unclipped_action(-2.0);
    ASSERT_TRUE(cem.Learn({clipped, inside}).fitted);
    const double a = ActionAtFive(cem);
    EXPECT_NEAR(a, target == "unclipped" ? 0.5 : 0.25, 0.05) << target;
  }
}

TEST(Cem, TargetOfAStep) {
  pb::Step s;
  s.set_action(2.0);  // applied, at the bound 2
  EXPECT_DOUBLE_EQ(CemTarget(s, 2.0, "action"), 1.0);
  EXPECT_DOUBLE_EQ(CemTarget(s, 2.0, "unclipped"), 1.0) << "no unclipped action: a / F";
  s.set_unclipped_action(3.0);
  EXPECT_DOUBLE_EQ(CemTarget(s, 2.0, "action"), 1.0) << "the clipped target ignores it";
  EXPECT_DOUBLE_EQ(CemTarget(s, 2.0, "clipped"), 1.0) << "the clipped target ignores it";
  EXPECT_DOUBLE_EQ(CemTarget(s, 2.0, "unclipped"), 1.5);
  auto t = Make(5, 1.0, 1.0, true, 50.0, 0);
  t.mutable_steps(1)->set_unclipped_action(NAN);
  EXPECT_EQ(CheckTrajectory(t, 3), "non-finite unclipped action");
}

TEST(Cem, StaleAndMalformedTrajectoriesAreCountedNotUsed) {
  CemLearner cem(CemOptions{}, Scaler());
  auto nan = Make(5, 1.0, 1.0, true, 50.0, 0);
  nan.mutable_steps(2)->set_observation(0, NAN);
  auto beyond = Make(5, 1.0, 4.5, true, 50.0, 0);  // |a| > F
  auto short_obs = Make(5, 1.0, 1.0, true, 50.0, 0);
  short_obs.mutable_steps(0)->mutable_observation()->RemoveLast();
  const auto r = cem.Learn({Make(5, 1.0, 1.0, true, 50.0, 7), nan, beyond, short_obs});
  EXPECT_FALSE(r.fitted);
  EXPECT_EQ(cem.stale(), 1);
  EXPECT_EQ(cem.rejected(), 3);
  EXPECT_EQ(cem.version(), 0u);
  EXPECT_NE(CheckTrajectory(beyond, 3), "");
  EXPECT_EQ(CheckTrajectory(Make(5, 1.0, 1.0, true, 50.0, 0), 3), "");
  auto short_final = Make(5, 1.0, 1.0, true, 50.0, 0);
  short_final.mutable_final_observation()->RemoveLast();
  EXPECT_EQ(CheckTrajectory(short_final, 3), "final observation size");
  auto nan_final = Make(5, 1.0, 1.0, true, 50.0, 0);
  nan_final.set_final_observation(1, NAN);
  EXPECT_EQ(CheckTrajectory(nan_final, 3), "non-finite final observation");
}

// A trajectory an actor would send: -|a| dt per step, the success reward on
// the last step when it reached the target (x > 2 is LA's basin below).
pb::Trajectory Paid(bool reached) {
  pb::Trajectory t = Make(5, reached ? 3.0 : 0.0, 1.0, reached, 0.0, 0);
  auto* e = t.mutable_episode();
  e->set_dt(0.2);
  e->set_success_reward(100.0);
  e->set_to_attractor("LA");
  double total = 0.0;
  for (auto& s : *t.mutable_steps()) total += (s.set_reward(-0.2), -0.2);
  if (reached) {
    t.mutable_steps(4)->set_reward(-0.2 + 100.0);
    total += 100.0;
  }
  t.set_total_reward(total);
  return t;
}

TEST(Cem, RewardsMustBeWhatTheEpisodePays) {
  testing::FunctionClassifier basins(
      testing::TwoNamedAttractors(), [](std::span<const double> o) { return o[0] > 2 ? 1 : 0; }, 3);
  EXPECT_EQ(CheckRewards(Paid(false), basins, 1), "");
  EXPECT_EQ(CheckRewards(Paid(true), basins, 1), "");
  // Poison: inflated rewards, the return kept consistent.
  auto poison = Paid(false);
  for (auto& s : *poison.mutable_steps()) s.set_reward(1000.0);
  poison.set_total_reward(5000.0);
  EXPECT_EQ(CheckRewards(poison, basins, 1), "reward of step 0 is not what the episode pays");
  // A return that is not the sum.
  auto sum = Paid(false);
  sum.set_total_reward(50.0);
  EXPECT_EQ(CheckRewards(sum, basins, 1), "return is not the sum of the rewards");
  // The success reward on a step that is not the last.
  auto early = Paid(true);
  early.mutable_steps(2)->set_reward(-0.2 + 100.0);
  early.mutable_steps(4)->set_reward(-0.2);
  EXPECT_EQ(CheckRewards(early, basins, 1), "reward of step 2 is not what the episode pays");
  // A claimed success that does not end in the target basin.
  auto claimed = Paid(true);
  claimed.set_final_observation(0, -1.0);
  EXPECT_EQ(CheckRewards(claimed, basins, 1),
            "claims the target basin, the learner's classifier disagrees");
  EXPECT_EQ(CheckRewards(Paid(true), basins, kUndecided), "unknown target attractor 'LA'");
  // Reached and left a limit at once; a limit penalty (default 100) paid.
  auto both = Paid(true);
  both.set_limit_violated(true);
  EXPECT_EQ(CheckRewards(both, basins, 1), "reached the target and left a limit");
  auto left = Paid(false);
  left.set_limit_violated(true);
  left.mutable_steps(4)->set_reward(-0.2 - 100.0);
  left.set_total_reward(-1.0 - 100.0);
  EXPECT_EQ(CheckRewards(left, basins, 1), "");
}

TEST(Cem, BadOptionsAreRefused) {
  CemOptions o;
  o.elite_fraction = 0.0;
  EXPECT_THROW(CemLearner(o, Scaler()), InputError);
  o = {};
  o.trajectories = 0;
  EXPECT_THROW(CemLearner(o, Scaler()), InputError);
  o = {};
  o.target = "sign";
  EXPECT_THROW(CemLearner(o, Scaler()), InputError);
  for (auto edit : std::vector<void (*)(CemOptions&)>{
           [](CemOptions& c) { c.elite = "steps"; }, [](CemOptions& c) { c.rho = NAN; },
           [](CemOptions& c) { c.adam = "reset"; }, [](CemOptions& c) { c.no_success = "any"; },
           [](CemOptions& c) { c.start = "fixed"; }}) {
    o = {};
    edit(o);
    EXPECT_THROW(CemLearner(o, Scaler()), InputError);
  }
}

// ---- the ablation switches (README, "CEM ablation") ----

// Elite "pairs": the ceil(p n) pairs with the largest returns, ties in
// arrival order, whatever trajectory they belong to.
TEST(CemElite, PairsAreRankedByTheirTrajectorysReturn) {
  // Trajectory 0: 3 pairs at return 10; trajectory 1: 1 pair at 50;
  // trajectory 2: 4 pairs at 10 (ties with trajectory 0).
  const std::vector<EliteCandidate> c = {{10, 0}, {10, 0}, {10, 0}, {50, 1},
                                         {10, 2}, {10, 2}, {10, 2}, {10, 2}};
  EXPECT_EQ(SelectElite(c, "pairs", 0.5, 0.0), (std::vector<size_t>{3, 0, 1, 2}))
      << "half of the 8 pairs: the best, then the first ties; trajectory 2 is cut";
  EXPECT_EQ(SelectElite(c, "pairs", 0.01, 0.0), (std::vector<size_t>{3})) << "at least one";
  EXPECT_EQ(SelectElite(c, "pairs", 1.0, 0.0).size(), 8u);
  EXPECT_TRUE(SelectElite({}, "pairs", 0.8, 0.0).empty());
}

// Elite "trajectories": the trajectories above rho, the best ceil(p m) of
// them, every pair of each.
TEST(CemElite, TrajectoriesAboveRhoKeepAllTheirPairs) {
  const std::vector<EliteCandidate> c = {{10, 0}, {10, 0}, {10, 0}, {50, 1},
                                         {10, 2}, {10, 2}, {10, 2}, {10, 2}, {-5, 3}};
  // m = 3 above rho = 0; ceil(0.5 * 3) = 2: trajectory 1 and the first of the ties.
  EXPECT_EQ(SelectElite(c, "trajectories", 0.5, 0.0), (std::vector<size_t>{3, 0, 1, 2}));
  // p = 1: trajectories 1, 0, 2 whole; trajectory 3 is below rho.
  EXPECT_EQ(SelectElite(c, "trajectories", 1.0, 0.0).size(), 8u);
  EXPECT_EQ(SelectElite(c, "trajectories", 1.0, 20.0), (std::vector<size_t>{3}));
  EXPECT_TRUE(SelectElite(c, "trajectories", 1.0, 50.0).empty()) << "strictly above rho";
  EXPECT_EQ(SelectElite(c, "trajectories", 1.0, -10.0).size(), 9u);
  // Where the two differ: a long, expensive trajectory's pairs fill the
  // bottom of the ranking, so "pairs" at p keeps more trajectories than p of them.
  std::vector<EliteCandidate> d;
  for (int t = 0; t < 4; ++t) d.push_back({90.0 - t, t});  // four short ones
  for (int i = 0; i < 8; ++i) d.push_back({40.0, 4});      // one long one
  std::vector<int64_t> by_pairs, by_trajectories;
  for (size_t i : SelectElite(d, "pairs", 0.8, 0.0)) by_pairs.push_back(d[i].trajectory);
  for (size_t i : SelectElite(d, "trajectories", 0.8, 0.0))
    by_trajectories.push_back(d[i].trajectory);
  EXPECT_EQ(by_pairs, (std::vector<int64_t>{0, 1, 2, 3, 4, 4, 4, 4, 4, 4}))
      << "10 of 12 pairs: part of the long trajectory";
  EXPECT_EQ(by_trajectories, (std::vector<int64_t>{0, 1, 2, 3})) << "4 of 5 trajectories";
}

TEST(Cem, TrajectoryEliteFitsWholeTrajectories) {
  for (const char* elite : {"pairs", "trajectories"}) {
    CemOptions o;
    o.elite = elite;
    CemLearner cem(o, Scaler());
    // Four short good trajectories and one long worse one (8 + 40 pairs).
    std::vector<pb::Trajectory> ts;
    for (int i = 0; i < 4; ++i) ts.push_back(Make(2, 1.0, 1.0, true, 90.0 - i, 0));
    ts.push_back(Make(40, 1.0, 1.0, true, 40.0, 0));
    const auto r = cem.Learn(ts);
    ASSERT_TRUE(r.fitted) << elite;
    EXPECT_EQ(r.elite_pairs, std::string(elite) == "pairs" ? 39 : 8) << elite;
  }
}

// No trajectory succeeded: "skip" keeps the policy and its version (today);
// "fit" fits the elite of all the episode's trajectories by return.
TEST(Cem, NoSuccessSkipsOrFitsTheBestFailures) {
  for (const char* mode : {"skip", "fit"}) {
    CemOptions o;
    o.no_success = mode;
    o.elite_fraction = 0.5;
    o.fit.epochs = 200;
    CemLearner cem(o, Scaler());
    const Mlp before = cem.policy();
    // The better failure (return -5) pushes +4 at x = 5, the worse (-60) -4.
    const auto r = cem.Learn(
        {Make(20, 5.0, 4.0, false, -5.0, 0), Make(20, 5.0, -4.0, false, -60.0, 0)});
    EXPECT_EQ(r.successful, 0);
    if (std::string(mode) == "skip") {
      EXPECT_FALSE(r.fitted);
      EXPECT_FALSE(r.fallback);
      EXPECT_EQ(cem.version(), 0u);
      EXPECT_EQ(cem.policy().params(), before.params());
      continue;
    }
    ASSERT_TRUE(r.fitted);
    EXPECT_TRUE(r.fallback);
    EXPECT_EQ(r.elite_pairs, 20);
    EXPECT_EQ(cem.version(), 1u);
    const double a = ActionAtFive(cem);
    EXPECT_GT(a, 0.5) << "fitted to the better failure";
    // With a success the fallback is not used, and failures stay out.
    const auto s = cem.Learn(
        {Make(10, 5.0, 4.0, true, 60.0, 1), Make(20, 5.0, -4.0, false, -1.0, 1)});
    EXPECT_FALSE(s.fallback);
    EXPECT_EQ(s.elite_pairs, 5);
  }
}

// Trajectory elite with a threshold no success passes: nothing qualifies,
// so "skip" skips and "fit" ranks every trajectory, successes included.
TEST(Cem, NoSuccessFallbackAppliesWhenNoneIsAboveRho) {
  CemOptions o;
  o.elite = "trajectories";
  o.rho = 80.0;
  o.elite_fraction = 1.0;
  CemLearner skip(o, Scaler());
  const std::vector<pb::Trajectory> ts = {Make(10, 5.0, 4.0, true, 60.0, 0),
                                          Make(20, 5.0, -4.0, false, -1.0, 0)};
  EXPECT_FALSE(skip.Learn(ts).fitted);
  o.no_success = "fit";
  CemLearner fit(o, Scaler());
  const auto r = fit.Learn(ts);
  EXPECT_TRUE(r.fallback);
  EXPECT_EQ(r.elite_pairs, 30);
}

TEST(Cem, RestartOptimizerForgetsTheMoments) {
  CemLearner cem(CemOptions{}, Scaler());
  ASSERT_TRUE(cem.Learn({Make(20, 5.0, 4.0, true, 90.0, 0)}).fitted);
  ASSERT_GT(cem.optimizer().step(), 0);
  ASSERT_GT(cem.optimizer().m().squaredNorm(), 0.0f);
  const auto params = cem.policy().params();
  cem.RestartOptimizer();
  EXPECT_EQ(cem.optimizer().step(), 0);
  EXPECT_EQ(cem.optimizer().m().squaredNorm(), 0.0f);
  EXPECT_EQ(cem.optimizer().v().squaredNorm(), 0.0f);
  EXPECT_EQ(cem.optimizer().options().lr, 1e-3);
  EXPECT_EQ(cem.policy().params(), params) << "the policy is kept";
}

}  // namespace
}  // namespace attractor::learner

namespace attractor::learner {
namespace {

// Randomized trajectories (common/randomization.h) as an actor sends them:
// real episodes of Duffing with gamma drawn per episode, a constant push.
TEST(Cem, RandomizedTrajectoriesAreCheckedAgainstTheirDrawnSystem) {
  const SystemPtr system = MakeSystem("duffing");
  NominalSystem nominal{system, DiscoverAttractors(system), LabelerOptions{}};
  auto never = std::make_shared<testing::FunctionClassifier>(
      nominal.attractors, [](std::span<const double>) -> int { throw std::logic_error("model"); },
      3);
  EpisodeConfig ep;
  ep.randomization.ranges = {{"gamma", 0.9, 1.1}};
  RolloutConfig rc;
  rc.envs = 8;
  rc.noise.kind = "none";
  rc.seed = 5;
  RolloutWorker worker(system, never, ep, rc);
  const std::vector<pb::Trajectory> ts = worker.RunEpisodes(ConstantPolicy(4.0), 0);
  int reached = 0;
  for (const pb::Trajectory& t : ts) {
    ASSERT_EQ(t.drawn_params_size(), 1);
    EXPECT_EQ(CheckRewards(t, *never, 1, &nominal), "");  // honest: accepted
    reached += t.reached_target();
    // A draw that is not the seed's.
    pb::Trajectory other = t;
    other.mutable_drawn_params(0)->set_value(t.drawn_params(0).value() + 1e-9);
    EXPECT_EQ(CheckRewards(other, *never, 1, &nominal),
              "drawn parameters are not the draw of its seed");
    other = t;
    other.set_seed(t.seed() + 1);
    EXPECT_EQ(CheckRewards(other, *never, 1, &nominal),
              "drawn parameters are not the draw of its seed");
    other = t;
    other.clear_drawn_params();
    EXPECT_EQ(CheckRewards(other, *never, 1, &nominal),
              "drawn parameters are not the draw of its seed");
    // A learner that does not randomize refuses them.
    EXPECT_EQ(CheckRewards(t, *never, 1), "randomized trajectory, this learner does not randomize");
    // Drawn parameters without ranges.
    other = t;
    other.mutable_episode()->clear_randomize();
    EXPECT_EQ(CheckRewards(other, *never, 1, &nominal), "drawn parameters without randomization");
    if (t.reached_target()) {
      // A claimed success that ends at SA's point of the drawn system.
      other = t;
      const auto& sa = nominal.attractors.attractors[0].points[0];
      other.set_final_observation(0, sa[0]);
      other.set_final_observation(1, sa[1]);
      other.set_final_observation(2, 0.0);
      EXPECT_EQ(CheckRewards(other, *never, 1, &nominal),
                "claims the target basin, the drawn system's ground truth disagrees");
    }
  }
  EXPECT_GT(reached, 0);  // the claim check ran
}

}  // namespace
}  // namespace attractor::learner
