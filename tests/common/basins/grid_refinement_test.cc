#include "common/basins/grid_refinement.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "common/basins/basin_model.h"
#include "common/basins/fast_classifier.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/rng.h"
#include "common/systems.h"
#include "fakes/grid_labels.h"

namespace attractor {
namespace {

using testing::LabelsOf;
using testing::TwoAttractors;

// A curved two-basin pattern with bands narrower than a coarse cell.
int Truth(const double* o) { return std::sin(0.9 * o[0] + 0.3 * o[1] + o[2]) > 0.3 ? 1 : 0; }

TEST(GridRefinement, FineGridSharesCoarsePoints) {
  auto sys = MakeSystem("duffing");
  const GridSpec coarse = MakeGrid(*sys, 5);
  const GridSpec fine = RefineGrid(coarse, 3);
  EXPECT_EQ(fine.sizes, (std::vector<int>{13, 13, 15}));  // phase periodic: 5 * 3
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < 5; ++k)
      EXPECT_NEAR(GridCoordinate(fine, a, 3 * k), GridCoordinate(coarse, a, k), 1e-12);
  EXPECT_THROW(RefineGrid(coarse, 0), InputError);
  EXPECT_THROW(RefineGrid(coarse, kMaxRefine + 1), InputError);
}

TEST(GridRefinement, PointsOnlyInBoundaryCells) {
  auto sys = MakeSystem("duffing");
  const GridSpec coarse = MakeGrid(*sys, 11);  // x step 2
  // Boundary between x points 5 (x = 0) and 6 (x = 2): one slab of cells.
  const auto labels = LabelsOf(coarse, [](const double* o) { return o[0] > 1 ? 1 : 0; });
  const std::vector<uint64_t> points = RefinementPoints(coarse, labels, 2);
  const GridSpec fine = RefineGrid(coarse, 2);
  // Fine x index 11 (the midpoint) on every fine (v, phi) point, plus the
  // non-coarse points of the cell faces x = 0 and x = 2.
  const uint64_t plane = static_cast<uint64_t>(fine.sizes[1]) * fine.sizes[2];
  const uint64_t coarse_plane = static_cast<uint64_t>(coarse.sizes[1]) * coarse.sizes[2];
  EXPECT_EQ(points.size(), plane + 2 * (plane - coarse_plane));
  double obs[3];
  for (uint64_t p : points) {
    GridPoint(fine, p, obs);
    EXPECT_GE(obs[0], -1e-9);
    EXPECT_LE(obs[0], 2 + 1e-9);
  }
  EXPECT_TRUE(std::is_sorted(points.begin(), points.end()));
  EXPECT_EQ(DeltaDecode(DeltaEncode(points)), points);
  EXPECT_TRUE(RefinementPoints(coarse, std::vector<int8_t>(labels.size(), 1), 2).empty());
}

TEST(GridRefinement, RefinedLabelsFillCellsAndKeepTruth) {
  auto sys = MakeSystem("duffing");
  const GridSpec coarse = MakeGrid(*sys, 12);
  const auto labels = LabelsOf(coarse, Truth);
  const std::vector<uint64_t> points = RefinementPoints(coarse, labels, 2);
  const GridSpec fine = RefineGrid(coarse, 2);
  std::vector<int8_t> point_labels(points.size());
  double obs[3];
  for (size_t i = 0; i < points.size(); ++i) {
    GridPoint(fine, points[i], obs);
    point_labels[i] = static_cast<int8_t>(Truth(obs));
  }
  const std::vector<int8_t> dense = RefinedLabels(coarse, labels, 2, points, point_labels);
  ASSERT_EQ(dense.size(), GridPoints(fine));
  const auto exact = LabelsOf(fine, Truth);
  uint64_t wrong = 0;
  for (size_t i = 0; i < dense.size(); ++i) wrong += dense[i] != exact[i];
  // Only thin bands missed by the coarse grid can be wrong.
  EXPECT_LT(static_cast<double>(wrong) / dense.size(), 0.02);
  // Coarse points keep their labels.
  for (uint64_t i = 0; i < labels.size(); i += 37) {
    GridPoint(coarse, i, obs);
    int64_t k[3];
    uint64_t fi = 0;
    for (int a = 0; a < 3; ++a) {
      const double lo = coarse.domain[a].lo, hi = coarse.domain[a].hi;
      const int n = fine.sizes[a];
      k[a] = std::lround((obs[a] - lo) / (hi - lo) * (coarse.domain[a].periodic ? n : n - 1));
      fi = fi * n + k[a];
    }
    EXPECT_EQ(dense[fi], labels[i]);
  }
  EXPECT_THROW(RefinedLabels(coarse, labels, 2, points, {}), InputError);
}

TEST(GridRefinement, RefinedModelIsMoreAccurateAndRoundTrips) {
  auto sys = MakeSystem("duffing");
  const GridSpec coarse = MakeGrid(*sys, 16);
  const auto labels = LabelsOf(coarse, Truth);
  const std::vector<uint64_t> points = RefinementPoints(coarse, labels, 2);
  const GridSpec fine = RefineGrid(coarse, 2);
  std::string point_labels(points.size(), '\0');
  double obs[3];
  for (size_t i = 0; i < points.size(); ++i) {
    GridPoint(fine, points[i], obs);
    point_labels[i] = static_cast<char>(Truth(obs));
  }
  pb::BasinModel model;
  *model.mutable_system() = ToProto(*sys, sys->DefaultDomain());
  *model.mutable_grid() = ToProto(coarse);
  *model.mutable_labeler() = ToProto(LabelerOptions{}, DiscoveryOptions{});
  for (auto& a : ToProto(TwoAttractors())) *model.add_attractors() = a;
  model.set_classifier_kind("fast");
  model.set_labels(std::string(labels.begin(), labels.end()));
  const auto plain = MakeClassifier(model);
  model.set_refine(2);
  for (uint64_t d : DeltaEncode(points)) model.add_refined_points(d);
  model.set_refined_labels(point_labels);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("grid_refinement_test." + std::to_string(getpid()) + ".pb"))
                               .string();
  SaveBasinModel(path, model);
  const pb::BasinModel back = LoadBasinModel(path, &model.system());
  std::filesystem::remove(path);
  const auto refined = MakeClassifier(back);
  Rng rng(7);
  int plain_ok = 0, refined_ok = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double o[3] = {rng.Uniform(-10, 10), rng.Uniform(-15, 15), rng.Uniform(0, 2 * M_PI)};
    int a = 0, b = 0;
    plain->Classify(o, std::span<int>(&a, 1));
    refined->Classify(o, std::span<int>(&b, 1));
    plain_ok += a == Truth(o);
    refined_ok += b == Truth(o);
  }
  EXPECT_GT(refined_ok, plain_ok + n / 200) << plain_ok << " " << refined_ok;
  EXPECT_GT(refined_ok, 0.97 * n);
  // An inconsistent refinement is refused on load.
  model.set_refined_labels(point_labels.substr(1));
  SaveBasinModel(path, model);
  EXPECT_THROW(LoadBasinModel(path, nullptr), InputError);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace attractor
