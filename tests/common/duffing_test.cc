#include "common/duffing.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"
#include "common/systems.h"

namespace attractor {
namespace {

TEST(Duffing, PaperDefaults) {
  Duffing d;
  ASSERT_EQ(d.Params().size(), 5u);
  EXPECT_EQ(d.delta(), 0.1);
  EXPECT_EQ(d.alpha(), 1.0);
  EXPECT_EQ(d.beta(), 0.04);
  EXPECT_EQ(d.gamma(), 1.0);
  EXPECT_EQ(d.ForcingFrequency(), 1.4);
  EXPECT_EQ(d.Dim(), 2);
  const Domain dom = d.DefaultDomain();
  ASSERT_EQ(dom.size(), 3u);
  EXPECT_EQ(dom[0].lo, -10.0);
  EXPECT_EQ(dom[1].hi, 15.0);
  EXPECT_TRUE(dom[2].periodic);
  EXPECT_DOUBLE_EQ(dom[2].hi, 2 * M_PI);
}

TEST(Duffing, RightHandSideMatchesTheEquation) {
  Duffing d({{"delta", 0.3}, {"beta", 0.5}, {"gamma", 2.0}});
  const double x[4] = {1.5, -0.5, -2.0, 3.0};
  const double u[2] = {0.7, -1.0};
  const double phi[2] = {0.4, 2.5};
  const double c[2] = {std::cos(phi[0]), std::cos(phi[1])};
  const double s[2] = {std::sin(phi[0]), std::sin(phi[1])};
  const double scale[2] = {1.0, 0.5};
  double f[4];
  d.Rhs(2, x, u, c, s, scale, f);
  for (int i = 0; i < 2; ++i) {
    const double p = x[2 * i], v = x[2 * i + 1];
    const double acc = -0.3 * v - 1.0 * p - 0.5 * p * p * p + 2.0 * std::cos(phi[i]) + u[i];
    EXPECT_NEAR(f[2 * i], scale[i] * v, 1e-15);
    EXPECT_NEAR(f[2 * i + 1], scale[i] * acc, 1e-14);
  }
}

TEST(Duffing, BadParametersAreRefusedByName) {
  try {
    Duffing d({{"foo", 1.0}});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'foo'"), std::string::npos);
  }
  EXPECT_THROW(Duffing({{"delta", NAN}}), InputError);
  EXPECT_THROW(Duffing({{"omega", 0.0}}), InputError);
  EXPECT_THROW(Duffing({{"omega", -1.0}}), InputError);
  EXPECT_THROW(MakeSystem("lorenz"), InputError);
  EXPECT_EQ(MakeSystem("duffing", {{"gamma", 0.5}})->Params()[3].value, 0.5);
}

}  // namespace
}  // namespace attractor
