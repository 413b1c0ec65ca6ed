#include "common/episode.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "common/errors.h"
#include "common/labeler.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

using testing::FunctionClassifier;
using testing::TwoNamedAttractors;

constexpr double kOmega = 1.4;

// A classifier that says "initial basin" until told to say "target".
struct Switchable {
  bool target = false;
  std::shared_ptr<FunctionClassifier> classifier;
  Switchable()
      : classifier(std::make_shared<FunctionClassifier>(
            TwoNamedAttractors(), [this](std::span<const double>) { return target ? 1 : 0; }, 3)) {}
};

TEST(Episode, PhaseOneDurationIsT1PlusUpToOnePeriod) {
  Switchable basins;
  EnvBatch envs(MakeSystem("duffing"), basins.classifier, EpisodeConfig{}, 50);
  std::vector<uint64_t> seeds(50);
  for (int i = 0; i < 50; ++i) seeds[i] = i;
  envs.Reset(seeds);
  double lo = 1e9, hi = 0;
  for (int i = 0; i < 50; ++i) {
    const double t1 = envs.phase1_duration(i);
    lo = std::min(lo, t1);
    hi = std::max(hi, t1);
    EXPECT_GE(t1, 15.0);
    EXPECT_LT(t1, 15.0 + 2 * M_PI / kOmega);
    // The observation's phase is the start phase advanced by T1'.
    const double phi0 = envs.initial_state(i)[2];
    EXPECT_NEAR(envs.obs(i)[2], AdvancePhase(phi0, kOmega, t1), 1e-12);
    EXPECT_FALSE(envs.done(i));
  }
  EXPECT_GT(hi - lo, 2.0);  // spread over the period, not constant
}

TEST(Episode, ActionIsClippedAndRewardIsExactlyThePapers) {
  Switchable basins;
  EpisodeConfig cfg;
  cfg.bound = 2.0;
  Env env(MakeSystem("duffing"), basins.classifier, cfg);
  env.Reset(3);
  auto r = env.Step(10.0);
  EXPECT_EQ(env.batch().applied_action(0), 2.0);
  EXPECT_EQ(r.reward, -2.0 * 0.25);
  r = env.Step(-0.5);
  EXPECT_EQ(env.batch().applied_action(0), -0.5);
  EXPECT_EQ(r.reward, -0.5 * 0.25);
  EXPECT_FALSE(r.done);
  basins.target = true;
  r = env.Step(-7.0);
  EXPECT_EQ(env.batch().applied_action(0), -2.0);
  EXPECT_EQ(r.reward, -2.0 * 0.25 + 100.0);
  EXPECT_TRUE(r.done);
  EXPECT_TRUE(r.reached);
  EXPECT_EQ(env.batch().steps(0), 3);
  EXPECT_DOUBLE_EQ(env.batch().episode_return(0), -0.5 - 0.125 - 0.5 + 100.0);
}

TEST(Episode, EndsAfterT2WithoutReachingTheTarget) {
  Switchable basins;
  Env env(MakeSystem("duffing"), basins.classifier, EpisodeConfig{});
  env.Reset(4);
  int steps = 0;
  Env::StepResult r;
  do {
    r = env.Step(1.0);
    ++steps;
  } while (!r.done && steps < 1000);
  EXPECT_EQ(steps, 80);  // T2 / dt = 20 / 0.25
  EXPECT_FALSE(r.reached);
  EpisodeConfig c;
  c.dt = 0.3;
  c.t2 = 1.0;
  EXPECT_EQ(MaxControlSteps(c), 4);  // ceil(3.33)
  c.dt = 0.1;
  c.t2 = 0.3;
  EXPECT_EQ(MaxControlSteps(c), 3);  // 3 despite rounding
}

