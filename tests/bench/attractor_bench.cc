// attractor-bench: throughput figures of the simulation core (Google Benchmark).
// Run: build/bin/attractor-bench [--benchmark_filter=REGEX]
// Figures and the machine they came from are recorded in README.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "common/attractors.h"
#include "common/basins/fast_classifier.h"
#include "common/basins/reward_basins.h"
#include "common/episode.h"
#include "common/integrator.h"
#include "common/labeler.h"
#include "common/randomization.h"
#include "common/rng.h"
#include "common/rollout/vector_env.h"
#include "common/system_file.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

const char* kMethods[] = {"dp5", "fehlberg8", "cvode-adams", "dp5-per-state", "dop853-per-state"};

std::shared_ptr<testing::FunctionClassifier> NeverTarget() {
  return std::make_shared<testing::FunctionClassifier>(
      testing::TwoNamedAttractors(), [](std::span<const double>) { return 0; }, 3);
}

// The action of env i at step k: varied, often at the bound.
double Action(int i, long k) { return 5.0 * std::sin(0.37 * k + i); }

// The built-in Duffing written as a system file (deploy/systems/duffing.toml).
SystemPtr FileDuffing() {
  static const SystemPtr sys =
      MakeSystem(std::string(ATTRACTOR_SOURCE_DIR) + "/deploy/systems/duffing.toml");
  return sys;
}

// Final observations of one full episode (Phase 1, then 80 control steps) of
// n environments with seeds 0..n-1.
std::vector<double> Episode(const IntegratorOptions& opts, int n,
                            SystemPtr sys = MakeSystem("duffing")) {
  EnvBatch envs(sys, NeverTarget(), EpisodeConfig{}, n, opts);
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
double EpisodeError(const IntegratorOptions& opts, int n, SystemPtr sys) {
  IntegratorOptions ref;
  ref.method = "dp5";  // SUNDIALS: the reference
  ref.rtol = ref.atol = 1e-12;
  const auto a = Episode(opts, n, sys), b = Episode(ref, n, sys);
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
void RunEnvSteps(benchmark::State& state, int n, const IntegratorOptions& opts,
                 SystemPtr sys = MakeSystem("duffing")) {
  EnvBatch envs(sys, NeverTarget(), EpisodeConfig{}, n, opts);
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
  state.counters["max_err_episode"] = EpisodeError(opts, std::min(n, 200), sys);
  char label[64];
  std::snprintf(label, sizeof label, "%s rtol=%g atol=%g", opts.method.c_str(), opts.rtol,
                opts.atol);
  state.SetLabel(label);
}

// The default options. Arg: batch size.
void BM_EnvStep(benchmark::State& state) { RunEnvSteps(state, state.range(0), {}); }
BENCHMARK(BM_EnvStep)->Arg(1)->Arg(1000)->Unit(benchmark::kMicrosecond);

// The Duffing basin model of the benchmarks that use the real classifier
// (ATTRACTOR_BENCH_BASINS, else the cached default); false, and the
// benchmark skipped with the reason, when it cannot be loaded.
bool LoadBenchBasins(benchmark::State& state, RewardBasins* basins) {
  const char* path = std::getenv("ATTRACTOR_BENCH_BASINS");
  try {
    *basins = LoadRewardBasins(SystemConfig{}, path ? path : "");
    return true;
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return false;
  }
}

// The vector environment of the Python module (common/rollout/vector_env.h)
// as the Python benchmark drives it (tests/bench/python_vector_env.py): n
// environments, SA -> LA under F = 4 with the real reward classifier of the
// Duffing basin model (ATTRACTOR_BENCH_BASINS, else the cached default),
// next-step autoreset (resets inside the timed steps), actions Action(i, k).
void BM_VectorEnvStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  RewardBasins basins;
  if (!LoadBenchBasins(state, &basins)) return;
  EpisodeConfig ep;
  ep.from = basins.classifier->attractors().Find("SA");
  ep.to = basins.classifier->attractors().Find("LA");
  VectorEnv env(MakeSystem("duffing"), basins.classifier, ep, n, 1);
  env.Reset();
  std::vector<double> a(n);
  long k = 0;
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) a[i] = Action(i, k);
    env.Step(a);
    ++k;
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.SetLabel(basins.path);
}
BENCHMARK(BM_VectorEnvStep)->Arg(1024)->Unit(benchmark::kMillisecond)->MinTime(3.0);

