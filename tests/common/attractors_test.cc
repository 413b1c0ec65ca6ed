#include "common/attractors.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"
#include "common/systems.h"

namespace attractor {
namespace {

TEST(Discovery, DefaultDuffingHasTheTwoPaperAttractors) {
  const auto set = DiscoverAttractors(MakeSystem("duffing"));
  ASSERT_EQ(set.attractors.size(), 2u) << set.Names();
  const auto& sa = set.attractors[0];
  const auto& la = set.attractors[1];
  EXPECT_EQ(sa.name, "SA");
  EXPECT_EQ(la.name, "LA");
  EXPECT_EQ(sa.period, 1);
  EXPECT_EQ(la.period, 1);
  EXPECT_NEAR(sa.max_abs[0], 1.069, 0.005);
  EXPECT_NEAR(la.max_abs[0], 6.004, 0.01);
  EXPECT_EQ(set.undecided_samples, 0);
  EXPECT_EQ(sa.samples + la.samples, set.discovery_samples);
  // DESIGN.md §1: the LA basin covers about half of the domain (200 samples: +-0.1).
  EXPECT_NEAR(static_cast<double>(la.samples) / set.discovery_samples, 0.5, 0.1);
}

Attractor Made(std::vector<double> max_abs, std::vector<double> point, int period = 1) {
  Attractor a;
  a.max_abs = std::move(max_abs);
  a.points = {std::move(point)};
  a.period = period;
  return a;
}

std::vector<std::string> NamesInOrder(const AttractorSet& set) {
  std::vector<std::string> names;
  for (const auto& a : set.attractors) names.push_back(a.name + "@" + std::to_string(a.points[0][0]));
  return names;
}

TEST(Naming, TwoAmplitudesOfAForcedSystemAreSaAndLa) {
  AttractorSet set;
  set.attractors = {Made({6.0, 8.0}, {5.0, 0.0}), Made({1.07, 1.5}, {1.0, 0.0})};
  OrderAndName(set, true);
  EXPECT_EQ(NamesInOrder(set), (std::vector<std::string>{"SA@1.000000", "LA@5.000000"}));
}

TEST(Naming, EqualAmplitudesAreOrderedByCentroid) {
  // The two wells of a symmetric double well: the same max |x| and |v|
  // (within 0.1%), told apart by where they are: the left one first.
  AttractorSet set;
  set.attractors = {Made({1.2, 0.5}, {0.9, 0.1}), Made({1.2000001, 0.5}, {-0.9, -0.1})};
  OrderAndName(set, true);
  EXPECT_EQ(NamesInOrder(set), (std::vector<std::string>{"A1@-0.900000", "A2@0.900000"}));
  // The rule does not depend on the order discovery found them in.
  std::swap(set.attractors[0], set.attractors[1]);
  OrderAndName(set, true);
  EXPECT_EQ(NamesInOrder(set), (std::vector<std::string>{"A1@-0.900000", "A2@0.900000"}));
}

TEST(Naming, MoreThanTwoOrAutonomousAreNumbered) {
  // Coupled oscillators: small/large per oscillator; the first variable
  // decides first, then the next.
  AttractorSet set;
  set.attractors = {Made({6, 8, 6, 8}, {4, 0, 4, 0}), Made({1, 1.5, 6, 8}, {2, 0, 2, 0}),
                    Made({6, 8, 1, 1.5}, {3, 0, 3, 0}), Made({1, 1.5, 1, 1.5}, {1, 0, 1, 0})};
  OrderAndName(set, true);
  EXPECT_EQ(NamesInOrder(set), (std::vector<std::string>{"A1@1.000000", "A2@2.000000",
                                                          "A3@3.000000", "A4@4.000000"}));
  AttractorSet fixed;
  fixed.attractors = {Made({2.6, 0.4}, {2.6, 0.4}, 0), Made({0.4, 2.6}, {0.4, 2.6}, 0)};
  OrderAndName(fixed, false);
  EXPECT_EQ(NamesInOrder(fixed), (std::vector<std::string>{"A1@0.400000", "A2@2.600000"}));
}

TEST(Discovery, StroboscopicPointsAreFixedPointsOfTheMap) {
  auto sys = MakeSystem("duffing");
  const auto set = DiscoverAttractors(sys);
  IntegratorOptions o;
  o.rtol = o.atol = 1e-11;
  BatchIntegrator integ(sys, o);
  for (const auto& a : set.attractors) {
    std::vector<double> x = a.points[0], phase = {0.0}, u = {0.0};
    integ.Advance(x, phase, u, a.period * 2 * M_PI / 1.4);
    EXPECT_NEAR(x[0], a.points[0][0], 1e-6) << a.name;
    EXPECT_NEAR(x[1], a.points[0][1], 1e-6) << a.name;
  }
}

TEST(Discovery, WeakForcingHasOneAttractor) {
  const auto set = DiscoverAttractors(MakeSystem("duffing", {{"gamma", 0.1}}));
  ASSERT_EQ(set.attractors.size(), 1u) << set.Names();
  EXPECT_EQ(set.attractors[0].period, 1);
  EXPECT_LT(set.attractors[0].max_abs[0], 0.5);
}

TEST(Discovery, SameSeedSameResult) {
  DiscoveryOptions o;
  o.samples = 40;
  o.seed = 9;
  auto sys = MakeSystem("duffing");
  const auto a = DiscoverAttractors(sys, o), b = DiscoverAttractors(sys, o);
  ASSERT_EQ(a.attractors.size(), b.attractors.size());
  for (size_t i = 0; i < a.attractors.size(); ++i) {
    EXPECT_EQ(a.attractors[i].points, b.attractors[i].points);
    EXPECT_EQ(a.attractors[i].samples, b.attractors[i].samples);
  }
}

TEST(Discovery, BadOptionsAndDomainsAreRefused) {
  auto sys = MakeSystem("duffing");
  DiscoveryOptions o;
  o.samples = 0;
  EXPECT_THROW(DiscoverAttractors(sys, o), InputError);
  o = {};
  o.domain = {{"x", 1.0, -1.0}, {"v", -1.0, 1.0}, {"phi", 0.0, 6.0, true}};
  try {
    DiscoverAttractors(sys, o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'x'"), std::string::npos) << e.what();
  }
  o.domain = {{"x", 0.0, 0.0}, {"v", -1.0, 1.0}, {"phi", 0.0, 6.0, true}};
  EXPECT_THROW(DiscoverAttractors(sys, o), InputError);  // empty
  o.domain = {{"x", -1.0, 1.0}};
  EXPECT_THROW(DiscoverAttractors(sys, o), InputError);  // wrong dimension
}

}  // namespace
}  // namespace attractor
