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

}  // namespace
}  // namespace attractor