TEST(Episode, ControlDrivesTheIntegration) {
  // A held action changes the trajectory; u = 0 in Phase 2 matches free
  // simulation of the same duration.
  Switchable basins;
  auto sys = MakeSystem("duffing");
  Env free(sys, basins.classifier, EpisodeConfig{}), pushed(sys, basins.classifier, EpisodeConfig{});
  const auto start = free.Reset(5);
  pushed.Reset(5);
  for (int k = 0; k < 8; ++k) {
    free.Step(0.0);
    pushed.Step(4.0);
  }
  BatchIntegrator integ(sys);
  std::vector<double> x = {start[0], start[1]}, phase = {start[2]}, u = {0.0};
  for (int k = 0; k < 8; ++k) {
    integ.Advance(x, phase, u, 0.25);
    phase[0] = AdvancePhase(phase[0], kOmega, 0.25);
  }
  EXPECT_EQ(free.batch().obs(0)[0], x[0]);  // same calls, same bits
  EXPECT_GT(std::abs(pushed.batch().obs(0)[0] - x[0]), 0.1);
}

TEST(Episode, SameSeedSameEpisodeBitForBit) {
  auto sys = MakeSystem("duffing");
  auto set = DiscoverAttractors(sys);
  auto truth = std::make_shared<GroundTruthLabeler>(sys, set);
  EpisodeConfig cfg;
  cfg.from = set.Find("SA");
  cfg.to = set.Find("LA");
  auto run = [&](EnvBatch& envs, uint64_t seed) {
    const uint64_t seeds[2] = {seed, seed + 1};
    envs.Reset(seeds);
    std::vector<double> trace;
    for (int k = 0; k < 30; ++k) {
      const double a[2] = {4.0 * std::sin(0.5 * k), -3.0};
      envs.Step(a);
      auto o = envs.observations();
      trace.insert(trace.end(), o.begin(), o.end());
      trace.push_back(envs.reward(0));
    }
    return trace;
  };
  EnvBatch a(sys, truth, cfg, 2), b(sys, truth, cfg, 2);
  run(b, 99);  // an earlier, different episode must not matter
  const auto ta = run(a, 7), tb = run(b, 7);
  ASSERT_EQ(ta.size(), tb.size());
  EXPECT_EQ(std::memcmp(ta.data(), tb.data(), ta.size() * sizeof(double)), 0);
  const auto tc = run(a, 8);
  EXPECT_NE(ta, tc);
  // Initial states lie in the initial basin.
  std::vector<int> label(1);
  truth->Classify(a.initial_state(0), label);
  EXPECT_EQ(label[0], cfg.from);
}

TEST(Episode, ReachingTheTrueTargetBasinEndsTheEpisode) {
  // With the ground truth as the target test, a strong push from SA ends the
  // episode with the +100 reward; the final state is really in the LA basin.
  auto sys = MakeSystem("duffing");
  auto set = DiscoverAttractors(sys);
  auto truth = std::make_shared<GroundTruthLabeler>(sys, set);
  EpisodeConfig cfg;
  cfg.from = set.Find("SA");
  cfg.to = set.Find("LA");
  Env env(sys, truth, cfg);
  auto obs = env.Reset(1);
  Env::StepResult r;
  // Bang-bang in phase with the velocity pumps energy in.
  for (int k = 0; k < 80; ++k) {
    r = env.Step(obs[1] >= 0 ? 4.0 : -4.0);
    obs = r.obs;
    if (r.done) break;
  }
  ASSERT_TRUE(r.reached);
  EXPECT_EQ(r.reward, -4.0 * 0.25 + 100.0);
  std::vector<int> label(1);
  truth->Classify(r.obs, label);
  EXPECT_EQ(label[0], cfg.to);
}

// fixed_start (the CEM ablation's start "attractor"): every episode begins at
// the given s0, whatever the seed; Phase 1 keeps its random duration, so the
// control phase starts at different phases.
TEST(Episode, FixedStartReplacesTheSampledInitialState) {
  Switchable basins;
  EpisodeConfig c;
  c.fixed_start = {1.5, -2.0, 0.0};
  EnvBatch envs(MakeSystem("duffing"), basins.classifier, c, 8);
  EnvBatch sampled(MakeSystem("duffing"), basins.classifier, EpisodeConfig{}, 8);
  std::vector<uint64_t> seeds(8);
  for (int i = 0; i < 8; ++i) seeds[i] = 100 + i;
  envs.Reset(seeds);
  sampled.Reset(seeds);
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(std::vector<double>(envs.initial_state(i).begin(), envs.initial_state(i).end()),
              c.fixed_start);
    EXPECT_NE(sampled.initial_state(i)[0], 1.5);
    // The same Phase 1 draw as the sampler's: the seed's first number.
    EXPECT_EQ(envs.phase1_duration(i), sampled.phase1_duration(i));
  }
  EXPECT_NE(envs.obs(0)[2], envs.obs(1)[2]) << "different phases after Phase 1";
}

