// The pure part of `attractors --sweep` (evaluator/attractor_sweep.h): the
// sweep's text and values, matching attractors across values and naming the
// branches, on attractors made by hand (no simulation).
#include "evaluator/attractor_sweep.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/errors.h"

namespace attractor {
namespace {

TEST(SweepSpec, ParsesNameBoundsAndCount) {
  const SweepSpec s = ParseSweepSpec("gamma=0.2:1.6:15");
  EXPECT_EQ(s.parameter, "gamma");
  EXPECT_EQ(s.lo, 0.2);
  EXPECT_EQ(s.hi, 1.6);
  EXPECT_EQ(s.count, 15);
  const SweepSpec t = ParseSweepSpec("k=-1e-3:+2:2");
  EXPECT_EQ(t.lo, -1e-3);
  EXPECT_EQ(t.hi, 2.0);
  EXPECT_EQ(t.count, 2);
}

TEST(SweepSpec, RefusesBadTextWithOneLineQuotingIt) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"gamma", "expected NAME=LO:HI:N"},
      {"gamma=0.2:1.6", "expected NAME=LO:HI:N"},
      {"gamma=0.2:1.6:3:4", "expected NAME=LO:HI:N"},
      {"=0:1:3", "expected NAME=LO:HI:N"},
      {"gamma=a:1:3", "LO 'a' is not a finite number"},
      {"gamma=0::3", "HI '' is not a finite number"},
      {"gamma=0:inf:3", "HI 'inf' is not a finite number"},
      {"gamma=nan:1:3", "LO 'nan' is not a finite number"},
      {"gamma=0:1:x", "N 'x' is not an integer"},
      {"gamma=0:1:2.5", "N '2.5' is not an integer"},
      {"gamma=0:1:", "N '' is not an integer"},
      {"gamma=0:1:1", "N must be in [2, 1000], got 1"},
      {"gamma=0:1:-3", "N must be in [2, 1000], got -3"},
      {"gamma=0:1:1001", "N must be in [2, 1000], got 1001"},
      {"gamma=0:1:99999999999", "N must be in [2, 1000], got 99999999999"},
      {"gamma=1.6:0.2:3", "LO must be < HI, got LO 1.6, HI 0.2"},
      {"gamma=1:1:3", "LO must be < HI"},
  };
  for (const auto& [text, message] : cases) {
    try {
      ParseSweepSpec(text);
      ADD_FAILURE() << "accepted '" << text << "'";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("bad sweep '" + text + "'"), std::string::npos) << what;
      EXPECT_NE(what.find(message), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  }
}

TEST(SweepValues, EvenlySpacedInclusiveWithoutFloatingNoise) {
  const std::vector<double> v = SweepValues(ParseSweepSpec("gamma=0.2:1.6:15"));
  ASSERT_EQ(v.size(), 15u);
  EXPECT_EQ(v.front(), 0.2);
  EXPECT_EQ(v[1], 0.3);
  EXPECT_EQ(v[8], 1.0);
  EXPECT_EQ(v.back(), 1.6);
  for (size_t i = 1; i < v.size(); ++i) EXPECT_NEAR(v[i] - v[i - 1], 0.1, 1e-12);
  EXPECT_EQ(SweepValues(ParseSweepSpec("x=-1:1:2")), (std::vector<double>{-1.0, 1.0}));
}

TEST(SweepValues, TinySpanIsNotRoundedAway) {
  const std::vector<double> v = SweepValues(ParseSweepSpec("x=1:1.0000000000003:4"));
  ASSERT_EQ(v.size(), 4u);
  for (size_t i = 1; i < v.size(); ++i) EXPECT_LT(v[i - 1], v[i]);
}

// An attractor with the given points (its max |value| taken from them).
Attractor Orbit(std::vector<std::vector<double>> points, int period = -1) {
  Attractor a;
  a.points = std::move(points);
  a.period = period < 0 ? static_cast<int>(a.points.size()) : period;
  a.max_abs.assign(a.points[0].size(), 0.0);
  for (const auto& p : a.points)
    for (size_t j = 0; j < p.size(); ++j) a.max_abs[j] = std::max(a.max_abs[j], std::abs(p[j]));
  return a;
}

AttractorSet Set(std::vector<Attractor> attractors) {
  AttractorSet s;
  s.attractors = std::move(attractors);
  return s;
}

// The name of the branch of each attractor, value by value.
std::vector<std::vector<std::string>> Names(const Continuation& c) {
  std::vector<std::vector<std::string>> out;
  for (const auto& row : c.branch) {
    out.emplace_back();
    for (int b : row) out.back().push_back(c.branches.at(b).name);
  }
  return out;
}

