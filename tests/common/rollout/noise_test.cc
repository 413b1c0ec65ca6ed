#include "common/rollout/noise.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "common/labeler.h"
#include "common/policy/policy.h"
#include "common/rollout/rollout.h"
#include "common/system_file.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

TEST(Noise, OrnsteinUhlenbeckHasTheStationaryVarianceAndCorrelation) {
  NoiseConfig c;  // theta 0.15, sigma 0.3
  ExplorationNoise n(c, 1);
  for (int i = 0; i < 1000; ++i) n.Next();  // forget the start at 0
  double s2 = 0.0, lag = 0.0, prev = n.Next();
  const int m = 200000;
  for (int i = 0; i < m; ++i) {
    const double x = n.Next();
    s2 += x * x;
    lag += x * prev;
    prev = x;
  }
  // x' = (1 - theta) x + sigma z: var = sigma^2 / (1 - (1 - theta)^2), lag-1 corr 1 - theta.
  const double var = 0.09 / (1.0 - 0.85 * 0.85);
  EXPECT_NEAR(s2 / m, var, 0.05 * var);
  EXPECT_NEAR(lag / s2, 0.85, 0.01);
}

TEST(Noise, GaussianIsWhite) {
  NoiseConfig c;
  c.kind = "gaussian";
  ExplorationNoise n(c, 2);
  double s2 = 0.0, lag = 0.0, prev = n.Next();
  const int m = 100000;
  for (int i = 0; i < m; ++i) {
    const double x = n.Next();
    s2 += x * x;
    lag += x * prev;
    prev = x;
  }
  EXPECT_NEAR(s2 / m, 0.09, 0.003);
  EXPECT_NEAR(lag / s2, 0.0, 0.02);
}

// forcing: n_k = sigma sin(psi + k omega dt), psi per seed. A sinusoid
// obeys n_{k+1} + n_{k-1} = 2 cos(omega dt) n_k, and its peaks reach sigma.
TEST(Noise, ForcingIsASinusoidWithARandomPhase) {
  NoiseConfig c;
  c.kind = "forcing";
  c.sigma = 0.5;
  c.phase_step = 0.35;
  std::vector<double> first;
  for (const uint64_t seed : {1u, 2u}) {
    ExplorationNoise n(c, seed);
    std::vector<double> x;
    for (int i = 0; i < 200; ++i) x.push_back(n.Next());
    double peak = 0.0;
    for (size_t k = 1; k + 1 < x.size(); ++k) {
      EXPECT_NEAR(x[k + 1] + x[k - 1], 2 * std::cos(0.35) * x[k], 1e-12) << k;
      peak = std::max(peak, std::abs(x[k]));
    }
    EXPECT_LE(peak, 0.5 + 1e-12);
    EXPECT_GT(peak, 0.49);
    if (first.empty()) {
      first = x;
    } else {
      EXPECT_GT(std::abs(first[0] - x[0]), 1e-6) << "the phase does not depend on the seed";
    }
  }
}

// In a rollout the actor's actions before clipping, with a zero policy, are
// F times that sinusoid at the system's forcing frequency (omega dt = 1.4 *
// 0.25 for the paper's Duffing); an autonomous system has no forcing to
// follow and is refused.
TEST(Noise, ForcingFollowsTheSystemsForcingFrequency) {
  auto sys = MakeSystem("duffing");
  auto set = testing::TwoNamedAttractors();
  auto never = std::make_shared<testing::FunctionClassifier>(
      set, [](std::span<const double>) { return 0; }, 3);
  EpisodeConfig ep;
  ep.from = 0;
  ep.to = 1;
  ep.bound = 10.0;  // no clipping at sigma 0.3
  RolloutConfig rc;
  rc.envs = 2;
  rc.noise.kind = "forcing";
  rc.seed = 5;
  RolloutWorker w(sys, never, ep, rc);
  const double c2 = 2 * std::cos(1.4 * ep.dt);
  for (const auto& t : w.RunEpisodes(ConstantPolicy(0.0), 0)) {
    ASSERT_GT(t.steps_size(), 10);
    for (int k = 1; k + 1 < t.steps_size(); ++k)
      EXPECT_NEAR(t.steps(k + 1).unclipped_action() + t.steps(k - 1).unclipped_action(),
                  c2 * t.steps(k).unclipped_action(), 1e-9);
    double peak = 0.0;
    for (const auto& s : t.steps()) peak = std::max(peak, std::abs(s.unclipped_action()));
    EXPECT_LE(peak, 0.3 * 10.0 + 1e-9);
  }
  const SystemPtr autonomous = SystemFromDefinition(
      "[system]\nname = \"decay\"\nvariables = [\"x\"]\n[equations]\nx = \"-x + a\"\n"
      "[domain]\nx = [-1, 1]\n");
  auto one_d = std::make_shared<testing::FunctionClassifier>(
      set, [](std::span<const double>) { return 0; }, 1);
  EXPECT_THROW(RolloutWorker(autonomous, one_d, ep, rc), InputError);
}

TEST(Noise, BadConfigsAreRefused) {
  NoiseConfig c;
  c.kind = "pink";
  EXPECT_THROW(Validate(c), InputError);
  c = {};
  c.sigma = -1;
  EXPECT_THROW(Validate(c), InputError);
  c = {};
  c.theta = 0;
  EXPECT_THROW(Validate(c), InputError);
}

// The measurement behind the default: with a zero policy at F = 4, how often
// does noise alone leave SA for LA's basin (ground truth) within T2?
double EscapeRate(const NoiseConfig& noise, int episodes) {
  auto sys = MakeSystem("duffing");
  auto set = DiscoverAttractors(sys);
  auto truth = std::make_shared<GroundTruthLabeler>(sys, set);
  EpisodeConfig ep;
  ep.from = set.Find("SA");
  ep.to = set.Find("LA");
  RolloutConfig rc;
  rc.envs = episodes;
  rc.noise = noise;
  rc.seed = 77;
  RolloutWorker w(sys, truth, ep, rc);
  int reached = 0;
  for (const auto& t : w.RunEpisodes(ConstantPolicy(0.0), 0)) reached += t.reached_target();
  return static_cast<double>(reached) / episodes;
}

TEST(Noise, CorrelatedNoiseLeavesTheAttractorWhiteNoiseRarelyDoes) {
  NoiseConfig ou, white;
  white.kind = "gaussian";
  const double r_ou = EscapeRate(ou, 100), r_white = EscapeRate(white, 100);
  std::printf("escape rate SA->LA at F=4, zero policy: OU %.2f, white %.2f\n", r_ou, r_white);
  // 100 episodes each: standard error <= 0.05.
  EXPECT_GE(r_ou, 0.6);
  EXPECT_LE(r_white, 0.3);
  EXPECT_GE(r_ou - r_white, 0.4);
}

}  // namespace
}  // namespace attractor
