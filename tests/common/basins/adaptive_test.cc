#include "common/basins/adaptive.h"
#include "fakes/grid_labels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/basins/knn_classifier.h"
#include "common/errors.h"
#include "common/rng.h"

namespace attractor {
namespace {

using testing::TwoAttractors;

// A disc of label 1 in a square of label 0; the phase axis plays no part.
const Domain kBox = {{"x", -1.0, 1.0, false}, {"v", -1.0, 1.0, false},
                     {"phi", 0.0, 2.0 * M_PI, true}};
int Disc(const double* s) { return s[0] * s[0] + s[1] * s[1] < 0.4 ? 1 : 0; }

struct Oracle {
  std::vector<double> asked;  // every state asked for, in order
  StateLabeler Labeler() {
    return [this](std::span<const double> states, LabeledStates& out) {
      asked.insert(asked.end(), states.begin(), states.end());
      for (size_t i = 0; i < states.size() / 3; ++i) out.labels.push_back(Disc(&states[3 * i]));
      return true;
    };
  }
};

// Accuracy of a sample's classifier on fresh uniform states.
double TestAccuracy(const AdaptiveSample& s, int k) {
  KnnClassifier c = Classifier(kBox, TwoAttractors(), s, k);
  Rng rng(99);
  int right = 0;
  for (int i = 0; i < 20000; ++i) {
    const double q[3] = {rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(0, 6)};
    right += c.VoteOf(q).label == Disc(q);
  }
  return right / 20000.0;
}

AdaptiveOptions Small(double explore) {
  AdaptiveOptions o;
  o.initial = 300;
  o.batch = 300;
  o.held_out = 500;
  o.max_labels = 3000;
  o.target_accuracy = 0.9999;  // spend the budget
  o.explore = explore;
  return o;
}

TEST(SampleAdaptively, BeatsUniformSamplingWithTheSameLabels) {
  Oracle a, u;
  const AdaptiveSample adaptive = SampleAdaptively(kBox, TwoAttractors(), Small(0.1), a.Labeler());
  const AdaptiveSample uniform = SampleAdaptively(kBox, TwoAttractors(), Small(1.0), u.Labeler());
  ASSERT_TRUE(adaptive.complete);
  EXPECT_EQ(adaptive.labels.size() + adaptive.held_out_labels.size(), 3000u);
  EXPECT_EQ(uniform.labels.size(), adaptive.labels.size());
  const double acc_a = TestAccuracy(adaptive, 1), acc_u = TestAccuracy(uniform, 1);
  // Without trajectories (a formula has none) the gain is modest: measured
  // 3.2% error against 3.7%.
  EXPECT_LT(1.0 - acc_a, 0.95 * (1.0 - acc_u)) << acc_a << " vs " << acc_u;
  // The held-out estimate tracks the true accuracy.
  const AdaptiveRound& last = adaptive.rounds.back();
  EXPECT_NEAR(last.estimated_accuracy, acc_a, 0.02);
  EXPECT_LE(last.ci_lo, last.estimated_accuracy);
  EXPECT_GE(last.ci_hi, last.estimated_accuracy);
}

TEST(SampleAdaptively, StopsAtTheTargetAccuracy) {
  Oracle a;
  AdaptiveOptions o = Small(0.1);
  o.target_accuracy = 0.95;
  o.max_labels = 20000;
  const AdaptiveSample s = SampleAdaptively(kBox, TwoAttractors(), o, a.Labeler());
  EXPECT_TRUE(s.reached_target);
  EXPECT_GE(s.rounds.back().ci_lo, 0.95);
  EXPECT_LT(s.labels.size() + s.held_out_labels.size(), 20000u);
}

TEST(SampleAdaptively, SameSeedSameStates) {
  Oracle a, b, c;
  AdaptiveOptions o = Small(0.1);
  SampleAdaptively(kBox, TwoAttractors(), o, a.Labeler());
  SampleAdaptively(kBox, TwoAttractors(), o, b.Labeler());
  o.seed = 2;
  SampleAdaptively(kBox, TwoAttractors(), o, c.Labeler());
  EXPECT_EQ(a.asked, b.asked);
  EXPECT_NE(a.asked, c.asked);
}

TEST(SampleAdaptively, StopsWhenTheLabelerStops) {
  int calls = 0;
  const StateLabeler stop_third = [&calls](std::span<const double> states, LabeledStates& out) {
    if (++calls == 3) return false;
    for (size_t i = 0; i < states.size() / 3; ++i) out.labels.push_back(Disc(&states[3 * i]));
    return true;
  };
  const AdaptiveSample s = SampleAdaptively(kBox, TwoAttractors(), Small(0.1), stop_third);
  EXPECT_FALSE(s.complete);
  EXPECT_EQ(s.labels.size() * 3, s.states.size());
}

TEST(SampleAdaptively, PathStatesAreLearnedFromButNotCounted) {
  // Every labeled state brings one path state at (0, 0): inside the disc.
  const StateLabeler with_path = [](std::span<const double> states, LabeledStates& out) {
    for (size_t i = 0; i < states.size() / 3; ++i) {
      out.labels.push_back(Disc(&states[3 * i]));
      out.path_states.insert(out.path_states.end(), {0.0, 0.0, 1.0});
      out.path_labels.push_back(1);
    }
    return true;
  };
  const AdaptiveSample s = SampleAdaptively(kBox, TwoAttractors(), Small(0.1), with_path);
  EXPECT_EQ(s.labels.size() + s.held_out_labels.size(), 3000u);
  // The held-out states' paths are not learned from either.
  EXPECT_EQ(s.path_labels.size(), s.labels.size());
  EXPECT_EQ(Classifier(kBox, TwoAttractors(), s, 1).size(),
            s.labels.size() + s.path_labels.size());
}

TEST(AdaptiveOptions, RefusesOutOfRange) {
  AdaptiveOptions o;
  o.max_labels = o.initial + o.held_out - 1;
  EXPECT_THROW(Validate(o), InputError);
  o = AdaptiveOptions{};
  for (double t : {0.0, 1.0, -0.5, 1.5, std::nan("")}) {
    o.target_accuracy = t;
    EXPECT_THROW(Validate(o), InputError) << t;
  }
  o = AdaptiveOptions{};
  o.explore = 1.5;
  EXPECT_THROW(Validate(o), InputError);
  o = AdaptiveOptions{};
  o.max_labels = kMaxAdaptiveLabels + 1;
  EXPECT_THROW(Validate(o), InputError);
  EXPECT_NO_THROW(Validate(AdaptiveOptions{}));
}

TEST(HaltonState, FillsTheBoxEvenly) {
  // 4096 points: every cell of an 8 x 8 split of (x, v) gets 64 +- 8.
  int count[64] = {};
  double s[3];
  for (int i = 0; i < 4096; ++i) {
    HaltonState(kBox, 1, i, s);
    ASSERT_GE(s[0], -1.0);
    ASSERT_LT(s[0], 1.0);
    ++count[static_cast<int>((s[0] + 1) * 4) * 8 + static_cast<int>((s[1] + 1) * 4)];
  }
  for (int c : count) EXPECT_NEAR(c, 64, 8);
}

}  // namespace
}  // namespace attractor
