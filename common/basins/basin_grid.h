// The labeled basin grid: a regular grid over a box of observations
// [x..., phi], each point labeled by the ground-truth labeler, in parallel and
// in chunks so that labeling can stop between chunks and be continued later.
//
// Grid layout (as pb::GridSpec): sizes[a] points on axis a; a non-periodic axis
// has points lo + (hi - lo) k / (n - 1), a periodic one (the phase)
// lo + (hi - lo) k / n, k in [0, n). Point index: the last axis varies fastest.
// Units: those of the system's observation (phases in radians); times in
// seconds of wall clock.
// Thread safety: the grid functions are pure; LabelGrid runs its own worker
// threads (one GroundTruthLabeler each) and calls back on the calling thread.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "attractor.pb.h"
#include "common/attractors.h"
#include "common/dynamical_system.h"
#include "common/labeler.h"

namespace attractor {

// Label of a grid point not labeled yet (in partial grids).
inline constexpr int8_t kNotLabeled = -2;
// Largest grid accepted, by GridMemoryBytes.
inline constexpr uint64_t kMaxGridBytes = uint64_t{2} << 30;

struct GridSpec {
  std::vector<int> sizes;  // points per axis, one per observation coordinate
  Domain domain;           // the box; periodic axes wrap
};

// n points on every axis of domain (empty: the system's default domain).
GridSpec MakeGrid(const DynamicalSystem& system, int n, const Domain& domain = {});
uint64_t GridPoints(const GridSpec& grid);
// Estimated peak memory of building a model, in bytes: per point one byte for
// the labels, one for a partial-grid snapshot, one for the serialized file and
// 24 for the fast classifier's smoothed field of two attractors while it is
// built (fast_classifier.h); plus 1 MiB.
uint64_t GridMemoryBytes(const GridSpec& grid);
// Throws InputError: wrong number of axes, a size below 2, a bad domain, or a
// grid needing more than kMaxGridBytes (saying how much it would take).
void Validate(const GridSpec& grid, const DynamicalSystem& system);
// Coordinate of point k on axis a.
double GridCoordinate(const GridSpec& grid, int axis, int k);
// Observation of grid point index (obs.size() == number of axes).
void GridPoint(const GridSpec& grid, uint64_t index, std::span<double> obs);

pb::GridSpec ToProto(const GridSpec& grid);
GridSpec GridFromProto(const pb::GridSpec& proto);

struct LabelingProgress {
  uint64_t done = 0;   // points labeled, including those of earlier runs
  uint64_t total = 0;  // grid points
  double seconds = 0;  // wall time of this run
  double rate = 0;     // points per second in this run
};

struct LabelingOptions {
  int threads = 2;   // worker threads, each with its own GroundTruthLabeler
  int chunk = 4096;  // points per chunk (the unit of work and of stopping)
  LabelerOptions labeler;
  // Checked between chunks; labeling stops once it is set (not owned).
  const std::atomic<bool>* stop = nullptr;
  // Stop after this many chunks of this run (tests); < 0: no limit.
  int64_t max_chunks = -1;
  double progress_every = 0.5;  // seconds between on_progress calls
  double save_every = 5.0;      // seconds between on_save calls
  // Called on the calling thread (never concurrently): progress, and a
  // snapshot of the labels (kNotLabeled where pending) to save.
  std::function<void(const LabelingProgress&)> on_progress;
  std::function<void(std::span<const int8_t>)> on_save;
};

// Throws InputError on bad options.
void Validate(const LabelingOptions& options);

// Labels the points of grid whose labels are kNotLabeled, chunk by chunk
// (chunk k = points [k * chunk, (k + 1) * chunk)); labels must hold
// GridPoints(grid) values and a chunk is always labeled as a whole, so the
// result does not depend on the thread count or on interruptions. Returns
// true when every point is labeled, false when stopped (labels then holds
// every finished chunk; on_save is not called for the final state). Worker
// errors are rethrown.
bool LabelGrid(SystemPtr system, const AttractorSet& attractors, const GridSpec& grid,
               const LabelingOptions& options, std::vector<int8_t>& labels);

}  // namespace attractor