TEST(Episode, BadConfigAndActionsAreRefused) {
  Switchable basins;
  auto sys = MakeSystem("duffing");
  auto refused = [&](auto edit, const char* name) {
    EpisodeConfig c;
    edit(c);
    try {
      EnvBatch e(sys, basins.classifier, c, 1);
      ADD_FAILURE() << name << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  refused([](EpisodeConfig& c) { c.bound = 0.0; }, "bound");
  refused([](EpisodeConfig& c) { c.bound = -1.0; }, "bound");
  refused([](EpisodeConfig& c) { c.bound = NAN; }, "bound");
  refused([](EpisodeConfig& c) { c.dt = 0.0; }, "dt");
  refused([](EpisodeConfig& c) { c.t2 = -1.0; }, "t2");
  refused([](EpisodeConfig& c) { c.t1 = -1.0; }, "t1");
  refused([](EpisodeConfig& c) { c.from = 1; c.to = 1; }, "same");
  refused([](EpisodeConfig& c) { c.to = 5; }, "range");
  refused([](EpisodeConfig& c) { c.fixed_start = {1.0, 2.0}; }, "fixed_start");
  refused([](EpisodeConfig& c) { c.fixed_start = {1.0, NAN, 0.0}; }, "fixed_start");
  Env env(sys, basins.classifier, EpisodeConfig{});
  env.Reset(1);
  EXPECT_THROW(env.Step(NAN), std::invalid_argument);
  EXPECT_THROW(env.Step(INFINITY), std::invalid_argument);
}

// Budget 1 with dt 0.25 and slew limit 1, the policy asking for 10: the
// slew limit holds the first step to 1, the budget (with the ramp it forces)
// allows 2 then 1, then it is spent and the actuator gives 0.
TEST(Episode, BudgetAndSlewLimitShapeTheAppliedAction) {
  Switchable basins;
  EpisodeConfig cfg;
  cfg.constraints.impulse_budget = 1.0;
  cfg.constraints.slew_limit = 1.0;
  Env env(MakeSystem("duffing"), basins.classifier, cfg);
  env.Reset(3);
  std::vector<double> applied;
  for (int k = 0; k < 5; ++k) {
    const auto r = env.Step(10.0);
    applied.push_back(env.batch().applied_action(0));
    EXPECT_EQ(r.reward, -applied.back() * 0.25);
  }
  EXPECT_EQ(applied, (std::vector<double>{1.0, 2.0, 1.0, 0.0, 0.0}));
  EXPECT_DOUBLE_EQ(env.batch().impulse(0), 1.0);
  EXPECT_FALSE(env.batch().limit_violated(0));
}

// A bound schedule lowers the bound from its time on; the stage bound still caps.
TEST(Episode, BoundScheduleCapsTheAction) {
  Switchable basins;
  EpisodeConfig cfg;
  cfg.bound = 2.0;
  cfg.constraints.bound_schedule = {{0.0, 3.0}, {0.5, 0.5}};
  Env env(MakeSystem("duffing"), basins.classifier, cfg);
  env.Reset(3);
  std::vector<double> applied;
  for (int k = 0; k < 4; ++k) {
    env.Step(-9.0);
    applied.push_back(env.batch().applied_action(0));
  }
  EXPECT_EQ(applied, (std::vector<double>{-2.0, -2.0, -0.5, -0.5}));
}

// Leaving a state limit's box fails the episode with the penalty, even in
// the target basin.
TEST(Episode, LeavingAStateLimitFailsTheEpisode) {
  Switchable basins;
  EpisodeConfig cfg;
  cfg.constraints.state_limits = {{"v", 1000.0, 1001.0}};
  cfg.constraints.limit_penalty = 7.0;
  Env env(MakeSystem("duffing"), basins.classifier, cfg);
  env.Reset(3);
  basins.target = true;
  const auto r = env.Step(1.0);
  EXPECT_TRUE(r.done);
  EXPECT_FALSE(r.reached);
  EXPECT_TRUE(env.batch().limit_violated(0));
  EXPECT_EQ(r.reward, -1.0 * 0.25 - 7.0);
  // A new episode starts without the violation.
  basins.target = false;
  env.Reset(4);
  EXPECT_FALSE(env.batch().limit_violated(0));
  EXPECT_EQ(env.batch().impulse(0), 0.0);
}

TEST(Episode, ConstraintsOnUnknownVariablesAreRefused) {
  Switchable basins;
  EpisodeConfig cfg;
  cfg.constraints.state_limits = {{"theta", 0.0, 1.0}};
  EXPECT_THROW(Env(MakeSystem("duffing"), basins.classifier, cfg), InputError);
}

// ---- The episode's sensor and actuator perturbations (Perturbation): each
// one against the unperturbed episode it must equal.

std::shared_ptr<FunctionClassifier> Never() {
  return std::make_shared<FunctionClassifier>(
      TwoNamedAttractors(), [](std::span<const double>) { return 0; }, 3);
}

const std::vector<double> kStart = {1.0, -0.5, 0.3};

// Two single environments from the same state, one with perturbation p.
struct Pair {
  EnvBatch plain, perturbed;
  Pair(const Perturbation& p, double bound = 4.0)
      : plain(MakeSystem("duffing"), Never(), Config({}, bound), 1),
        perturbed(MakeSystem("duffing"), Never(), Config(p, bound), 1) {
    plain.ResetFrom(0, kStart, 1.0);
    perturbed.ResetFrom(0, kStart, 1.0);
  }
  static EpisodeConfig Config(const Perturbation& p, double bound) {
    EpisodeConfig c;
    c.bound = bound;
    c.perturbation = p;
    return c;
  }
};

void Step(EnvBatch& env, double a) {
  const double u[1] = {a};
  env.Step(u);
}

TEST(Perturbation, NoneByDefault) {
  EXPECT_FALSE(Perturbation{}.Any());
  EXPECT_FALSE(EpisodeConfig{}.perturbation.Any());
  Perturbation p;
  p.actuator_gain = 1.2;
  EXPECT_TRUE(p.Any());
}

// Gain g: the plant moves as under g a, the episode reports and pays a.
TEST(Perturbation, ActuatorGainScalesWhatThePlantReceives) {
  Perturbation p;
  p.actuator_gain = 1.5;
  Pair e(p, 4.0);
  for (double a : {1.0, -2.0, 0.5, 2.5}) {
    Step(e.plain, 1.5 * a);
    Step(e.perturbed, a);
    EXPECT_EQ(e.perturbed.applied_action(0), a);
    EXPECT_DOUBLE_EQ(e.perturbed.reward(0), -std::abs(a) * 0.25);
    for (int j = 0; j < 3; ++j) EXPECT_EQ(e.perturbed.obs(0)[j], e.plain.obs(0)[j]) << a;
  }
  EXPECT_DOUBLE_EQ(e.perturbed.impulse(0), (1.0 + 2.0 + 0.5 + 2.5) * 0.25);
}

// The gain acts after the clip: at the bound the plant gets g F.
TEST(Perturbation, ActuatorGainActsAfterTheBound) {
  Perturbation p;
  p.actuator_gain = 0.8;
  Pair e(p, 2.0);
  Step(e.plain, 0.8 * 2.0);
  Step(e.perturbed, 10.0);
  EXPECT_EQ(e.perturbed.applied_action(0), 2.0);
  for (int j = 0; j < 3; ++j) EXPECT_EQ(e.perturbed.obs(0)[j], e.plain.obs(0)[j]);
}

// Delay d: step k applies the action chosen at step k - d (0 before).
TEST(Perturbation, ActionDelayAppliesTheActionChosenEarlier) {
  for (int d : {1, 3}) {
    Perturbation p;
    p.action_delay = d;
    Pair e(p);
    const std::vector<double> chosen = {1.0, -2.0, 3.0, 0.5, -1.0, 2.0};
    for (size_t k = 0; k < chosen.size(); ++k) {
      const double applied = k >= static_cast<size_t>(d) ? chosen[k - d] : 0.0;
      Step(e.plain, applied);
      Step(e.perturbed, chosen[k]);
      EXPECT_EQ(e.perturbed.applied_action(0), applied) << "delay " << d << " step " << k;
      for (int j = 0; j < 3; ++j) EXPECT_EQ(e.perturbed.obs(0)[j], e.plain.obs(0)[j]);
    }
    // A new episode starts with an empty delay line.
    e.perturbed.ResetFrom(0, kStart, 1.0);
    Step(e.perturbed, 4.0);
    EXPECT_EQ(e.perturbed.applied_action(0), 0.0);
  }
}

// Sensor noise: only what the policy sees; the state variables get
// N(0, (s width)^2) each, the phase none; the dynamics are untouched.
TEST(Perturbation, ObservationNoiseIsWhatThePolicySeesOnly) {
  Perturbation p;
  p.obs_noise = 0.05;
  const int n = 4000;
  EpisodeConfig plain_cfg, noisy_cfg;
  noisy_cfg.perturbation = p;
  EnvBatch plain(MakeSystem("duffing"), Never(), plain_cfg, n);
  EnvBatch noisy(MakeSystem("duffing"), Never(), noisy_cfg, n);
  std::vector<uint64_t> seeds(n);
  for (int i = 0; i < n; ++i) seeds[i] = 100 + i;
  plain.Reset(seeds);
  noisy.Reset(seeds);
  const Domain domain = MakeSystem("duffing")->DefaultDomain();
  std::vector<double> sum(2, 0.0), sum2(2, 0.0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 3; ++j) EXPECT_EQ(noisy.obs(i)[j], plain.obs(i)[j]);
    EXPECT_EQ(noisy.policy_obs(i)[2], noisy.obs(i)[2]) << "the phase is exact";
    for (int j = 0; j < 2; ++j) {
      const double e = noisy.policy_obs(i)[j] - noisy.obs(i)[j];
      sum[j] += e;
      sum2[j] += e * e;
    }
    EXPECT_EQ(plain.policy_obs(i)[0], plain.obs(i)[0]) << "no noise: the observation itself";
  }
  for (int j = 0; j < 2; ++j) {
    const double sigma = 0.05 * (domain[j].hi - domain[j].lo);
    const double mean = sum[j] / n, sd = std::sqrt(sum2[j] / n - mean * mean);
    EXPECT_NEAR(mean, 0.0, 4 * sigma / std::sqrt(n)) << j;
    EXPECT_NEAR(sd, sigma, 0.05 * sigma) << j;
  }
  // A step draws new noise; the same seeds give the same noise.
  const double before = noisy.policy_obs(0)[0] - noisy.obs(0)[0];
  std::vector<double> zero(n, 0.0);
  noisy.Step(zero);
  plain.Step(zero);
  EXPECT_EQ(noisy.obs(0)[0], plain.obs(0)[0]);
  EXPECT_NE(noisy.policy_obs(0)[0] - noisy.obs(0)[0], before);
  EnvBatch again(MakeSystem("duffing"), Never(), noisy_cfg, n);
  again.Reset(seeds);
  again.Step(zero);
  EXPECT_EQ(again.policy_obs(7)[1], noisy.policy_obs(7)[1]);
}

TEST(Perturbation, BadValuesAreRefusedByName) {
  auto refused = [](auto edit, const char* what) {
    Perturbation p;
    edit(p);
    try {
      Validate(p);
      ADD_FAILURE() << what << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  refused([](Perturbation& p) { p.obs_noise = -0.1; }, "obs_noise");
  refused([](Perturbation& p) { p.obs_noise = NAN; }, "obs_noise");
  refused([](Perturbation& p) { p.action_delay = -1; }, "action_delay");
  refused([](Perturbation& p) { p.action_delay = 1001; }, "action_delay");
  refused([](Perturbation& p) { p.actuator_gain = 0.0; }, "actuator_gain");
  refused([](Perturbation& p) { p.actuator_gain = INFINITY; }, "actuator_gain");
  EpisodeConfig c;
  c.perturbation.actuator_gain = -1;
  EXPECT_THROW(EnvBatch(MakeSystem("duffing"), Never(), c, 1), InputError);
}

}  // namespace
}  // namespace attractor
