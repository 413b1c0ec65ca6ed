#include "common/basins/basin_grid.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <mutex>
#include <string>
#include <thread>

#include "common/errors.h"

namespace attractor {

GridSpec MakeGrid(const DynamicalSystem& system, int n, const Domain& domain) {
  GridSpec g;
  g.domain = domain.empty() ? system.DefaultDomain() : domain;
  g.sizes.assign(g.domain.size(), n);
  return g;
}

uint64_t GridPoints(const GridSpec& grid) {
  uint64_t n = 1;
  for (int s : grid.sizes) n *= static_cast<uint64_t>(std::max(s, 0));
  return grid.sizes.empty() ? 0 : n;
}

uint64_t GridMemoryBytes(const GridSpec& grid) {
  // In floating point first: a product of absurd sizes must not wrap around.
  double points = 1.0;
  for (int s : grid.sizes) points *= std::max(s, 0);
  const double bytes = 27.0 * points + (1 << 20);
  return bytes >= 1.8e19 ? UINT64_MAX : static_cast<uint64_t>(bytes);
}

void Validate(const GridSpec& grid, const DynamicalSystem& system) {
  const size_t axes = static_cast<size_t>(system.ObsDim());
  if (grid.sizes.size() != axes || grid.domain.size() != axes)
    throw InputError("grid needs " + std::to_string(axes) + " axes, got " +
                     std::to_string(grid.sizes.size()));
  for (size_t a = 0; a < axes; ++a)
    if (grid.sizes[a] < 2)
      throw InputError("grid size on axis " + grid.domain[a].name + " must be >= 2, got " +
                       std::to_string(grid.sizes[a]));
  ValidateDomain(grid.domain, system);
  const uint64_t bytes = GridMemoryBytes(grid);
  if (bytes > kMaxGridBytes) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g", static_cast<double>(bytes) / (1 << 30));
    throw InputError("grid too large: it would take " + std::string(buf) +
                     " GiB of memory, the limit is " + std::to_string(kMaxGridBytes >> 30) +
                     " GiB");
  }
}

double GridCoordinate(const GridSpec& grid, int axis, int k) {
  const Interval& iv = grid.domain[axis];
  const int n = grid.sizes[axis];
  return iv.lo + (iv.hi - iv.lo) * k / (iv.periodic ? n : n - 1);
}

void GridPoint(const GridSpec& grid, uint64_t index, std::span<double> obs) {
  for (int a = static_cast<int>(grid.sizes.size()) - 1; a >= 0; --a) {
    const uint64_t n = static_cast<uint64_t>(grid.sizes[a]);
    obs[a] = GridCoordinate(grid, a, static_cast<int>(index % n));
    index /= n;
  }
}

pb::GridSpec ToProto(const GridSpec& grid) {
  pb::GridSpec p;
  for (int s : grid.sizes) p.add_sizes(static_cast<uint32_t>(s));
  for (const Interval& iv : grid.domain) {
    auto* q = p.add_domain();
    q->set_name(iv.name);
    q->set_lo(iv.lo);
    q->set_hi(iv.hi);
    q->set_periodic(iv.periodic);
  }
  return p;
}

GridSpec GridFromProto(const pb::GridSpec& proto) {
  GridSpec g;
  for (uint32_t s : proto.sizes())
    g.sizes.push_back(static_cast<int>(std::min<uint32_t>(s, 1u << 30)));
  for (const auto& iv : proto.domain())
    g.domain.push_back({iv.name(), iv.lo(), iv.hi(), iv.periodic()});
  return g;
}

void Validate(const LabelingOptions& o) {
  if (o.threads < 1 || o.threads > 256) throw InputError("labeling threads must be in [1, 256]");
  if (o.chunk < 1) throw InputError("labeling chunk must be >= 1");
  if (!(o.progress_every > 0.0) || !(o.save_every > 0.0))
    throw InputError("labeling progress and save intervals must be > 0");
  Validate(o.labeler);
}