using NameRows = std::vector<std::vector<std::string>>;

TEST(ContinueAttractors, DuffingLikeSaThenLaAppearsKeepsTheNames) {
  // Duffing's stroboscopic points at gamma = 0.7, 0.9, 1.0: a small orbit all
  // along, a large one from the second value on, listed first at the last
  // value: names follow the orbits, not the order.
  const std::vector<AttractorSet> sets = {
      Set({Orbit({{-0.726, 0.151}})}),
      Set({Orbit({{-0.944, 0.199}}), Orbit({{2.350, 7.183}})}),
      Set({Orbit({{3.181, 6.897}}), Orbit({{-1.057, 0.225}})}),
  };
  const Continuation c = ContinueAttractors(sets, /*forced=*/true);
  ASSERT_EQ(c.branches.size(), 2u);
  EXPECT_EQ(c.branches[0].name, "SA");
  EXPECT_EQ(c.branches[0].first, 0);
  EXPECT_EQ(c.branches[0].last, 2);
  EXPECT_EQ(c.branches[1].name, "LA");
  EXPECT_EQ(c.branches[1].first, 1);
  EXPECT_EQ(c.branches[1].last, 2);
  EXPECT_EQ(Names(c), (NameRows{{"SA"}, {"SA", "LA"}, {"LA", "SA"}}));
}

TEST(ContinueAttractors, AutonomousPairIsNamedA1A2) {
  // Not forced: the naming rule gives A1, A2 (no paper names).
  const std::vector<AttractorSet> sets = {
      Set({Orbit({{-1.0, 0.0}}, 0), Orbit({{1.0, 0.0}}, 0)}),
      Set({Orbit({{1.05, 0.0}}, 0), Orbit({{-1.05, 0.0}}, 0)}),
  };
  const Continuation c = ContinueAttractors(sets, /*forced=*/false);
  EXPECT_EQ(Names(c), (NameRows{{"A1", "A2"}, {"A2", "A1"}}));
}

TEST(ContinueAttractors, AJumpBeyondTheThresholdIsANewBranch) {
  // Distance 4 against 0.5 * max(1, |max_abs|) = 0.5 * |(5, 0)| = 2.5.
  const std::vector<AttractorSet> sets = {Set({Orbit({{1.0, 0.0}})}), Set({Orbit({{5.0, 0.0}})})};
  const Continuation c = ContinueAttractors(sets, true);
  ASSERT_EQ(c.branches.size(), 2u);
  EXPECT_EQ(Names(c), (NameRows{{"A1"}, {"A2"}}));
  EXPECT_EQ(c.branches[0].last, 0);
  EXPECT_EQ(c.branches[1].first, 1);
  // A looser tolerance (0.9 * 5 = 4.5) matches it.
  EXPECT_EQ(Names(ContinueAttractors(sets, true, 0.9)), (NameRows{{"A1"}, {"A1"}}));
}

TEST(ContinueAttractors, OnlyTheSamePeriodAndKindMatch) {
  // A period-1 orbit at the point where a period-2 orbit then lies: no
  // match. A fixed point never continues a limit cycle either.
  const std::vector<AttractorSet> forced = {Set({Orbit({{1.0, 0.0}})}),
                                            Set({Orbit({{1.0, 0.0}, {1.1, 0.0}})})};
  EXPECT_EQ(Names(ContinueAttractors(forced, true)), (NameRows{{"A1"}, {"A2"}}));
  Attractor cycle = Orbit({{1.0, 0.0}, {0.0, 1.0}, {-1.0, 0.0}, {0.0, -1.0}}, 1);
  cycle.cycle_time = 6.28;
  Attractor near = Orbit({{1.0, 0.0}, {0.0, 1.0}, {-1.0, 0.0}, {0.0, -1.0}}, 1);
  const std::vector<AttractorSet> autonomous = {Set({cycle}), Set({near}), Set({near})};
  const Continuation c = ContinueAttractors(autonomous, false);
  EXPECT_EQ(Names(c), (NameRows{{"A1"}, {"A2"}, {"A2"}}));
}

