// Test helpers for basin grids: grid labels from a function of the point's
// observation, and two named attractors with plausible Duffing points.
#pragma once

#include <cstdint>
#include <vector>

#include "common/attractors.h"
#include "common/basins/basin_grid.h"

namespace attractor::testing {

template <typename F>
std::vector<int8_t> LabelsOf(const GridSpec& grid, F f) {
  std::vector<int8_t> labels(GridPoints(grid));
  double obs[3];
  for (uint64_t i = 0; i < labels.size(); ++i) {
    GridPoint(grid, i, obs);
    labels[i] = static_cast<int8_t>(f(obs));
  }
  return labels;
}

inline AttractorSet TwoAttractors() {
  AttractorSet set;
  set.attractors.push_back({"SA", 1, {{-1.0, 0.2}}, {1.0, 1.5}, 1});
  set.attractors.push_back({"LA", 1, {{3.0, 6.9}}, {6.0, 7.6}, 1});
  return set;
}

}  // namespace attractor::testing
