#include "common/basins/fast_classifier.h"
#include "fakes/grid_labels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <thread>

#include "common/errors.h"
#include "common/labeler.h"
#include "common/rng.h"
#include "common/systems.h"

namespace attractor {
namespace {

using testing::LabelsOf;
using testing::TwoAttractors;

TEST(FastClassifier, HalfSpaceBoundaryMidwayBetweenPoints) {
  auto sys = MakeSystem("duffing");
  const GridSpec grid = MakeGrid(*sys, 21);  // x step 1
  FastClassifier c(grid, LabelsOf(grid, [](const double* o) { return o[0] > 0.1 ? 1 : 0; }),
                   TwoAttractors());
  Rng rng(3);
  for (int i = 0; i < 1000; ++i) {
    const double o[3] = {rng.Uniform(-10, 10), rng.Uniform(-15, 15), rng.Uniform(0, 2 * M_PI)};
    if (std::abs(o[0] - 0.5) > 0.01) {
      EXPECT_EQ(c.ClassifyOne(o), o[0] > 0.5 ? 1 : 0) << o[0];
    }
  }
  // Outside the domain: clamped.
  const double far[3] = {100, 0, 1};
  EXPECT_EQ(c.ClassifyOne(far), 1);
}

TEST(FastClassifier, PhaseWraps) {
  auto sys = MakeSystem("duffing");
  const GridSpec grid = MakeGrid(*sys, 10);  // phase points 2 pi k / 10
  // LA on phase points 9, 0 and 1: a band across the wrap.
  FastClassifier c(grid,
                   LabelsOf(grid,
                            [](const double* o) {
                              const int k = static_cast<int>(std::lround(o[2] / (2 * M_PI / 10)));
                              return k == 9 || k == 0 || k == 1 ? 1 : 0;
                            }),
                   TwoAttractors());
  const double step = 2 * M_PI / 10;
  for (double phi : {2 * M_PI - 0.1 * step, -0.1 * step, 4 * M_PI + 0.1 * step, 0.0, 1.2 * step}) {
    const double o[3] = {0, 0, phi};
    EXPECT_EQ(c.ClassifyOne(o), 1) << phi;
  }
  for (double phi : {5.5 * step, 3.0 * step, -3.0 * step}) {
    const double o[3] = {0, 0, phi};
    EXPECT_EQ(c.ClassifyOne(o), 0) << phi;
  }
  // Symmetric about phase 0.
  for (double f : {0.3, 1.4, 1.6, 2.5}) {
    const double a[3] = {1, 2, f * step}, b[3] = {1, 2, -f * step};
    EXPECT_EQ(c.ClassifyOne(a), c.ClassifyOne(b)) << f;
  }
  const double near_end[3] = {0, 0, 2 * M_PI - 0.1 * step};
  const double inside[3] = {0, 0, 4.5 * step};
  EXPECT_TRUE(!c.OnBoundary(near_end));  // points 9 and 0 both LA
  const double edge[3] = {0, 0, 1.5 * step};
  EXPECT_TRUE(c.OnBoundary(edge));
  EXPECT_FALSE(c.OnBoundary(inside));
}

// Outside the domain on x or v (or NaN there) counts; the periodic phase never does.
TEST(FastClassifier, OutsideDomainOnlyOnBoundedAxes) {
  auto sys = MakeSystem("duffing");
  const GridSpec grid = MakeGrid(*sys, 5);
  FastClassifier c(grid, std::vector<int8_t>(GridPoints(grid), 0), TwoAttractors());
  const Interval& x = grid.domain[0];
  const Interval& v = grid.domain[1];
  const double inside[3] = {x.lo, v.hi, 0.3}, far_phase[3] = {0, 0, 40 * M_PI};
  const double past_x[3] = {x.hi + 1e-9, 0, 0}, below_v[3] = {0, v.lo - 1, 0};
  const double nan_x[3] = {std::nan(""), 0, 0};
  EXPECT_FALSE(c.OutsideDomain(inside));
  EXPECT_FALSE(c.OutsideDomain(far_phase));
  EXPECT_TRUE(c.OutsideDomain(past_x));
  EXPECT_TRUE(c.OutsideDomain(below_v));
  EXPECT_TRUE(c.OutsideDomain(nan_x));
}

TEST(FastClassifier, UndecidedCornersDoNotVote) {
  auto sys = MakeSystem("duffing");
  const GridSpec grid = MakeGrid(*sys, 5);
  FastClassifier all_undecided(grid, std::vector<int8_t>(GridPoints(grid), kUndecided),
                               TwoAttractors());
  const double o[3] = {0.3, 0.3, 0.3};
  EXPECT_EQ(all_undecided.ClassifyOne(o), kUndecided);
  FastClassifier mostly(
      grid, LabelsOf(grid, [](const double* p) { return p[0] == -10 && p[1] == -15 ? 0 : -1; }),
      TwoAttractors());
  const double corner[3] = {-9.9, -14.9, 0.1};
  EXPECT_EQ(mostly.ClassifyOne(corner), 0);
}

TEST(FastClassifier, RefusesBadLabels) {
  auto sys = MakeSystem("duffing");
  const GridSpec grid = MakeGrid(*sys, 3);
  EXPECT_THROW(FastClassifier(grid, std::vector<int8_t>(27, 2), TwoAttractors()), InputError);
  EXPECT_THROW(FastClassifier(grid, std::vector<int8_t>(26, 0), TwoAttractors()), InputError);
}

// The paper's 50^3 grid, labeled once for the suite (about 12 s on 2 cores).
class FullGrid : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    system_ = MakeSystem("duffing");
    attractors_ = new AttractorSet(DiscoverAttractors(system_));
    grid_ = new GridSpec(MakeGrid(*system_, 50));
    std::vector<int8_t> labels(GridPoints(*grid_), kNotLabeled);
    ASSERT_TRUE(LabelGrid(system_, *attractors_, *grid_, LabelingOptions{}, labels));
    classifier_ = new FastClassifier(*grid_, labels, *attractors_);
  }
  static void TearDownTestSuite() {
    delete classifier_;
    delete grid_;
    delete attractors_;
    system_.reset();
  }
  static SystemPtr system_;
  static AttractorSet* attractors_;
  static GridSpec* grid_;
  static FastClassifier* classifier_;
};
SystemPtr FullGrid::system_;
AttractorSet* FullGrid::attractors_ = nullptr;
GridSpec* FullGrid::grid_ = nullptr;
FastClassifier* FullGrid::classifier_ = nullptr;

TEST_F(FullGrid, AccurateOnRandomStates) {
  const int n = 2000;
  Rng rng(2024);
  std::vector<double> obs(3 * n);
  for (int i = 0; i < n; ++i) {
    obs[3 * i] = rng.Uniform(-10, 10);
    obs[3 * i + 1] = rng.Uniform(-15, 15);
    obs[3 * i + 2] = rng.Uniform(0, 2 * M_PI);
  }
  std::vector<int> truth(n), got(n);
  std::thread half([&] {
    GroundTruthLabeler labeler(system_, *attractors_);
    labeler.Classify(std::span<const double>(obs).first(3 * n / 2),
                     std::span<int>(truth).first(n / 2));
  });
  GroundTruthLabeler labeler(system_, *attractors_);
  labeler.Classify(std::span<const double>(obs).subspan(3 * n / 2),
                   std::span<int>(truth).subspan(n / 2));
  half.join();
  classifier_->Classify(obs, got);
  int correct = 0;
  for (int i = 0; i < n; ++i) correct += got[i] == truth[i];
  EXPECT_GE(correct, 0.99 * n) << correct << "/" << n;
}

}  // namespace
}  // namespace attractor