// Domain randomization's cost (README "Domain randomization"): whole SA ->
// LA episodes of 30 environments under F = 4 (a constant push of 4, the
// CEM batch size) with the basin model's reward (arg 0) against episodes
// that each draw delta, alpha, beta, gamma within +-7% and run on the drawn
// system with its ground truth (arg 1: the draw, the continuation of the
// attractors, s0 sampling and every step's label by the drawn system's
// labeler). Items: control steps.
void BM_RandomizedEpisodes(benchmark::State& state) {
  RewardBasins basins;
  if (!LoadBenchBasins(state, &basins)) return;
  const SystemPtr system = MakeSystem("duffing");
  EpisodeConfig ep;
  ep.from = basins.classifier->attractors().Find("SA");
  ep.to = basins.classifier->attractors().Find("LA");
  if (state.range(0) == 1) {
    for (const char* name : {"delta", "alpha", "beta", "gamma"})
      ep.randomization.ranges.push_back(
          ParseParamRange(std::string(name) + "=*0.93:1.07", *system));
    ep.randomization.labeler = basins.labeler;
  }
  const int n = 30;
  EnvBatch envs(system, basins.classifier, ep, n);
  std::vector<uint64_t> seeds(n);
  const std::vector<double> push(n, 4.0);
  uint64_t next = 1;
  long steps = 0;
  for (auto _ : state) {
    for (auto& s : seeds) s = next++;
    envs.Reset(seeds);
    for (bool any = true; any;) {
      envs.Step(push);
      any = false;
      for (int i = 0; i < n; ++i) any = any || !envs.done(i);
    }
    for (int i = 0; i < n; ++i) steps += envs.steps(i);
  }
  state.SetItemsProcessed(steps);
  state.counters["episodes_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RandomizedEpisodes)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(3.0);

// The same with the built-in Duffing as a system file (the batched expression
// bytecode, common/expression.h). Counter max_diff_builtin: the largest state
// difference after a whole episode (200 envs at most) against the built-in;
// the summary after the table prints the speed ratio file/built-in.
void BM_EnvStepFile(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  RunEnvSteps(state, n, {}, FileDuffing());
  const auto a = Episode({}, std::min(n, 200), FileDuffing()), b = Episode({}, std::min(n, 200));
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  state.counters["max_diff_builtin"] = m;
}
BENCHMARK(BM_EnvStepFile)->Arg(1)->Arg(1000)->Unit(benchmark::kMicrosecond);

// The right-hand side alone: time per state of one batched Rhs call over n
// random states. Args: 0 built-in Duffing, 1 the same as a system file; n.
void BM_Rhs(benchmark::State& state) {
  const SystemPtr sys = state.range(0) ? FileDuffing() : MakeSystem("duffing");
  const int n = static_cast<int>(state.range(1));
  Rng rng(3);
  std::vector<double> x(2 * n), u(n), c(n), s(n), scale(n, 1.0), f(2 * n);
  for (int i = 0; i < n; ++i) {
    x[2 * i] = rng.Uniform(-10, 10);
    x[2 * i + 1] = rng.Uniform(-15, 15);
    u[i] = rng.Uniform(-4, 4);
    const double phi = rng.Uniform(0, 2 * M_PI);
    c[i] = std::cos(phi);
    s[i] = std::sin(phi);
  }
  for (auto _ : state) {
    sys->Rhs(n, x.data(), u.data(), c.data(), s.data(), scale.data(), f.data());
    benchmark::DoNotOptimize(f.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.SetLabel(state.range(0) ? "file" : "built-in");
}
BENCHMARK(BM_Rhs)->ArgsProduct({{0, 1}, {1, 64, 1000}});

// The engine not chosen, for comparison: the file's equations evaluated per
// state by walking the expression tree (Expression::Evaluate, no folding).
// Arg: n.
void BM_RhsTreeWalk(benchmark::State& state) {
  const auto& sys = dynamic_cast<const FileSystem&>(*FileDuffing());
  ExprSymbols sym{sys.Variables(), {}, true};
  std::vector<double> params;
  for (const auto& p : sys.Params()) {
    sym.parameters.push_back(p.name);
    params.push_back(p.value);
  }
  const Expression e0 = Expression::Parse(sys.Equation(0), sym);
  const Expression e1 = Expression::Parse(sys.Equation(1), sym);
  const int n = static_cast<int>(state.range(0));
  Rng rng(3);
  std::vector<double> x(2 * n), u(n), phi(n), f(2 * n);
  for (int i = 0; i < n; ++i) {
    x[2 * i] = rng.Uniform(-10, 10);
    x[2 * i + 1] = rng.Uniform(-15, 15);
    u[i] = rng.Uniform(-4, 4);
    phi[i] = rng.Uniform(0, 2 * M_PI);
  }
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) {
      const std::span<const double> xi(&x[2 * i], 2);
      f[2 * i] = e0.Evaluate(xi, u[i], phi[i], params);
      f[2 * i + 1] = e1.Evaluate(xi, u[i], phi[i], params);
    }
    benchmark::DoNotOptimize(f.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_RhsTreeWalk)->Arg(1000);

// The measurement behind the default method and tolerance, batch 1000.
// Args: method index (dp5, fehlberg8, cvode-adams, dp5-per-state,
// dop853-per-state), tolerance in
// units of 1e-9.
void BM_EnvStepMethod(benchmark::State& state) {
  IntegratorOptions opts;
  opts.method = kMethods[state.range(0)];
  opts.rtol = opts.atol = 1e-9 * static_cast<double>(state.range(1));
  RunEnvSteps(state, 1000, opts);
}
BENCHMARK(BM_EnvStepMethod)
    ->ArgsProduct({{0, 1, 2, 3, 4}, {1, 2, 5, 10, 20, 50, 100}})
    ->Unit(benchmark::kMicrosecond);

// The measurement behind the default first step of dp5-per-state, batch
// 1000, default tolerance. Arg: initial_step in units of 1e-3 (0: estimated).
void BM_EnvStepInitialStep(benchmark::State& state) {
  IntegratorOptions opts;
  opts.initial_step = 1e-3 * static_cast<double>(state.range(0));
  RunEnvSteps(state, 1000, opts);
}
BENCHMARK(BM_EnvStepInitialStep)
    ->Arg(0)
    ->Arg(10)
    ->Arg(25)
    ->Arg(50)
    ->Arg(100)
    ->Arg(250)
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

// Fast basin classifier: time per single-observation query over uniform
// random states of the paper's domain, on a 20^3 grid whose labels are
// synthesized (a spiral-like two-basin pattern; the query cost does not
// depend on the label values). The 50^3 grid costs the same per query, up
// to cache effects (its smoothed field is 1 MB).
void BM_FastClassify(benchmark::State& state) {
  auto sys = MakeSystem("duffing");
  const GridSpec grid = MakeGrid(*sys, static_cast<int>(state.range(0)));
  std::vector<int8_t> labels(GridPoints(grid));
  double p[3];
  for (uint64_t i = 0; i < labels.size(); ++i) {
    GridPoint(grid, i, p);
    labels[i] = std::sin(0.3 * std::hypot(p[0], p[1]) + std::atan2(p[1], p[0]) + p[2]) > 0;
  }
  AttractorSet set;
  set.attractors.push_back({"SA", 1, {{-1.06, 0.23}}, {1.07, 1.49}, 1});
  set.attractors.push_back({"LA", 1, {{3.18, 6.90}}, {6.0, 7.65}, 1});
  FastClassifier classifier(grid, labels, set);
  const int n = 4096;
  Rng rng(5);
  std::vector<double> obs(3 * n);
  for (int i = 0; i < n; ++i) {
    obs[3 * i] = rng.Uniform(-10, 10);
    obs[3 * i + 1] = rng.Uniform(-15, 15);
    obs[3 * i + 2] = rng.Uniform(0, 2 * M_PI);
  }
  int label = 0;
  long queries = 0;
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) {
      classifier.Classify(std::span<const double>(obs).subspan(3 * i, 3),
                          std::span<int>(&label, 1));
      benchmark::DoNotOptimize(label);
    }
    queries += n;
  }
  state.SetItemsProcessed(queries);
  // Printed in seconds with an SI prefix (e.g. 60n).
  state.counters["time_per_query"] = benchmark::Counter(
      static_cast<double>(queries), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FastClassify)->Arg(20)->Arg(50);

}  // namespace
}  // namespace attractor

// ---- Learner networks (learner/). Self-contained block: its own includes and
// namespace. Each benchmark runs for float and double (common/policy/scalar.h picks
// float from these figures). Eigen runs single-threaded.
#include "common/policy/mlp.h"
#include "common/policy/mlp_policy.h"
#include "common/rollout/rollout.h"
#include "learner/cem.h"
#include "learner/cem_fit.h"
#include "learner/checkpoint.h"

#include <unistd.h>
#include "learner/ddpg.h"
#include "learner/ddpg_update.h"
#include "learner/replay_buffer.h"

namespace attractor::learner {
namespace {

// n random states of the paper's domain, one column each.
template <typename T>
Matrix<T> BenchStates(int n, Rng& rng) {
  Matrix<T> s(3, n);
  for (int j = 0; j < n; ++j)
    s.col(j) << T(rng.Uniform(-10, 10)), T(rng.Uniform(-15, 15)), T(rng.Uniform(0, 2 * M_PI));
  return s;
}

// DDPG updates per second: the paper's networks (actor 3-128-128-1, critic
// 3-128-[128+1]-128-1), minibatch 64, cycling over 16 prepared minibatches.
template <typename T>
void BM_DdpgUpdate(benchmark::State& state) {
  const DdpgOptions options;
  BasicDdpg<T> ddpg(options);
  Rng rng(1);
  std::vector<BasicTransitionBatch<T>> batches(16);
  for (auto& b : batches) {
    b.s = BenchStates<T>(options.minibatch, rng);
    b.s2 = BenchStates<T>(options.minibatch, rng);
    b.a = Matrix<T>::NullaryExpr(1, options.minibatch, [&] { return T(rng.Uniform(-1, 1)); });
    b.r = -b.a.cwiseAbs();
    b.done = Matrix<T>::Zero(1, options.minibatch);
  }
  size_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(ddpg.Update(batches[k++ % batches.size()]));
  state.SetItemsProcessed(state.iterations());
  if (ddpg.refused() != 0) state.SkipWithError("refused updates");
}
BENCHMARK_TEMPLATE(BM_DdpgUpdate, float)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_DdpgUpdate, double)->Unit(benchmark::kMicrosecond);

// One CEM fit of an episode's elite set: 30 trajectories x 80 steps x 0.8 =
// 1,920 (s, a/F) pairs, 3-64-64-1 policy, default options (10 passes,
// minibatch 128). items_per_second = fits per second.
template <typename T>
void BM_CemFit(benchmark::State& state) {
  const int n = 30 * 80 * 8 / 10;
  Rng rng(2);
  const Matrix<T> s = BenchStates<T>(n, rng);
  const Matrix<T> a = (s.row(0) / T(10)).array().tanh();
  BasicMlp<T> policy(CemPolicySizes(), Activation::kTanh);
  policy.Init(3);
  BasicAdam<T> adam(policy.num_params(), {});
  for (auto _ : state)
    benchmark::DoNotOptimize(FitCemPolicy(s, a, CemFitOptions{}, &policy, &adam, &rng));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_TEMPLATE(BM_CemFit, float)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_CemFit, double)->Unit(benchmark::kMillisecond);

// Batched DDPG actor (3-128-128-1, tanh) forward: states per second. Arg:
// batch size.
template <typename T>
void BM_ActorInference(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  BasicMlp<T> actor({3, 128, 128, 1}, Activation::kTanh);
  actor.Init(4);
  Rng rng(5);
  const Matrix<T> s = BenchStates<T>(n, rng);
  for (auto _ : state) benchmark::DoNotOptimize(actor.Forward(s).data());
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK_TEMPLATE(BM_ActorInference, float)->Arg(1)->Arg(64)->Arg(1024)->Arg(4096);
BENCHMARK_TEMPLATE(BM_ActorInference, double)->Arg(1)->Arg(64)->Arg(1024)->Arg(4096);

// Memory of the replay buffer at the paper's capacity (README "Memory"):
// VmRSS (/proc/self/status) before the buffer exists, after construction and
// after 10^6 transitions were added (every row written), in MB. The buffer is
// preallocated, so construction already shows its resident size; the fill
// shows whether anything grows beyond it. Items: transitions added per second.
double VmRssMb() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return -1.0;
  char line[256];
  double kb = -1.0;
  while (std::fgets(line, sizeof line, f))
    if (std::sscanf(line, "VmRSS: %lf kB", &kb) == 1) break;
  std::fclose(f);
  return kb / 1024.0;
}

void BM_ReplayBufferFill(benchmark::State& state) {
  const int64_t capacity = 1000000;
  double before = 0, built = 0, filled = 0, row_bytes = 0;
  for (auto _ : state) {
    state.PauseTiming();
    before = VmRssMb();
    {
      ReplayBuffer buffer(3, capacity);
      built = VmRssMb();
      state.ResumeTiming();
      Scalar s[3] = {0.1f, -0.2f, 0.3f}, s2[3] = {0.2f, -0.1f, 0.4f};
      for (int64_t i = 0; i < capacity; ++i) {
        s[0] = static_cast<Scalar>(i % 1000) * 1e-3f;
        buffer.Add(s, 0.5f, -1.0f, s2, (i & 63) == 0);
      }
      benchmark::DoNotOptimize(buffer.size());
      state.PauseTiming();
      filled = VmRssMb();
      if (buffer.size() != capacity) state.SkipWithError("buffer not full");
      row_bytes = static_cast<double>(buffer.row_size() * sizeof(Scalar));
    }
    state.ResumeTiming();
  }
  state.SetItemsProcessed(state.iterations() * capacity);
  state.counters["rss_before_MB"] = before;
  state.counters["rss_built_MB"] = built;
  state.counters["rss_full_MB"] = filled;
  state.counters["row_bytes"] = row_bytes;
}
BENCHMARK(BM_ReplayBufferFill)->Unit(benchmark::kMillisecond)->Iterations(1);

// A DDPG checkpoint (learner/checkpoint.h) with n transitions in the replay
// buffer: MakeCheckpoint and SaveCheckpoint (serialize, content hash, atomic
// write with fsync) into $TMPDIR (else /tmp), what the learner does every
// --checkpoint-every episodes. Counter MB: the file's size.
void BM_CheckpointSave(benchmark::State& state) {
  const int64_t n = state.range(0);
  DdpgLearnerOptions o;
  o.replay_capacity = n;
  const SystemPtr system = MakeSystem("duffing");
  DdpgLearner learner(o, ObservationScaler(system->DefaultDomain()));
  Scalar s[3] = {0.1f, -0.2f, 0.3f}, s2[3] = {0.2f, -0.1f, 0.4f};
  for (int64_t i = 0; i < n; ++i) {
    s[0] = static_cast<Scalar>(i % 1000) * 1e-3f;
    learner.replay().Add(s, 0.5f, -1.0f, s2, i % 40 == 39);
  }
  const char* dir = std::getenv("TMPDIR");
  const std::string path = std::string(dir && *dir ? dir : "/tmp") +
                           "/attractor-bench-checkpoint-" + std::to_string(::getpid()) + ".pb";
  const pb::SystemSpec spec = ToProto(*system, system->DefaultDomain());
  for (auto _ : state) SaveCheckpoint(path, MakeCheckpoint(learner, spec, RunPosition{}));
  std::FILE* f = std::fopen(path.c_str(), "rb");
  double mb = 0.0;
  if (f) {
    std::fseek(f, 0, SEEK_END);
    mb = static_cast<double>(std::ftell(f)) / 1e6;
    std::fclose(f);
  }
  std::remove(path.c_str());
  state.counters["MB"] = mb;
}
BENCHMARK(BM_CheckpointSave)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);

// ---- End-to-end rollouts (issue #18, item 1): what an actor does. n
// environments in one RolloutWorker (common/rollout/rollout.h), SA -> LA
// under F = 4, with the reward classifier of a real basin model that must be
// a `fast` one (ATTRACTOR_BENCH_BASINS, else the cached default; skipped with
// the reason when it cannot be loaded or is not `fast`), the real policy of
// either algorithm with weights from a fixed seed (the networks a run starts
// from: DdpgLearner's actor 3-128-128-1, CemLearner's 3-64-64-1, both seed 1),
// the default OU exploration noise and the default integrator. Timed: whole
// episodes as the actor runs them, s0 sampling and Phase 1 included, with
// trajectory recording: CEM one RunEpisodes (every env one episode) per
// iteration, DDPG one continuous-mode Step (an env whose episode ended starts
// its next one inside it) per iteration. Items: control steps (per core: one
// thread). An untrained policy seldom reaches LA, so most episodes run all
// their 80 steps.
//
// Counter max_err_episode: the integrator's error, the worst |x - x_ref| or
// |v - v_ref| over every observation of the trajectories (each step's s and
// the final one) of ceil(200 / n) rounds of RunEpisodes (at least 200
// episodes: err_episodes; RunEpisodes for DDPG too) with the same batch size,
// seeds, policy and noise, against the same episodes (seeds, s0, Phase 1 and
// the recorded applied actions replayed) integrated at rtol = atol = 1e-12.
// diverged_episodes: replayed episodes whose length or outcome differ (their
// prefix still counts). max_err_closed_loop: the same against a 1e-12 worker
// whose policy acts on its own states; it adds the policy's sensitivity (a
// float network) to the integrator's error. The target is
// >= 1,000,000 control steps/s per core at max_err_episode < 1e-6; printed,
// not asserted.
std::unique_ptr<MlpPolicy> RolloutPolicy(const std::string& algo, const ObservationScaler& scaler) {
  if (algo == "ddpg") {
    DdpgLearnerOptions o;
    o.seed = 1;
    o.ddpg.seed = 1;
    o.replay_capacity = o.min_replay;  // the buffer is not used here
    const DdpgLearner learner(o, scaler);
    return std::make_unique<MlpPolicy>(learner.policy(), scaler);
  }
  CemOptions o;
  o.seed = 1;
  const CemLearner learner(o, scaler);
  return std::make_unique<MlpPolicy>(learner.policy(), scaler);
}

struct RolloutError {
  double replay = 0.0, closed_loop = 0.0;
  long diverged = 0, episodes = 0;
};

// The largest |a_j - b_j| over the state variables (not the phase).
double StateDiff(const google::protobuf::RepeatedField<double>& a, std::span<const double> b,
                 int dim) {
  double m = 0.0;
  for (int j = 0; j < dim; ++j) m = std::max(m, std::abs(a[j] - b[j]));
  return m;
}

// Replays the applied actions of the trajectories t (one per env, a batch as
// recorded) in a batch of the same size integrated with the options ref, from
// the same seeds (s0 and Phase 1); returns the worst state difference over
// every observation and counts the episodes whose length or outcome differ.
double ReplayError(const SystemPtr& system, std::shared_ptr<BasinClassifier> basins,
                   const EpisodeConfig& ep, const IntegratorOptions& ref,
                   const std::vector<pb::Trajectory>& t, long* diverged) {
  const int n = static_cast<int>(t.size()), dim = system->Dim();
  EnvBatch envs(system, basins, ep, n, ref);
  std::vector<uint64_t> seeds(n);
  for (int i = 0; i < n; ++i) seeds[i] = t[i].seed();
  envs.Reset(seeds);
  std::vector<double> a(n, 0.0);
  double m = 0.0;
  for (int k = 0;; ++k) {
    bool any = false;
    for (int i = 0; i < n; ++i) {
      if (envs.done(i) || k >= t[i].steps_size()) continue;
      m = std::max(m, StateDiff(t[i].steps(k).observation(), envs.obs(i), dim));
      a[i] = t[i].steps(k).action();
      any = true;
    }
    if (!any) break;
    envs.Step(a);
  }
  for (int i = 0; i < n; ++i) {
    if (envs.steps(i) != t[i].steps_size() || envs.reached(i) != t[i].reached_target())
      ++*diverged;
    else
      m = std::max(m, StateDiff(t[i].final_observation(), envs.obs(i), dim));
  }
  return m;
}

// ceil(200 / n) rounds of RunEpisodes (at least 200 episodes): the replay
// error of each round, and its closed-loop error against a worker with the
// same seeds whose policy acts on the reference's own states.
RolloutError MeasureRolloutError(const SystemPtr& system, std::shared_ptr<BasinClassifier> basins,
                                 const EpisodeConfig& ep, const RolloutConfig& rc,
                                 const Policy& policy) {
  IntegratorOptions tight;
  tight.method = "dp5";  // SUNDIALS: the reference
  tight.rtol = tight.atol = 1e-12;
  RolloutWorker run(system, basins, ep, rc), closed(system, basins, ep, rc, tight);
  const int dim = system->Dim();
  RolloutError e;
  for (int round = 0; round < (200 + rc.envs - 1) / rc.envs; ++round) {
    const auto a = run.RunEpisodes(policy, 0), b = closed.RunEpisodes(policy, 0);
    e.episodes += static_cast<long>(a.size());
    e.replay = std::max(e.replay, ReplayError(system, basins, ep, tight, a, &e.diverged));
    for (size_t i = 0; i < a.size(); ++i) {
      const int k = std::min(a[i].steps_size(), b[i].steps_size());
      for (int j = 0; j < k; ++j) {
        const auto& o = b[i].steps(j).observation();
        e.closed_loop = std::max(e.closed_loop, StateDiff(a[i].steps(j).observation(),
                                                          {o.data(), size_t(o.size())}, dim));
      }
      if (k == a[i].steps_size() && k == b[i].steps_size()) {
        const auto& o = b[i].final_observation();
        e.closed_loop = std::max(
            e.closed_loop, StateDiff(a[i].final_observation(), {o.data(), size_t(o.size())}, dim));
      }
    }
  }
  return e;
}

void BM_Rollout(benchmark::State& state, std::string algo) {
  const int n = static_cast<int>(state.range(0));
  RewardBasins basins;
  if (!LoadBenchBasins(state, &basins)) return;
  if (!std::dynamic_pointer_cast<FastClassifier>(basins.classifier)) {
    state.SkipWithError(("not a `fast` basin model: " + basins.path).c_str());
    return;
  }
  const SystemPtr system = MakeSystem("duffing");
  EpisodeConfig ep;
  ep.from = basins.classifier->attractors().Find("SA");
  ep.to = basins.classifier->attractors().Find("LA");
  RolloutConfig rc;
  rc.envs = n;
  rc.seed = 1;
  const ObservationScaler scaler(system->DefaultDomain());
  const auto policy = RolloutPolicy(algo, scaler);
  RolloutWorker worker(system, basins.classifier, ep, rc);
  long episodes = 0;
  for (auto _ : state) {
    if (algo == "cem") {
      auto done = worker.RunEpisodes(*policy, 0);
      benchmark::DoNotOptimize(done.data());
      episodes += n;
      worker.Recycle(std::move(done));
    } else {
      auto done = worker.Step(*policy, 0, nullptr);
      episodes += static_cast<long>(done.size());
      worker.Recycle(std::move(done));  // as the actor does once it has published them
    }
  }
  state.SetItemsProcessed(worker.env_steps());
  state.counters["episodes_per_s"] =
      benchmark::Counter(static_cast<double>(episodes), benchmark::Counter::kIsRate);
  const RolloutError e = MeasureRolloutError(system, basins.classifier, ep, rc, *policy);
  state.counters["max_err_episode"] = e.replay;
  state.counters["max_err_closed_loop"] = e.closed_loop;
  state.counters["err_episodes"] = static_cast<double>(e.episodes);
  state.counters["diverged_episodes"] = static_cast<double>(e.diverged);
  state.SetLabel(basins.path);
}
BENCHMARK_CAPTURE(BM_Rollout, ddpg, std::string("ddpg"))
    ->Arg(1)
    ->Arg(30)
    ->Arg(1024)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Rollout, cem, std::string("cem"))
    ->Arg(1)
    ->Arg(30)
    ->Arg(1024)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace attractor::learner
