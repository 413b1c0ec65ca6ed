// Refinement of a labeled grid's boundary cells (those whose 2^D corner labels
// are not all equal): the grid refined `factor` times per axis (the fine grid,
// RefineGrid) has its points inside and on boundary cells labeled by the
// ground truth (RefinementPoints, LabelPoints); every other fine point takes
// the label of its coarse cell, whose corners all agree (RefinedLabels). The
// fast classifier then works on the dense fine labels.
//
// Fine grid: a non-periodic axis of n points gets (n - 1) * factor + 1, a
// periodic one n * factor; fine point factor * k is coarse point k.
// Units: those of the grid (basin_grid.h). Thread safety: the functions are
// pure; LabelPoints runs its own worker threads.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/attractors.h"
#include "common/basins/basin_grid.h"
#include "common/dynamical_system.h"

namespace attractor {

inline constexpr int kMaxRefine = 4;

// Throws InputError unless 1 <= factor <= kMaxRefine.
GridSpec RefineGrid(const GridSpec& coarse, int factor);

// Fine-grid indices, ascending, of the fine points that are not coarse points
// and lie in (or on) a boundary cell of coarse (labels: one per coarse point).
std::vector<uint64_t> RefinementPoints(const GridSpec& coarse, std::span<const int8_t> labels,
                                       int factor);

// Dense labels of the fine grid: coarse points' labels, point_labels[i] at
// points[i], and the coarse cell's label elsewhere. Throws InputError on
// inconsistent sizes or an index out of range.
std::vector<int8_t> RefinedLabels(const GridSpec& coarse, std::span<const int8_t> labels,
                                  int factor, std::span<const uint64_t> points,
                                  std::span<const int8_t> point_labels);

// Labels the points of grid at indices points with the ground truth
// (options.threads workers, options.chunk points per unit of work; stops
// between chunks when *options.stop is set; progress/save callbacks unused).
// Returns true when all are labeled (out then holds one label per point).
bool LabelPoints(SystemPtr system, const AttractorSet& attractors, const GridSpec& grid,
                 std::span<const uint64_t> points, const LabelingOptions& options,
                 std::vector<int8_t>& out);

// The same for any observations (obs: ObsDim() values each, in chunks of
// options.chunk states): out gets one label per observation.
bool LabelStates(SystemPtr system, const AttractorSet& attractors, std::span<const double> obs,
                 const LabelingOptions& options, std::vector<int8_t>& out);

// Delta coding of ascending indices (for the model file): each value minus
// the previous one (the first as is). DeltaDecode throws InputError when the
// result is not strictly ascending.
std::vector<uint64_t> DeltaEncode(std::span<const uint64_t> ascending);
std::vector<uint64_t> DeltaDecode(std::span<const uint64_t> deltas);

}  // namespace attractor
