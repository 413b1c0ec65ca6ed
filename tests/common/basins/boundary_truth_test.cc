#include "common/basins/boundary_truth.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "common/attractors.h"
#include "common/basins/basin_grid.h"
#include "common/rng.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

// A coarse grid labeled by the ground truth: its boundary cells are wide, so
// the fast classifier alone is often wrong there.
// The fast classifier of an 8^3 grid labeled by the ground truth.
std::shared_ptr<const FastClassifier> CoarseGrid(SystemPtr system, const AttractorSet& set) {
  const GridSpec grid = MakeGrid(*system, 8);
  std::vector<int8_t> labels(GridPoints(grid), kNotLabeled);
  EXPECT_TRUE(LabelGrid(system, set, grid, LabelingOptions{}, labels));
  return std::make_shared<const FastClassifier>(grid, labels, set);
}

TEST(BoundaryTruth, TruthInBoundaryCellsGridElsewhere) {
  SystemPtr system = MakeSystem("duffing");
  const AttractorSet set = DiscoverAttractors(system);
  GroundTruthLabeler labeler(system, set);
  auto fast = CoarseGrid(system, set);
  BoundaryTruthClassifier hybrid(fast, std::make_unique<GroundTruthLabeler>(system, set));

  Rng rng(7);
  const Domain domain = system->DefaultDomain();
  const int n = 300;
  std::vector<double> obs;
  for (int i = 0; i < n; ++i)
    for (const Interval& axis : domain) obs.push_back(rng.Uniform(axis.lo, axis.hi));
  std::vector<int> got(n), truth(n);
  hybrid.Classify(obs, got);
  labeler.Classify(obs, truth);
  int boundary = 0, fast_right = 0, hybrid_right = 0;
  for (int i = 0; i < n; ++i) {
    const double* o = &obs[static_cast<size_t>(i) * 3];
    const int f = fast->ClassifyOne(o);
    if (fast->OnBoundary(o)) {
      ++boundary;
      EXPECT_EQ(got[i], truth[i]) << "state " << i << " is in a boundary cell";
    } else {
      EXPECT_EQ(got[i], f) << "state " << i << " is away from the boundary";
    }
    fast_right += f == truth[i];
    hybrid_right += got[i] == truth[i];
  }
  EXPECT_GT(boundary, 0);
  EXPECT_EQ(hybrid.queries(), n);
  EXPECT_EQ(hybrid.truth_queries(), boundary);
  EXPECT_GT(hybrid_right, fast_right)
      << "the coarse grid should be wrong somewhere near the boundary";
}

// With a base classifier (an adaptive model's nearest neighbours): the base
// away from the cells' boundary, the truth in boundary cells.
TEST(BoundaryTruth, BaseClassifierAwayFromBoundaryCells) {
  SystemPtr system = MakeSystem("duffing");
  const AttractorSet set = DiscoverAttractors(system);
  GroundTruthLabeler labeler(system, set);
  auto cells = CoarseGrid(system, set);
  BoundaryTruthClassifier hybrid(cells, std::make_unique<GroundTruthLabeler>(system, set),
                                 std::make_shared<testing::FunctionClassifier>(
                                     set, [](std::span<const double>) { return 1; }, 3));
  Rng rng(8);
  const int n = 200;
  std::vector<double> obs;
  for (int i = 0; i < n; ++i)
    for (const Interval& axis : system->DefaultDomain()) obs.push_back(rng.Uniform(axis.lo, axis.hi));
  std::vector<int> got(n), truth(n);
  hybrid.Classify(obs, got);
  labeler.Classify(obs, truth);
  int away = 0;
  for (int i = 0; i < n; ++i) {
    const double* o = &obs[static_cast<size_t>(i) * 3];
    if (cells->OnBoundary(o)) {
      EXPECT_EQ(got[i], truth[i]) << "state " << i << " is in a boundary cell";
    } else {
      EXPECT_EQ(got[i], 1) << "state " << i << " is away from the boundary";
      ++away;
    }
  }
  EXPECT_GT(away, 0);
}

// Outside the model's domain a grid query is clamped to the edge; the truth
// answers there instead (a policy that drives the state far out cannot
// exploit the clamped edge cells).
TEST(BoundaryTruth, TruthOutsideTheDomain) {
  SystemPtr system = MakeSystem("duffing");
  const AttractorSet set = DiscoverAttractors(system);
  GroundTruthLabeler labeler(system, set);
  // A grid whose labels all say attractor 0: only the truth can say 1.
  const GridSpec grid = MakeGrid(*system, 4);
  auto cells =
      std::make_shared<const FastClassifier>(grid, std::vector<int8_t>(GridPoints(grid), 0), set);
  BoundaryTruthClassifier hybrid(cells, std::make_unique<GroundTruthLabeler>(system, set));
  Rng rng(9);
  const Domain domain = system->DefaultDomain();
  const int n = 120;
  std::vector<double> obs;
  for (int i = 0; i < n; ++i) {
    // Every other state up to twice the half-width beyond the box on x or v.
    for (int a = 0; a < 3; ++a) {
      const Interval& axis = domain[a];
      const double w = axis.hi - axis.lo;
      const bool out = i % 2 == 1 && a == i % 4 / 2;
      obs.push_back(out ? (rng.Uniform(0, 1) < 0.5 ? axis.lo - rng.Uniform(0.01, 1) * w
                                                   : axis.hi + rng.Uniform(0.01, 1) * w)
                        : rng.Uniform(axis.lo, axis.hi));
    }
  }
  std::vector<int> got(n), truth(n);
  hybrid.Classify(obs, got);
  labeler.Classify(obs, truth);
  int outside = 0, outside_ones = 0;
  for (int i = 0; i < n; ++i) {
    const double* o = &obs[static_cast<size_t>(i) * 3];
    if (i % 2 == 1) {
      ASSERT_TRUE(cells->OutsideDomain(o)) << i;
      EXPECT_EQ(got[i], truth[i]) << "state " << i << " is outside the domain";
      ++outside;
      outside_ones += truth[i] == 1;
    } else {
      ASSERT_FALSE(cells->OutsideDomain(o)) << i;
      EXPECT_EQ(got[i], 0) << "state " << i << " is inside, away from any boundary";
    }
  }
  EXPECT_EQ(hybrid.truth_queries(), outside);
  EXPECT_GT(outside_ones, 0) << "no outside state the grid's constant label gets wrong";
}

}  // namespace
}  // namespace attractor
