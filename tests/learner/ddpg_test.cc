#include "learner/ddpg.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"
#include "common/systems.h"

namespace attractor::learner {
namespace {

ObservationScaler Scaler() { return ObservationScaler(MakeSystem("duffing")->DefaultDomain()); }

Transition T(double x, double a, double r, bool terminal) {
  return {{x, 0.0, 1.0}, a, r, {x + 0.1, 0.0, 1.2}, terminal};
}

TEST(DdpgLearner, UpdatesStartWithAFullEnoughBuffer) {
  DdpgLearnerOptions o;
  o.min_replay = 10;
  o.ddpg.minibatch = 8;
  DdpgLearner d(o, Scaler());
  for (int i = 0; i < 9; ++i) ASSERT_TRUE(d.Observe(T(0.1 * i, 0.5, -1.0, false)));
  EXPECT_FALSE(d.Step());
  EXPECT_EQ(d.version(), 0u);
  ASSERT_TRUE(d.Observe(T(1.0, -0.5, 100.0, true)));
  const auto before = d.policy().params();
  EXPECT_TRUE(d.Step());
  EXPECT_EQ(d.version(), 1u);
  EXPECT_NE(d.policy().params(), before);
}

TEST(DdpgLearner, MalformedTransitionsAreRejectedAndCounted) {
  DdpgLearner d(DdpgLearnerOptions{}, Scaler());
  EXPECT_FALSE(d.Observe(T(NAN, 0.5, 1.0, false)));
  EXPECT_FALSE(d.Observe(T(0.0, 1.5, 1.0, false)));  // a / F beyond [-1, 1]
  EXPECT_FALSE(d.Observe(T(0.0, 0.5, INFINITY, false)));
  Transition short_obs = T(0.0, 0.5, 1.0, false);
  short_obs.obs.pop_back();
  EXPECT_FALSE(d.Observe(short_obs));
  EXPECT_EQ(d.rejected(), 4);
  EXPECT_EQ(d.replay().size(), 0);
}

TEST(DdpgLearner, BadOptionsAreRefused) {
  DdpgLearnerOptions o;
  o.ddpg.gamma = 1.5;
  EXPECT_THROW(DdpgLearner(o, Scaler()), InputError);
  o = {};
  o.ddpg.tau = 0.0;
  EXPECT_THROW(DdpgLearner(o, Scaler()), InputError);
}

}  // namespace
}  // namespace attractor::learner
