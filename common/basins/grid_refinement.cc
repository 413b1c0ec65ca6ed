#include "common/basins/grid_refinement.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

#include "common/errors.h"
#include "common/labeler.h"

namespace attractor {
namespace {

// Strides of a grid (the last axis varies fastest).
std::vector<uint64_t> Strides(const GridSpec& grid) {
  const int axes = static_cast<int>(grid.sizes.size());
  std::vector<uint64_t> s(axes, 1);
  for (int a = axes - 2; a >= 0; --a) s[a] = s[a + 1] * static_cast<uint64_t>(grid.sizes[a + 1]);
  return s;
}

// Number of cells on axis a of coarse.
int Cells(const GridSpec& coarse, int a) {
  return coarse.domain[a].periodic ? coarse.sizes[a] : coarse.sizes[a] - 1;
}

}  // namespace

GridSpec RefineGrid(const GridSpec& coarse, int factor) {
  if (factor < 1 || factor > kMaxRefine)
    throw InputError("refine factor must be in [1, " + std::to_string(kMaxRefine) + "], got " +
                     std::to_string(factor));
  GridSpec fine = coarse;
  for (size_t a = 0; a < fine.sizes.size(); ++a)
    fine.sizes[a] =
        coarse.domain[a].periodic ? coarse.sizes[a] * factor : (coarse.sizes[a] - 1) * factor + 1;
  return fine;
}

std::vector<uint64_t> RefinementPoints(const GridSpec& coarse, std::span<const int8_t> labels,
                                       int factor) {
  const GridSpec fine = RefineGrid(coarse, factor);
  if (labels.size() != GridPoints(coarse))
    throw InputError("refinement: labels do not match the grid");
  if (factor == 1) return {};
  const int axes = static_cast<int>(coarse.sizes.size());
  const std::vector<uint64_t> cs = Strides(coarse), fs = Strides(fine);
  std::vector<uint8_t> mark(GridPoints(fine), 0);
  std::vector<int> cell(axes, 0), off(axes, 0);
  uint64_t cells = 1;
  for (int a = 0; a < axes; ++a) cells *= static_cast<uint64_t>(Cells(coarse, a));
  for (uint64_t c = 0; c < cells; ++c) {
    uint64_t rest = c;
    for (int a = axes - 1; a >= 0; --a) {
      cell[a] = static_cast<int>(rest % Cells(coarse, a));
      rest /= Cells(coarse, a);
    }
    // Mixed corners?
    int first = 0;
    bool mixed = false;
    for (int k = 0; k < (1 << axes) && !mixed; ++k) {
      uint64_t index = 0;
      for (int a = 0; a < axes; ++a)
        index += static_cast<uint64_t>((cell[a] + (k >> a & 1)) % coarse.sizes[a]) * cs[a];
      if (k == 0) first = labels[index];
      mixed = labels[index] != first;
    }
    if (!mixed) continue;
    // Every fine point of the closed cell: offsets in [0, factor]^D.
    std::fill(off.begin(), off.end(), 0);
    while (true) {
      uint64_t index = 0;
      for (int a = 0; a < axes; ++a)
        index += static_cast<uint64_t>((cell[a] * factor + off[a]) % fine.sizes[a]) * fs[a];
      mark[index] = 1;
      int a = axes - 1;
      while (a >= 0 && off[a] == factor) off[a--] = 0;
      if (a < 0) break;
      ++off[a];
    }
  }
  std::vector<uint64_t> points;
  std::vector<int> k(axes);
  for (uint64_t i = 0; i < mark.size(); ++i) {
    if (!mark[i]) continue;
    bool on_coarse = true;
    uint64_t rest = i;
    for (int a = axes - 1; a >= 0; --a) {
      on_coarse = on_coarse && (rest % fine.sizes[a]) % factor == 0;
      rest /= fine.sizes[a];
    }
    if (!on_coarse) points.push_back(i);
  }
  return points;
}

std::vector<int8_t> RefinedLabels(const GridSpec& coarse, std::span<const int8_t> labels,
                                  int factor, std::span<const uint64_t> points,
                                  std::span<const int8_t> point_labels) {
  const GridSpec fine = RefineGrid(coarse, factor);
  if (labels.size() != GridPoints(coarse) || points.size() != point_labels.size())
    throw InputError("refinement: labels do not match the grid or the refined points");
  const int axes = static_cast<int>(coarse.sizes.size());
  const std::vector<uint64_t> cs = Strides(coarse);
  const uint64_t total = GridPoints(fine);
  std::vector<int8_t> out(total);
  for (uint64_t i = 0; i < total; ++i) {
    // The lower corner of a coarse cell holding fine point i.
    uint64_t rest = i, index = 0;
    for (int a = axes - 1; a >= 0; --a) {
      index += (rest % fine.sizes[a]) / factor * cs[a];
      rest /= fine.sizes[a];
    }
    out[i] = labels[index];
  }
  for (size_t j = 0; j < points.size(); ++j) {
    if (points[j] >= total) throw InputError("refinement: refined point index out of range");
    out[points[j]] = point_labels[j];
  }
  return out;
}

bool LabelPoints(SystemPtr system, const AttractorSet& attractors, const GridSpec& grid,
                 std::span<const uint64_t> points, const LabelingOptions& options,
                 std::vector<int8_t>& out) {
  const size_t axes = grid.sizes.size();
  std::vector<double> obs(points.size() * axes);
  for (size_t i = 0; i < points.size(); ++i)
    GridPoint(grid, points[i], std::span<double>(obs).subspan(i * axes, axes));
  return LabelStates(std::move(system), attractors, obs, options, out);
}

bool LabelStates(SystemPtr system, const AttractorSet& attractors, std::span<const double> obs,
                 const LabelingOptions& options, std::vector<int8_t>& out) {
  Validate(options);
  const size_t axes = static_cast<size_t>(system->ObsDim());
  if (obs.size() % axes != 0) throw std::invalid_argument("LabelStates: partial observation");
  const size_t n = obs.size() / axes;
  out.assign(n, kNotLabeled);
  const size_t chunk = static_cast<size_t>(options.chunk);
  const size_t chunks = (n + chunk - 1) / chunk;
  std::atomic<size_t> next{0}, done{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  std::exception_ptr error;
  auto worker = [&] {
    try {
      GroundTruthLabeler labeler(system, attractors, options.labeler);
      std::vector<int> got;
      while (!failed && !(options.stop && options.stop->load())) {
        const size_t c = next.fetch_add(1);
        if (c >= chunks) break;
        const size_t begin = c * chunk, m = std::min(n, begin + chunk) - begin;
        got.resize(m);
        labeler.Classify(obs.subspan(begin * axes, m * axes), got);
        for (size_t i = 0; i < m; ++i) out[begin + i] = static_cast<int8_t>(got[i]);
        done += m;
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      if (!error) error = std::current_exception();
      failed = true;
    }
  };
  const int threads =
      static_cast<int>(std::min<size_t>(options.threads, std::max<size_t>(chunks, 1)));
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  return done == n;
}

std::vector<uint64_t> DeltaEncode(std::span<const uint64_t> ascending) {
  std::vector<uint64_t> d(ascending.size());
  for (size_t i = 0; i < d.size(); ++i) d[i] = ascending[i] - (i ? ascending[i - 1] : 0);
  return d;
}

std::vector<uint64_t> DeltaDecode(std::span<const uint64_t> deltas) {
  std::vector<uint64_t> v(deltas.size());
  for (size_t i = 0; i < v.size(); ++i) {
    if (i > 0 && deltas[i] == 0) throw InputError("refined point indices are not ascending");
    v[i] = deltas[i] + (i ? v[i - 1] : 0);
    if (i > 0 && v[i] < v[i - 1]) throw InputError("refined point indices overflow");
  }
  return v;
}

}  // namespace attractor