bool LabelGrid(SystemPtr system, const AttractorSet& attractors, const GridSpec& grid,
               const LabelingOptions& options, std::vector<int8_t>& labels) {
  Validate(options);
  Validate(grid, *system);
  const uint64_t total = GridPoints(grid);
  if (labels.size() != total) throw std::invalid_argument("LabelGrid: labels size differs");
  const uint64_t chunk = static_cast<uint64_t>(options.chunk);
  std::vector<uint64_t> pending;  // chunk indices
  uint64_t done = 0;
  for (uint64_t c = 0; c * chunk < total; ++c) {
    const uint64_t end = std::min(total, (c + 1) * chunk);
    const bool all = std::none_of(labels.begin() + c * chunk, labels.begin() + end,
                                  [](int8_t l) { return l == kNotLabeled; });
    if (all) {
      done += end - c * chunk;
    } else {
      pending.push_back(c);
    }
  }
  const uint64_t done_before = done;
  const int axes = static_cast<int>(grid.sizes.size());

  std::mutex mu;
  std::condition_variable cv;
  std::atomic<uint64_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  int running = 0;

  auto stopped = [&] { return failed.load() || (options.stop && options.stop->load()); };
  auto worker = [&] {
    try {
      GroundTruthLabeler labeler(system, attractors, options.labeler);
      std::vector<double> obs;
      std::vector<int> out;
      while (!stopped()) {
        const uint64_t k = next.fetch_add(1);
        if (k >= pending.size()) break;
        if (options.max_chunks >= 0 && k >= static_cast<uint64_t>(options.max_chunks)) break;
        const uint64_t begin = pending[k] * chunk, end = std::min(total, begin + chunk);
        const size_t m = end - begin;
        obs.resize(m * axes);
        out.resize(m);
        for (size_t i = 0; i < m; ++i)
          GridPoint(grid, begin + i, std::span<double>(obs).subspan(i * axes, axes));
        labeler.Classify(obs, out);
        std::lock_guard<std::mutex> lock(mu);
        for (size_t i = 0; i < m; ++i) labels[begin + i] = static_cast<int8_t>(out[i]);
        done += m;
        cv.notify_all();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      if (!error) error = std::current_exception();
      failed = true;
    }
    std::lock_guard<std::mutex> lock(mu);
    --running;
    cv.notify_all();
  };

  // A callback's error stops the workers and is rethrown after they end.
  auto Guard = [&](const std::function<void()>& f) {
    try {
      f();
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      if (!error) error = std::current_exception();
      failed = true;
    }
  };

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last_progress = start, last_save = start;
  const int threads =
      static_cast<int>(std::min<uint64_t>(options.threads, std::max<size_t>(pending.size(), 1)));
  running = threads;
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  auto seconds = [](Clock::duration d) { return std::chrono::duration<double>(d).count(); };
  auto progress = [&](Clock::time_point now) {
    LabelingProgress p;
    p.done = done;
    p.total = total;
    p.seconds = seconds(now - start);
    p.rate = p.seconds > 0 ? static_cast<double>(done - done_before) / p.seconds : 0.0;
    return p;
  };
  {
    std::unique_lock<std::mutex> lock(mu);
    while (running > 0) {
      cv.wait_for(lock, std::chrono::milliseconds(100));
      const auto now = Clock::now();
      if (options.on_progress && seconds(now - last_progress) >= options.progress_every) {
        const LabelingProgress p = progress(now);
        lock.unlock();
        Guard([&] { options.on_progress(p); });
        lock.lock();
        last_progress = now;
      }
      if (options.on_save && seconds(now - last_save) >= options.save_every) {
        const std::vector<int8_t> snapshot = labels;
        lock.unlock();
        Guard([&] { options.on_save(snapshot); });
        lock.lock();
        last_save = Clock::now();
      }
    }
  }
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  if (options.on_progress) options.on_progress(progress(Clock::now()));
  return done == total;
}

}  // namespace attractor
