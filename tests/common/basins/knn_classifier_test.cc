#include "common/basins/knn_classifier.h"
#include "fakes/grid_labels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/errors.h"

namespace attractor {
namespace {

using testing::TwoAttractors;

const Domain kBox = {{"x", -10.0, 10.0, false}, {"phi", 0.0, 2.0 * M_PI, true}};

TEST(KnnClassifier, NearestLabelWins) {
  const std::vector<double> states = {-5, 1, 5, 1};
  const std::vector<int8_t> labels = {0, 1};
  KnnClassifier c(kBox, states, labels, TwoAttractors(), 1);
  const double left[2] = {-1, 1}, right[2] = {1, 1};
  EXPECT_EQ(c.VoteOf(left).label, 0);
  EXPECT_EQ(c.VoteOf(right).label, 1);
  EXPECT_NEAR(c.VoteOf(left).nearest, 4.0 / 20.0, 1e-6);  // unit-box distance
}

TEST(KnnClassifier, PeriodicAxisWraps) {
  // Near phi = 0 the state at phi = 2 pi - 0.1 is nearer than the one at 1.
  const std::vector<double> states = {0, 2 * M_PI - 0.1, 0, 1.0};
  const std::vector<int8_t> labels = {1, 0};
  KnnClassifier c(kBox, states, labels, TwoAttractors(), 1);
  const double q[2] = {0, 0.05};
  EXPECT_EQ(c.VoteOf(q).label, 1);
  EXPECT_EQ(c.size(), 2u);
  EXPECT_GT(c.stored(), 2u);  // ghosts of the periodic axis
}

TEST(KnnClassifier, WeightedVoteAndAgreement) {
  // Two of label 1 far, one of label 0 near: k = 3 weights by 1 / distance.
  const std::vector<double> states = {0.5, 1, 8, 1, 9, 1};
  const std::vector<int8_t> labels = {0, 1, 1};
  KnnClassifier c(kBox, states, labels, TwoAttractors(), 3);
  const double q[2] = {0, 1};
  const KnnClassifier::Vote v = c.VoteOf(q);
  EXPECT_EQ(v.label, 0);
  EXPECT_GT(v.agreement, 0.5);
  EXPECT_LT(v.agreement, 1.0);
}

TEST(KnnClassifier, UndecidedStatesAreLeftOut) {
  const std::vector<double> states = {0, 1, 5, 1};
  const std::vector<int8_t> labels = {kUndecided, 1};
  KnnClassifier c(kBox, states, labels, TwoAttractors(), 1);
  const double q[2] = {0, 1};
  EXPECT_EQ(c.VoteOf(q).label, 1);
  EXPECT_EQ(c.size(), 1u);
}

TEST(KnnClassifier, FromUnitBoxMatchesStates) {
  const std::vector<double> states = {-5, 1, 5, 4};
  const std::vector<int8_t> labels = {0, 1};
  KnnClassifier a(kBox, states, labels, TwoAttractors(), 1);
  std::vector<float> unit;
  for (size_t i = 0; i < a.size(); ++i) unit.insert(unit.end(), a.UnitPoint(i), a.UnitPoint(i) + 2);
  KnnClassifier b = KnnClassifier::FromUnitBox(kBox, unit, labels, TwoAttractors(), 1);
  for (double x = -9.5; x < 10; x += 1.0) {
    const double q[2] = {x, 2.5};
    EXPECT_EQ(a.VoteOf(q).label, b.VoteOf(q).label) << x;
  }
}

TEST(KnnClassifier, RefusesBadInput) {
  const std::vector<double> states = {0, 1};
  const std::vector<int8_t> one = {0}, bad = {5}, none = {kUndecided};
  EXPECT_THROW(KnnClassifier(kBox, states, std::vector<int8_t>{0, 1}, TwoAttractors(), 1),
               InputError);
  EXPECT_THROW(KnnClassifier(kBox, states, one, TwoAttractors(), 0), InputError);
  EXPECT_THROW(KnnClassifier(kBox, states, one, TwoAttractors(), 65), InputError);
  EXPECT_THROW(KnnClassifier(kBox, states, bad, TwoAttractors(), 1), InputError);
  EXPECT_THROW(KnnClassifier(kBox, states, none, TwoAttractors(), 1), InputError);
  const std::vector<float> outside = {1.5f, 0.5f};
  EXPECT_THROW(KnnClassifier::FromUnitBox(kBox, outside, one, TwoAttractors(), 1), InputError);
  // Sizes that do not match: from the unit box, and in one part of several.
  EXPECT_THROW(
      KnnClassifier::FromUnitBox(kBox, outside, std::vector<int8_t>{0, 1}, TwoAttractors(), 1),
      InputError);
  const std::vector<int8_t> two = {0, 1};
  const KnnClassifier::Labeled parts[] = {{states, one}, {states, two}};
  EXPECT_THROW(KnnClassifier(kBox, parts, TwoAttractors(), 1), InputError);
}

}  // namespace
}  // namespace attractor