// ---- end of learner block.

// ---- DDS (common/dds/). Self-contained block: its own includes and
// namespace. Loopback-only default participants on a domain derived from the
// process id.
#include <unistd.h>

#include <algorithm>
#include <chrono>

#include "common/dds/topics.h"

namespace attractor::dds {
namespace {

// Policy broadcast latency: Publish of a DDPG actor policy (3-128-128-1,
// 17,153 float32, ~69 KB body) until a reader in another participant of the
// same process pops it (validated and parsed). Counters p50_us / p99_us.
void BM_PolicyBroadcastLatency(benchmark::State& state) {
  ParticipantOptions o;
  o.domain_id = static_cast<std::uint32_t>(getpid() % 200 + 10);
  o.run_id = "bench." + std::to_string(getpid());
  o.name = "bench-learner";
  auto wp = MakeParticipant(o);
  o.name = "bench-actor";
  auto rp = MakeParticipant(o);
  EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_POLICY);
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_POLICY);
  if (!writer.WaitForReaders(1, std::chrono::seconds(10)) ||
      !reader.WaitForWriters(1, std::chrono::seconds(10))) {
    state.SkipWithError("DDS endpoints did not match");
    return;
  }
  pb::PolicySnapshot policy;
  policy.set_algorithm("ddpg");
  for (int s : {3, 128, 128, 1}) policy.mutable_actor()->add_layer_sizes(s);
  for (int i = 0; i < 3 * 128 + 128 + 128 * 128 + 128 + 128 + 1; ++i)
    policy.mutable_actor()->add_values(0.001f * static_cast<float>(i % 997));
  std::vector<double> us;
  std::uint64_t version = 0;
  for (auto _ : state) {
    policy.set_version(++version);
    const auto t0 = std::chrono::steady_clock::now();
    if (!writer.Publish(version, policy)) {
      state.SkipWithError("publish failed");
      return;
    }
    auto got = reader.WaitPop(std::chrono::seconds(5));
    const auto t1 = std::chrono::steady_clock::now();
    if (!got || got->As<pb::PolicySnapshot>().version() != version) {
      state.SkipWithError("policy not received");
      return;
    }
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  std::sort(us.begin(), us.end());
  auto pct = [&](double q) { return us[static_cast<std::size_t>(q * (us.size() - 1))]; };
  state.counters["p50_us"] = pct(0.50);
  state.counters["p99_us"] = pct(0.99);
  state.counters["body_bytes"] = static_cast<double>(policy.ByteSizeLong());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PolicyBroadcastLatency)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace attractor::dds
// ---- end of DDS block.

// ---- main: the default console table, then the file/built-in summary (for a
// fair ratio on a busy machine: --benchmark_repetitions=5
// --benchmark_enable_random_interleaving=true; the medians are compared).
#include <unistd.h>

#include <Eigen/Core>
#include <fstream>
#include <map>
#include <set>
#include <string>

namespace {

// The console reporter that also keeps each run's items/s and counters.
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  using benchmark::ConsoleReporter::ConsoleReporter;
  // With --benchmark_repetitions, the median aggregate is kept.
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const std::string name = r.run_name.str();
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name == "median") {
        counters_[name] = r.counters;
        medians_.insert(name);
      } else if (r.run_type == Run::RT_Iteration && !medians_.count(name)) {
        counters_[name] = r.counters;
      }
    }
    benchmark::ConsoleReporter::ReportRuns(runs);
  }
  // "file/built-in control steps/s" for each batch size both ran with.
  void PrintFileSummary() const {
    for (const auto& [name, c] : counters_) {
      if (name.rfind("BM_EnvStepFile/", 0) != 0) continue;
      const std::string arg = name.substr(std::string("BM_EnvStepFile/").size());
      const auto builtin = counters_.find("BM_EnvStep/" + arg);
      if (builtin == counters_.end()) continue;
      const double f = c.at("items_per_second"), b = builtin->second.at("items_per_second");
      const double diff = c.at("max_diff_builtin");
      std::printf(
          "file/built-in, %s env(s): %.0f / %.0f control steps/s = %.3f (target >= 0.667); "
          "episode state difference %.3g (target <= 1e-9)\n",
          arg.c_str(), f, b, f / b, diff);
    }
  }

 private:
  std::map<std::string, benchmark::UserCounters> counters_;
  std::set<std::string> medians_;
};