TEST(ContinueAttractors, LimitCyclesMatchByTheirLoops) {
  // The same circle, a little larger, sampled half-way between the first
  // one's points: 0.4 from the nearest of them, but within 0.1 of its loop,
  // so a tolerance of 0.1 * |(2.05, 2.05)| = 0.29 matches them.
  auto circle = [](double radius, double offset) {
    std::vector<std::vector<double>> p;
    for (int k = 0; k < 16; ++k) {
      const double angle = offset + k * M_PI / 8;
      p.push_back({radius * std::cos(angle), radius * std::sin(angle)});
    }
    Attractor a = Orbit(p, 1);
    a.cycle_time = 6.28;
    return a;
  };
  const std::vector<AttractorSet> sets = {Set({circle(2.0, 0.0)}), Set({circle(2.05, M_PI / 16)})};
  EXPECT_LT(AttractorDistance(sets[0].attractors[0], sets[1].attractors[0]), 0.1);
  EXPECT_GT(StateDistance(sets[1].attractors[0].points[0].data(),
                          sets[0].attractors[0].points[0].data(), 2),
            0.35);
  EXPECT_EQ(Names(ContinueAttractors(sets, false, 0.1)), (NameRows{{"A1"}, {"A1"}}));
}

TEST(ContinueAttractors, NearestFirstEachAttractorOnce) {
  // Two orbits merge into one: the nearer keeps its branch, the other ends.
  const std::vector<AttractorSet> sets = {
      Set({Orbit({{0.0, 0.0}}), Orbit({{0.4, 0.0}})}),
      Set({Orbit({{0.3, 0.0}})}),
  };
  const Continuation c = ContinueAttractors(sets, false);
  ASSERT_EQ(c.branches.size(), 2u);
  EXPECT_EQ(Names(c), (NameRows{{"A1", "A2"}, {"A2"}}));
  EXPECT_EQ(c.branches[0].last, 0);
  EXPECT_EQ(c.branches[1].last, 1);
}

TEST(ContinueAttractors, AVanishedBranchIsNeverReused) {
  // Present, absent, present again at the same place: two branches.
  const std::vector<AttractorSet> sets = {
      Set({Orbit({{-1.0, 0.0}}), Orbit({{6.0, 0.0}})}),
      Set({Orbit({{-1.0, 0.0}})}),
      Set({Orbit({{-1.0, 0.0}}), Orbit({{6.0, 0.0}})}),
  };
  const Continuation c = ContinueAttractors(sets, true);
  ASSERT_EQ(c.branches.size(), 3u);
  EXPECT_EQ(Names(c), (NameRows{{"SA", "LA"}, {"SA"}, {"SA", "A3"}}));
  EXPECT_EQ(c.branches[1].first, 0);
  EXPECT_EQ(c.branches[1].last, 0);
  EXPECT_EQ(c.branches[2].first, 2);
}

TEST(ContinueAttractors, NamedAtTheFirstWidestValueOthersNumberedOn) {
  // Three at value 1 (the widest): A1..A3 by the naming rule there; the
  // one that appears at value 2 (two at once: ordered by the rule) gets A4
  // and A5; the one present only at value 0 is older, so it comes first.
  const std::vector<AttractorSet> sets = {
      Set({Orbit({{9.0, 0.0}}), Orbit({{1.0, 0.0}})}),
      Set({Orbit({{3.0, 0.0}}), Orbit({{1.0, 0.0}}), Orbit({{2.0, 0.0}})}),
      Set({Orbit({{3.0, 0.0}}), Orbit({{-20.0, 0.0}}), Orbit({{-14.0, 0.0}})}),
  };
  const Continuation c = ContinueAttractors(sets, true);
  ASSERT_EQ(c.branches.size(), 6u);
  EXPECT_EQ(Names(c), (NameRows{{"A4", "A1"}, {"A3", "A1", "A2"}, {"A3", "A6", "A5"}}));
  for (size_t k = 0; k < c.branches.size(); ++k)
    EXPECT_EQ(c.branches[k].name, "A" + std::to_string(k + 1));
}

TEST(ContinueAttractors, EmptyValuesAndNoValues) {
  EXPECT_TRUE(ContinueAttractors({}, true).branches.empty());
  const std::vector<AttractorSet> sets = {Set({}), Set({Orbit({{1.0, 0.0}})}), Set({})};
  const Continuation c = ContinueAttractors(sets, true);
  ASSERT_EQ(c.branches.size(), 1u);
  EXPECT_EQ(c.branches[0].first, 1);
  EXPECT_EQ(c.branches[0].last, 1);
  EXPECT_EQ(Names(c), (NameRows{{}, {"A1"}, {}}));
}

TEST(ContinueAttractors, RefusesABadTolerance) {
  const std::vector<AttractorSet> sets = {Set({Orbit({{1.0, 0.0}})})};
  EXPECT_THROW(ContinueAttractors(sets, true, 0.0), std::invalid_argument);
  EXPECT_THROW(ContinueAttractors(sets, true, -1.0), std::invalid_argument);
  EXPECT_THROW(ContinueAttractors(sets, true, NAN), std::invalid_argument);
}

}  // namespace
}  // namespace attractor
