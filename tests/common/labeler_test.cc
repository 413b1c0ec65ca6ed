#include "common/labeler.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"
#include "common/rng.h"
#include "common/systems.h"

namespace attractor {
namespace {

class LabelerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    system_ = MakeSystem("duffing");
    set_ = new AttractorSet(DiscoverAttractors(system_));
  }
  static void TearDownTestSuite() { delete set_; }
  static SystemPtr system_;
  static AttractorSet* set_;
};
SystemPtr LabelerTest::system_;
AttractorSet* LabelerTest::set_ = nullptr;

// The reference: 1000 time units of free simulation at tight tolerance, then
// the nearest attractor at the next phase 0 (must be within 1e-3: settled).
std::vector<int> ReferenceLabels(SystemPtr sys, const AttractorSet& set,
                                 const std::vector<double>& obs) {
  const int n = static_cast<int>(obs.size() / 3);
  IntegratorOptions o;
  o.method = "dp5";  // SUNDIALS: the reference
  o.rtol = o.atol = 1e-10;
  BatchIntegrator integ(sys, o);
  std::vector<double> x(2 * n), phase(n), u(n, 0.0);
  for (int i = 0; i < n; ++i) {
    x[2 * i] = obs[3 * i];
    x[2 * i + 1] = obs[3 * i + 1];
    phase[i] = obs[3 * i + 2];
  }
  integ.Advance(x, phase, u, 1000.0);
  for (int i = 0; i < n; ++i) phase[i] = AdvancePhase(phase[i], 1.4, 1000.0);
  AdvanceToPhaseZero(integ, x, phase);
  std::vector<int> labels(n, kUndecided);
  for (int i = 0; i < n; ++i)
    for (size_t a = 0; a < set.attractors.size(); ++a)
      for (const auto& p : set.attractors[a].points)
        if (std::hypot(x[2 * i] - p[0], x[2 * i + 1] - p[1]) < 1e-3) labels[i] = a;
  return labels;
}

TEST_F(LabelerTest, AgreesWithLongFreeSimulationOnEveryRandomState) {
  GroundTruthLabeler labeler(system_, *set_);
  const int n = 600;
  Rng rng(2024);
  std::vector<double> obs(3 * n);
  for (int i = 0; i < n; ++i) {
    obs[3 * i] = rng.Uniform(-10, 10);
    obs[3 * i + 1] = rng.Uniform(-15, 15);
    obs[3 * i + 2] = rng.Uniform(0, 2 * M_PI);
  }
  std::vector<Label> labels(n);
  labeler.Label(obs, labels);
  const auto ref = ReferenceLabels(system_, *set_, obs);
  int per_attractor[2] = {0, 0};
  for (int i = 0; i < n; ++i) {
    ASSERT_NE(ref[i], kUndecided) << "reference did not settle for state " << i;
    EXPECT_EQ(labels[i].attractor, ref[i])
        << "state (" << obs[3 * i] << ", " << obs[3 * i + 1] << ", " << obs[3 * i + 2] << ")";
    EXPECT_GT(labels[i].time, 0.0);
    EXPECT_LT(labels[i].time, 1000.0);
    ++per_attractor[ref[i]];
  }
  // Both basins are exercised.
  EXPECT_GT(per_attractor[0], n / 4);
  EXPECT_GT(per_attractor[1], n / 4);
}

TEST_F(LabelerTest, AttractorPointsAreLabeledAtOnce) {
  GroundTruthLabeler labeler(system_, *set_);
  std::vector<double> obs;
  for (const auto& a : set_->attractors) obs.insert(obs.end(), {a.points[0][0], a.points[0][1], 0.0});
  std::vector<Label> labels(2);
  labeler.Label(obs, labels);
  EXPECT_EQ(labels[0].attractor, 0);
  EXPECT_EQ(labels[1].attractor, 1);
  // Captured within capture_periods forcing periods (3 by default).
  EXPECT_LE(labels[0].time, 3 * 2 * M_PI / 1.4 + 1e-9);
}

TEST_F(LabelerTest, ShortHorizonGivesUndecided) {
  LabelerOptions o;
  o.horizon = 5.0;  // about one forcing period: too short to be captured
  GroundTruthLabeler labeler(system_, *set_, o);
  std::vector<double> obs = {9.0, -14.0, 1.0};
  std::vector<Label> labels(1);
  labeler.Label(obs, labels);
  EXPECT_EQ(labels[0].attractor, kUndecided);
}

TEST_F(LabelerTest, BatchSizeDoesNotChangeLabels) {
  LabelerOptions small;
  small.batch = 7;
  GroundTruthLabeler a(system_, *set_), b(system_, *set_, small);
  Rng rng(5);
  std::vector<double> obs(3 * 100);
  for (int i = 0; i < 100; ++i) {
    obs[3 * i] = rng.Uniform(-10, 10);
    obs[3 * i + 1] = rng.Uniform(-15, 15);
    obs[3 * i + 2] = rng.Uniform(0, 2 * M_PI);
  }
  std::vector<int> la(100), lb(100);
  a.Classify(obs, la);
  b.Classify(obs, lb);
  EXPECT_EQ(la, lb);
}

TEST_F(LabelerTest, BadOptionsAreRefused) {
  LabelerOptions o;
  o.horizon = 0.0;
  EXPECT_THROW(GroundTruthLabeler(system_, *set_, o), InputError);
  EXPECT_THROW(GroundTruthLabeler(system_, AttractorSet{}), InputError);
}

}  // namespace
}  // namespace attractor