// The instruction set in every run's context: the -march value this binary
// was built with (ATTRACTOR_ARCH; every target shares it), the vector
// extensions the compiler could use (its predefined macros), what Eigen
// vectorizes with, and the CPU it runs on (/proc/cpuinfo).
void AddIsaContext() {
  benchmark::AddCustomContext("march", ATTRACTOR_ARCH[0] ? ATTRACTOR_ARCH : "(compiler default)");
  static const char* const kCompiled[] = {
#ifdef __SSE4_2__
      "sse4.2",
#endif
#ifdef __AVX__
      "avx",
#endif
#ifdef __AVX2__
      "avx2",
#endif
#ifdef __FMA__
      "fma",
#endif
#ifdef __AVX512F__
      "avx512f",
#endif
#ifdef __AVX512BW__
      "avx512bw",
#endif
#ifdef __AVX512DQ__
      "avx512dq",
#endif
#ifdef __AVX512VL__
      "avx512vl",
#endif
#ifdef __AVX512VNNI__
      "avx512vnni",
#endif
#ifdef __AVX512BF16__
      "avx512bf16",
#endif
      nullptr};
  std::string isa;
  for (const char* const* f = kCompiled; *f; ++f) isa += (isa.empty() ? "" : " ") + std::string(*f);
  benchmark::AddCustomContext("compiled_isa", isa.empty() ? "(none of the listed)" : isa);
  benchmark::AddCustomContext("eigen_simd", Eigen::SimdInstructionSetsInUse());
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string model = "(unknown)", avx512 = "no", line;
  bool have_model = false;
  while (std::getline(cpuinfo, line)) {
    if (!have_model && line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      have_model = true;
    } else if (line.rfind("flags", 0) == 0) {
      if ((line + " ").find(" avx512f ") != std::string::npos) avx512 = "yes";
      break;
    }
  }
  benchmark::AddCustomContext("cpu_model", model);
  benchmark::AddCustomContext("cpu_has_avx512f", avx512);
}

}  // namespace

int main(int argc, char** argv) {
  AddIsaContext();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  SummaryReporter reporter(isatty(STDOUT_FILENO) ? benchmark::ConsoleReporter::OO_ColorTabular
                                                 : benchmark::ConsoleReporter::OO_Tabular);
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.PrintFileSummary();
  benchmark::Shutdown();
  return 0;
}
