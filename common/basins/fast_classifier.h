// The `fast` basin classifier, from the labeled grid (basin_grid.h): the
// per-attractor indicator values of the grid points are smoothed by a
// discrete separable Gaussian (sigma = 1 grid step on every axis, truncated
// at 3 steps) once, at construction; a query interpolates the smoothed
// indicators multilinearly from the 2^D corners of its grid cell and takes
// the argmax (the lowest index on a tie; kUndecided when all are zero, i.e.
// no labeled point nearby). Measured on the paper's 50^3 grid alone (20000
// random states): 99.35-99.5% accurate, 96-97% on states in cells with mixed
// corner labels, against 98.6% and 90% for interpolating the raw indicators
// (whose errors all lie in such cells; sigma 0.8 and 1.2 and cubic
// interpolation measured no better). The model builder therefore refines the
// boundary cells (common/basins/grid_refinement.h) and hands this class the finer
// grid: 99.7% and 98.2% (README). Periodic axes wrap (grid point k
// at lo + (hi - lo) k / n; the cell after point n - 1 ends at point 0); on non-periodic axes
// queries are clamped to the domain and the smoothing repeats the edge points beyond it.
//
// Immutable after construction: Classify may be called from any number of
// threads at once. Owns its copy of the labels and the smoothed field
// (4 bytes per grid point and attractor).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/basins/basin_classifier.h"
#include "common/basins/basin_grid.h"

namespace attractor {

class FastClassifier final : public BasinClassifier {
 public:
  static constexpr int kMaxAxes = 8;
  static constexpr int kMaxAttractors = 64;
  static constexpr double kDefaultSigma = 1.0;

  // labels: one per grid point, attractor index or kUndecided. Throws
  // InputError on a label out of range, a size mismatch, more than kMaxAxes
  // axes or kMaxAttractors attractors.
  // sigma: the smoothing width in grid steps (> 0).
  FastClassifier(GridSpec grid, std::vector<int8_t> labels, AttractorSet attractors,
                 double sigma = kDefaultSigma);

  void Classify(std::span<const double> obs, std::span<int> labels) override;
  const AttractorSet& attractors() const override { return attractors_; }
  // One observation (axes() values).
  int ClassifyOne(const double* obs) const;
  // Whether the 2^D corners of obs's grid cell do not all have the same label
  // (the cell touches a basin boundary).
  bool OnBoundary(const double* obs) const;
  // Whether obs lies outside the domain on a non-periodic axis (or is NaN
  // there), where queries are clamped to the edge and mean little.
  bool OutsideDomain(const double* obs) const;
  int axes() const { return axes_; }

 private:
  static constexpr int kRadius = 3;  // smoothing kernel half-width, grid steps

  // Cell of obs: on axis a, the lower corner index i[a] in [0, n) and the
  // fraction f[a] in [0, 1] of the way to the next point.
  void Cell(const double* obs, int64_t* i, double* f) const;
  // Offset (index times stride) of point i on axis a, wrapped or clamped.
  int64_t Offset(int a, int64_t i) const;
  void Smooth();

  GridSpec grid_;
  std::vector<int8_t> labels_;
  AttractorSet attractors_;
  int axes_;
  int k_;  // attractors
  double sigma_;
  std::vector<int64_t> stride_;
  std::vector<float> field_;  // smoothed indicators, k_ per grid point
};

}  // namespace attractor
