#include "common/rollout/noise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "common/labeler.h"
#include "common/rollout/rollout.h"
#include "common/systems.h"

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
