// The pure part of `attractor-evaluator robustness` (evaluator/robustness.h):
// the conditions of a system, their episode options and matching the model's
// attractors to a perturbed plant's, on attractors made by hand.
#include "evaluator/robustness.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace attractor {
namespace {

TEST(Robustness, ConditionsAreNominalEachParameterFourTimesThenSensorAndActuator) {
  const std::vector<Param> params = {{"delta", 0.1, ""}, {"gamma", 1.0, ""}};
  const auto c = RobustnessConditions(params);
  ASSERT_EQ(c.size(), 1u + 2 * 4 + 3 + 1 + 2);
  EXPECT_EQ(c[0].Label(), "nominal");
  EXPECT_EQ(c[1].Label(), "delta x0.8");
  EXPECT_EQ(c[4].Label(), "delta x1.2");
  EXPECT_EQ(c[5].Label(), "gamma x0.8");
  EXPECT_EQ(c[9].Label(), "obs noise 1%");
  EXPECT_EQ(c[11].Label(), "obs noise 10%");
  EXPECT_EQ(c[12].Label(), "delay 1 step");
  EXPECT_EQ(c[13].Label(), "gain 0.8");
  EXPECT_EQ(c[14].Label(), "gain 1.2");
  EXPECT_EQ(RobustnessConditions({}).size(), 7u) << "a system without parameters";
}

TEST(Robustness, SensorAndActuatorConditionsSetOnlyTheirOption) {
  EpisodeConfig base;
  base.bound = 2.0;
  const auto c = RobustnessConditions({{"gamma", 1.0, ""}});
  for (const auto& k : c) {
    const EpisodeConfig e = PerturbedEpisode(base, k);
    EXPECT_EQ(e.bound, 2.0);
    const Perturbation& p = e.perturbation;
    if (k.perturbation == "nominal" || k.perturbation == "parameter") {
      EXPECT_FALSE(p.Any()) << k.Label();
    } else {
      EXPECT_EQ(p.obs_noise, k.perturbation == "obs_noise" ? k.value : 0.0) << k.Label();
      EXPECT_EQ(p.action_delay, k.perturbation == "action_delay" ? 1 : 0) << k.Label();
      EXPECT_EQ(p.actuator_gain, k.perturbation == "actuator_gain" ? k.value : 1.0) << k.Label();
    }
  }
}

Attractor Orbit(double x, double v, double max_x, int period = 1) {
  Attractor a;
  a.period = period;
  for (int k = 0; k < period; ++k) a.points.push_back({x + 0.01 * k, v});
  a.max_abs = {max_x, max_x};
  return a;
}

TEST(Robustness, MatchesTheNearestAttractorWithinTheTolerance) {
  const Attractor sa = Orbit(0.5, 0.0, 1.0), la = Orbit(5.0, 3.0, 6.0);
  AttractorSet plant;
  plant.attractors = {Orbit(5.3, 2.8, 6.2), Orbit(0.6, 0.1, 1.1)};  // moved a little, other order
  EXPECT_EQ(MatchAttractor(sa, plant), 1);
  EXPECT_EQ(MatchAttractor(la, plant), 0);
  // Another period of a forced orbit still matches (a period-doubled LA is
  // still the large orbit).
  plant.attractors = {Orbit(5.1, 3.0, 6.0, 2)};
  EXPECT_EQ(MatchAttractor(la, plant), 0);
  // Gone: only SA is left, far from LA (distance 5.8 > 0.5 x 6).
  plant.attractors = {Orbit(0.5, 0.0, 1.0)};
  EXPECT_EQ(MatchAttractor(la, plant), -1);
  EXPECT_EQ(MatchAttractor(sa, plant), 0);
  // The tolerance scales with the attractor's size: 0.6 away is within
  // 0.5 x max(1, |(1, 1)|) = 0.71, not within 0.5 x 1 of a tiny one.
  plant.attractors = {Orbit(1.1, 0.0, 1.0)};
  EXPECT_EQ(MatchAttractor(sa, plant), 0);
  EXPECT_EQ(MatchAttractor(Orbit(0.5, 0.0, 0.1), {{Orbit(1.1, 0.0, 0.1)}}), -1);
  EXPECT_EQ(MatchAttractor(sa, AttractorSet{}), -1);
}

TEST(Robustness, AFixedPointNeverMatchesALimitCycle) {
  Attractor fixed = Orbit(0.0, 0.0, 0.1);
  fixed.period = 0;
  Attractor cycle;
  cycle.period = 1;
  cycle.cycle_time = 6.0;
  for (int k = 0; k < 8; ++k) cycle.points.push_back({0.1 * std::cos(k), 0.1 * std::sin(k)});
  cycle.max_abs = {0.1, 0.1};
  AttractorSet plant;
  plant.attractors = {cycle};
  EXPECT_EQ(MatchAttractor(fixed, plant), -1);
  plant.attractors = {cycle, fixed};
  EXPECT_EQ(MatchAttractor(fixed, plant), 1);
}

}  // namespace
}  // namespace attractor
