// attractor-bench: throughput figures of the simulation core (Google Benchmark).
// Run: build/bin/attractor-bench [--benchmark_filter=REGEX]
// Figures and the machine they came from are recorded in README.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "common/attractors.h"
#include "common/episode.h"
#include "common/integrator.h"
#include "common/labeler.h"
#include "common/rng.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

const char* kMethods[] = {"dp5", "fehlberg8", "cvode-adams"};

std::shared_ptr<testing::FunctionClassifier> NeverTarget() {
  return std::make_shared<testing::FunctionClassifier>(
      testing::TwoNamedAttractors(), [](std::span<const double>) { return 0; }, 3);
}

// The action of env i at step k: varied, often at the bound.
double Action(int i, long k) { return 5.0 * std::sin(0.37 * k + i); }

// Final observations of one full episode (Phase 1, then 80 control steps) of
// n environments with seeds 0..n-1.
std::vector<double> Episode(const IntegratorOptions& opts, int n) {
  EnvBatch envs(MakeSystem("duffing"), NeverTarget(), EpisodeConfig{}, n, opts);
  std::vector<uint64_t> seeds(n);
  for (int i = 0; i < n; ++i) seeds[i] = i;
  envs.Reset(seeds);
  std::vector<double> a(n);
  for (long k = 0; !envs.done(0); ++k) {
    for (int i = 0; i < n; ++i) a[i] = Action(i, k);
    envs.Step(a);
  }
  auto o = envs.observations();
  return {o.begin(), o.end()};
}

// Max state error of an episode against an rtol = atol = 1e-12 reference.
double EpisodeError(const IntegratorOptions& opts, int n) {
  IntegratorOptions ref;
  ref.rtol = ref.atol = 1e-12;
  const auto a = Episode(opts, n), b = Episode(ref, n);
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i)
    if (i % 3 != 2) m = std::max(m, std::abs(a[i] - b[i]));  // x and v, not phase
  return m;
}

// Control steps per second of the episode environment on one core: n
// environments in one batch, Phase 1 then 80 Phase 2 steps with a varying
// action. The reward classifier is a constant fake (never the target, so every
// episode runs all its steps): this measures integration and episode logic;
// classifiers have benchmarks of their own.
void RunEnvSteps(benchmark::State& state, int n, const IntegratorOptions& opts) {
  EnvBatch envs(MakeSystem("duffing"), NeverTarget(), EpisodeConfig{}, n, opts);
  std::vector<uint64_t> seeds(n);
  uint64_t episode = 0;
  auto reset = [&] {
    for (int i = 0; i < n; ++i) seeds[i] = 1000003 * episode + i;
    ++episode;
    envs.Reset(seeds);
  };
  reset();
  std::vector<double> a(n);
  long k = 0, steps = 0;
  const auto s0 = envs.integrator().stats();
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) a[i] = Action(i, k);
    envs.Step(a);
    steps += n;
    ++k;
    if (envs.done(0)) {
      state.PauseTiming();
      reset();
      state.ResumeTiming();
    }
  }
  const auto s1 = envs.integrator().stats();
  state.SetItemsProcessed(steps);
  state.counters["rhs_evals_per_call"] =
      static_cast<double>(s1.rhs_evals - s0.rhs_evals) / std::max<long>(1, s1.calls - s0.calls);
  state.counters["max_err_episode"] = EpisodeError(opts, std::min(n, 200));
  char label[64];
  std::snprintf(label, sizeof label, "%s rtol=%g atol=%g", opts.method.c_str(), opts.rtol,
                opts.atol);
  state.SetLabel(label);
}

// The default options. Arg: batch size.
void BM_EnvStep(benchmark::State& state) { RunEnvSteps(state, state.range(0), {}); }
BENCHMARK(BM_EnvStep)->Arg(1)->Arg(1000)->Unit(benchmark::kMicrosecond);

// The measurement behind the default method and tolerance, batch 1000.
// Args: method index (dp5, fehlberg8, cvode-adams), tolerance in
// units of 1e-9.
void BM_EnvStepMethod(benchmark::State& state) {
  IntegratorOptions opts;
  opts.method = kMethods[state.range(0)];
  opts.rtol = opts.atol = 1e-9 * static_cast<double>(state.range(1));
  RunEnvSteps(state, 1000, opts);
}
BENCHMARK(BM_EnvStepMethod)
    ->ArgsProduct({{0, 1, 2}, {10, 20, 50, 100}})
    ->Unit(benchmark::kMicrosecond);

// Ground-truth labeling: mean wall time per state over uniform random states
// of the paper's domain, with the default labeler (batched). Attractors are
// discovered once, outside the timing.
void BM_GroundTruthLabel(benchmark::State& state) {
  auto sys = MakeSystem("duffing");
  GroundTruthLabeler labeler(sys, DiscoverAttractors(sys));
  const int n = 2000;
  Rng rng(11);
  std::vector<double> obs(3 * n);
  std::vector<Label> out(n);
  for (auto& v : obs) v = 0.0;
  double simulated = 0.0;
  long states = 0;
  for (auto _ : state) {
    state.PauseTiming();
    for (int i = 0; i < n; ++i) {
      obs[3 * i] = rng.Uniform(-10, 10);
      obs[3 * i + 1] = rng.Uniform(-15, 15);
      obs[3 * i + 2] = rng.Uniform(0, 2 * M_PI);
    }
    state.ResumeTiming();
    labeler.Label(obs, out);
    for (const auto& l : out) simulated += l.time;
    states += n;
  }
  state.SetItemsProcessed(states);
  // Printed in seconds with an SI prefix (e.g. 190us).
  state.counters["time_per_state"] = benchmark::Counter(
      static_cast<double>(states), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["mean_sim_time"] = simulated / static_cast<double>(states);
}
BENCHMARK(BM_GroundTruthLabel)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace attractor

BENCHMARK_MAIN();
