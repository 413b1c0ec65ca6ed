#include "common/basins/build.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <ostream>
#include <span>
#include <thread>

#include "common/atomic_file.h"
#include "common/attractors.h"
#include "common/basins/grid_refinement.h"
#include "common/basins/knn_classifier.h"
#include "common/errors.h"
#include "common/format.h"
#include "common/labeler.h"
#include "common/proto_convert.h"

namespace attractor {

IntegratorOptions LabelerIntegrator(const IntegratorOptions& given) {
  const IntegratorOptions d;
  IntegratorOptions o = LabelerOptions{}.integrator;
  if (given.method != d.method) o.method = given.method;
  if (given.rtol != d.rtol) o.rtol = given.rtol;
  if (given.atol != d.atol) o.atol = given.atol;
  if (given.max_steps != d.max_steps) o.max_steps = given.max_steps;
  if (given.initial_step != d.initial_step) o.initial_step = given.initial_step;
  return o;
}

std::vector<int> ParseGridSizes(const std::string& text, size_t axes) {
  std::vector<int> sizes;
  size_t pos = 0;
  while (true) {
    const size_t comma = text.find(',', pos);
    const std::string token = text.substr(pos, comma == std::string::npos ? comma : comma - pos);
    long long v = 0;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
    if (token.empty() || ec != std::errc() || end != token.data() + token.size())
      throw InputError("grid size '" + text + "' is not N or N1,N2,...: '" + token +
                       "' is not an integer");
    if (v < 2) throw InputError("grid size must be >= 2, got " + token);
    if (v > (1 << 30)) throw InputError("grid size " + token + " is too large");
    sizes.push_back(static_cast<int>(v));
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  if (sizes.size() == 1) sizes.assign(axes, sizes[0]);
  if (sizes.size() != axes)
    throw InputError("grid size '" + text + "' gives " + std::to_string(sizes.size()) +
                     " sizes for " + std::to_string(axes) + " axes");
  return sizes;
}

std::string SizesText(const GridSpec& grid) {
  std::string s;
  for (int n : grid.sizes) s += (s.empty() ? "" : "x") + std::to_string(n);
  return s;
}

ProportionInterval WilsonInterval(int k, int n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double p = static_cast<double>(k) / n;
  const double z2 = z * z;
  const double denom = 1.0 + z2 / n;
  const double center = (p + z2 / (2.0 * n)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom;
  return {std::max(0.0, center - half), std::min(1.0, center + half)};
}

std::string AccuracyText(const Accuracy& a) {
  const ProportionInterval ci = WilsonInterval(a.correct, a.samples);
  return Fmt("%.4f", a.accuracy()) + " (" + std::to_string(a.correct) + "/" +
         std::to_string(a.samples) + ", 95% CI [" + Fmt("%.4f", ci.lo) + ", " + Fmt("%.4f", ci.hi) +
         "])";
}

namespace {

// The grid of the options (sizes, domain overrides), validated with the rest
// of the options before anything is simulated.
constexpr uint64_t kMaxGridPoints = 20000000;

// The "auto" grid of axes observation dimensions (build.h).
std::string AutoGridText(size_t axes) {
  if (axes <= 3) return "50";
  int n = 2;
  while (std::pow(n + 1, static_cast<double>(axes)) <= 200000.0) ++n;
  return std::to_string(n);
}

// The refinement of o (build.h: 0 is auto) for a grid of axes axes.
int RefineOf(const BasinBuildOptions& o, size_t axes) {
  return o.refine != 0 ? o.refine : (axes <= 3 ? 2 : 1);
}

// The options' domain: the system's, with the --domain overrides.
Domain DomainOf(const BasinBuildOptions& o, const DynamicalSystem& system) {
  SystemConfig with_domain = o.system;
  for (const std::string& d : o.domain) {
    const auto [name, iv] = ParseDomainAssignment(d);
    with_domain.domain[name] = {iv.lo, iv.hi};
  }
  return ResolveDomain(system, with_domain);
}

// DiscoverAttractors, refusing a system without any (a basin model needs one;
// the message says how many samples diverged, with the parameters).
AttractorSet DiscoveredAttractors(SystemPtr system, const DiscoveryOptions& o) {
  AttractorSet set = DiscoverAttractors(system, o);
  if (set.attractors.empty())
    throw InputError("no attractor of '" + system->Name() + "' found from " +
                     std::to_string(set.discovery_samples) + " samples of the domain (" +
                     std::to_string(set.undecided_samples) + " did not settle)" +
                     set.DivergedNote());
  return set;
}

// The options both methods share: threads, accuracy samples, chunk and a
// writable --out that is not a directory.
void CheckSharedOptions(const BasinBuildOptions& o) {
  if (o.threads < 1 || o.threads > 256)
    throw InputError("threads must be in [1, 256], got " + std::to_string(o.threads));
  if (o.check_samples < 1)
    throw InputError("check samples must be >= 1, got " + std::to_string(o.check_samples));
  if (o.chunk < 1) throw InputError("chunk must be >= 1");
  if (o.out_path.empty()) throw InputError("--out FILE is required");
  CheckWritableDirectory(o.out_path);
  if (std::filesystem::is_directory(o.out_path))
    throw InputError("cannot write '" + o.out_path + "': is a directory");
}

GridSpec CheckedGrid(const BasinBuildOptions& o, const DynamicalSystem& system,
                     ClassifierKind kind) {
  if (o.refine < 0 || o.refine > kMaxRefine)
    throw InputError("refine must be in [1, " + std::to_string(kMaxRefine) + "], got " +
                     std::to_string(o.refine));
  GridSpec grid;
  grid.domain = DomainOf(o, system);
  grid.sizes = ParseGridSizes(o.grid == "auto" ? AutoGridText(grid.domain.size()) : o.grid,
                              grid.domain.size());
  Validate(grid, system);
  // Memory allows more labels than time does: each is a free simulation.
  if (const uint64_t points = GridPoints(grid); points > kMaxGridPoints)
    throw InputError("a grid of " + std::to_string(points) + " labels (" + SizesText(grid) +
                     ") is too many to simulate (limit " + std::to_string(kMaxGridPoints) +
                     "): a full grid grows as N^d; pass a coarser --grid");
  const int refine = RefineOf(o, grid.sizes.size());
  if (kind == ClassifierKind::kFast && refine > 1) Validate(RefineGrid(grid, refine), system);
  CheckSharedOptions(o);
  return grid;
}

// The build-time accuracy figures of a model.
void SetAccuracy(const AccuracyReport& r, pb::BasinModel* model) {
  model->set_accuracy_random(r.random.accuracy());
  model->set_samples_random(static_cast<uint32_t>(r.random.samples));
  model->set_accuracy_boundary(r.boundary.accuracy());
  model->set_samples_boundary(static_cast<uint32_t>(r.boundary.samples));
  model->set_latency_ns(r.latency_ns);
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// One build: its settings, the partial grid (saved while labeling) and the
// labels so far.
struct Build {
  const BasinBuildOptions& o;
  SystemPtr system;
  ClassifierKind kind;
  GridSpec grid;
  DiscoveryOptions discovery = {};
  LabelingOptions labeling = {};
  pb::PartialGrid partial = {};
  std::string partial_path = {};
  uint64_t total = 0;
  std::vector<int8_t> labels = {};
  uint64_t resumed = 0;

  void Save(std::span<const int8_t> snapshot) {
    uint64_t done = 0;
    for (int8_t l : snapshot) done += l != kNotLabeled;
    partial.set_labels(std::string(snapshot.begin(), snapshot.end()));
    partial.set_done(done);
    SavePartialGrid(partial_path, partial);
  }
};

// Settings of the labeling and the partial grid; resumes a partial grid
// left by an interrupted build of the same options.
void Prepare(Build& b, std::ostream& err) {
  const BasinBuildOptions& o = b.o;
  b.discovery.integrator = o.system.integrator;
  b.labeling.threads = o.threads;
  b.labeling.chunk = o.chunk;
  b.labeling.labeler.integrator = LabelerIntegrator(o.system.integrator);
  b.labeling.stop = o.stop;
  b.labeling.max_chunks = o.max_chunks;
  Validate(b.labeling);
  if (b.kind == ClassifierKind::kSvm) Validate(o.svm);

  *b.partial.mutable_system() = ToProto(*b.system, b.system->DefaultDomain());
  *b.partial.mutable_grid() = ToProto(b.grid);
  *b.partial.mutable_labeler() = ToProto(b.labeling.labeler, b.discovery);
  b.partial.set_chunk(static_cast<uint32_t>(o.chunk));
  b.partial_path = o.out_path + ".partial";
  b.total = GridPoints(b.grid);
  b.labels.assign(b.total, kNotLabeled);
  if (std::filesystem::exists(b.partial_path)) {
    const pb::PartialGrid p = LoadPartialGrid(b.partial_path, b.partial);
    b.labels.assign(p.labels().begin(), p.labels().end());
    for (int8_t l : b.labels) b.resumed += l != kNotLabeled;
    err << "resuming from '" << b.partial_path << "': " << b.resumed << "/" << b.total
        << " points labeled\n";
  }
}

// Labels the grid points not labeled yet; false if stopped.
bool LabelTheGrid(Build& b, const AttractorSet& set, std::ostream& err) {
  b.labeling.on_save = [&b](std::span<const int8_t> snapshot) { b.Save(snapshot); };
  if (b.o.progress) {
    b.labeling.on_progress = [&err](const LabelingProgress& p) {
      const double left = p.rate > 0 ? static_cast<double>(p.total - p.done) / p.rate : NAN;
      err << "\rlabeling " << p.done << "/" << p.total
          << Fmt(" (%.1f%%)", 100.0 * static_cast<double>(p.done) / static_cast<double>(p.total))
          << Fmt("  %.0f points/s", p.rate) << "  " << DurationText(left) << " left   "
          << std::flush;
    };
  }
  const bool complete = LabelGrid(b.system, set, b.grid, b.labeling, b.labels);
  if (b.o.progress) err << "\n";
  return complete;
}

// fast: labels the refined boundary cells' points into the model; false if
// stopped. *said gets the figures.
bool Refine(Build& b, const AttractorSet& set, pb::BasinModel* model, std::string* said,
            std::ostream& err) {
  const int refine = RefineOf(b.o, b.grid.sizes.size());
  const auto start = std::chrono::steady_clock::now();
  const std::vector<uint64_t> points = RefinementPoints(b.grid, b.labels, refine);
  std::vector<int8_t> point_labels;
  if (b.o.progress)
    err << "refining boundary cells " << refine << "x per axis: labeling " << points.size()
        << " more points\n";
  if (!LabelPoints(b.system, set, RefineGrid(b.grid, refine), points, b.labeling, point_labels))
    return false;
  model->set_refine(static_cast<uint32_t>(refine));
  for (uint64_t d : DeltaEncode(points)) model->add_refined_points(d);
  model->set_refined_labels(std::string(point_labels.begin(), point_labels.end()));
  *said += "refined boundary cells " + std::to_string(refine) +
           "x per axis: " + std::to_string(points.size()) + " more points labeled in " +
           Fmt("%.1f", SecondsSince(start)) + " s\n";
  return true;
}

// svm: fits the SVM on the labeled grid into the model. *said gets the figures.
void FitTheSvm(const Build& b, pb::BasinModel* model, std::string* said, std::ostream& err) {
  const SvmFitOptions& svm = b.o.svm;
  if (b.o.progress)
    err << "fitting the SVM (" << svm.train_points << " training, " << svm.search_points
        << " search, " << svm.validation_points << " validation points, "
        << svm.c_values.size() * svm.gamma_values.size() << " (C, gamma) candidates)\n";
  *model->mutable_svm() = FitSvm(b.grid, b.labels, svm);
  const pb::SvmModel& s = model->svm();
  *said += "svm: C " + ShortestNumber(s.c()) + ", gamma " + ShortestNumber(s.gamma()) + ", " +
           std::to_string(s.support_vectors()) + " support vectors from " +
           std::to_string(s.train_points()) + " training points, search validation accuracy " +
           Fmt("%.4f", s.validation_accuracy()) + " on " + std::to_string(s.validation_points()) +
           ", fit " + Fmt("%.1f", s.fit_seconds()) + " s\n";
}

// The adaptive options with the automatic label budget resolved.
AdaptiveOptions AdaptiveOf(const BasinBuildOptions& o, size_t axes) {
  AdaptiveOptions a = o.adaptive;
  if (a.max_labels == 0) a.max_labels = axes <= 3 ? 25000 : 100000;
  a.seed = o.seed;
  Validate(a);
  return a;
}

pb::AdaptiveSpec ToProto(const AdaptiveOptions& a, const BasinBuildOptions& o) {
  pb::AdaptiveSpec s;
  s.set_initial(static_cast<uint32_t>(a.initial));
  s.set_batch(static_cast<uint32_t>(a.batch));
  s.set_max_labels(static_cast<uint32_t>(a.max_labels));
  s.set_target_accuracy(a.target_accuracy);
  s.set_held_out(static_cast<uint32_t>(a.held_out));
  s.set_k(static_cast<uint32_t>(a.k));
  s.set_explore(a.explore);
  s.set_seed(a.seed);
  s.set_path_samples_per_period(static_cast<uint32_t>(o.path_samples_per_period));
  s.set_path_periods(static_cast<uint32_t>(o.path_periods));
  return s;
}

// The raster of an adaptive model: up to 3 observation dimensions the fast
// lookup's grid (about 3.4 million points: 150^3; at most 1000 per axis),
// beyond a coarse one (N^d <= 200,000) that only locates the boundary.
GridSpec AdaptiveRaster(const Domain& domain) {
  const double d = static_cast<double>(domain.size());
  const double budget = domain.size() <= 3 ? 3.4e6 : 2e5;
  const int n = std::clamp(static_cast<int>(std::floor(std::pow(budget, 1.0 / d) + 1e-9)), 2, 1000);
  GridSpec grid;
  grid.domain = domain;
  grid.sizes.assign(domain.size(), n);
  return grid;
}
// Smoothing of the adaptive raster, grid steps. Measured on Duffing, 25,000
// labels, 150^3, 64 path samples per period, seeds 1 and 3, 4,000 states:
// 1.2 / 1.6 / 2.0 / 2.5 / 3.0 gave 98.02-97.65 / 98.35-97.92 / 98.48-98.00 /
// 98.50-98.05 / 98.42-97.95% near the boundary, 99.65-99.75% random.
constexpr double kAdaptiveRasterSigma = 2.0;

// The states on the trajectories of labeled states (build.h path_*): every
// 1 / per_period of a period over the first periods periods, inside domain,
// with the start's label; in the order of the states.
void AddPaths(SystemPtr system, const IntegratorOptions& integrator, const Domain& domain,
              std::span<const double> states, LabeledStates& got, int per_period, int periods,
              int threads) {
  if (per_period <= 0 || periods <= 0) return;
  const int dim = system->Dim(), od = system->ObsDim();
  const size_t n = got.labels.size();
  const double dt = system->SamplingPeriod() / per_period;
  const int parts = std::max(1, std::min<int>(threads, static_cast<int>(n / 64) + 1));
  std::vector<LabeledStates> part(parts);
  std::vector<std::exception_ptr> errors(parts);
  std::vector<std::thread> pool;
  for (int t = 0; t < parts; ++t) {
    pool.emplace_back([&, t] {
      try {
        const size_t begin = n * t / parts, end = n * (t + 1) / parts, m = end - begin;
        BatchIntegrator integ(system, integrator);
        std::vector<double> x(m * dim), phase(m), u(m, 0.0);
        for (size_t i = 0; i < m; ++i) {
          std::copy_n(&states[(begin + i) * od], dim, &x[i * dim]);
          phase[i] = ObsPhase(*system, &states[(begin + i) * od]);
        }
        std::vector<std::vector<double>> path(m);
        for (int step = 1; step <= per_period * periods; ++step) {
          if (step == 1) {
            integ.Advance(x, phase, u, dt);
          } else {
            integ.Continue(x, dt);  // no solver restart between samples
          }
          for (size_t i = 0; i < m; ++i) {
            if (system->Forced()) phase[i] = AdvancePhase(phase[i], system->ForcingFrequency(), dt);
            if (got.labels[begin + i] == kUndecided) continue;
            bool inside = true;
            for (int j = 0; j < dim && inside; ++j)
              inside = x[i * dim + j] >= domain[j].lo && x[i * dim + j] <= domain[j].hi;
            if (!inside) continue;
            path[i].insert(path[i].end(), &x[i * dim], &x[i * dim] + dim);
            if (system->Forced()) path[i].push_back(phase[i]);
          }
        }
        for (size_t i = 0; i < m; ++i) {
          part[t].path_states.insert(part[t].path_states.end(), path[i].begin(), path[i].end());
          part[t].path_labels.insert(part[t].path_labels.end(), path[i].size() / od,
                                     got.labels[begin + i]);
        }
      } catch (...) {
        errors[t] = std::current_exception();
      }
    });
  }
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  for (const LabeledStates& p : part) {
    got.path_states.insert(got.path_states.end(), p.path_states.begin(), p.path_states.end());
    got.path_labels.insert(got.path_labels.end(), p.path_labels.begin(), p.path_labels.end());
  }
}

// `basins build --method adaptive` (build.h).
int BuildAdaptiveModel(const BasinBuildOptions& given, std::ostream& out, std::ostream& err) {
  SystemPtr system = BuildSystem(given.system);
  Validate(given.system.integrator);
  if (ParseClassifierKind(given.classifier) != ClassifierKind::kFast)
    throw InputError("--method adaptive makes its own classifier: leave --classifier out");
  if (given.path_samples_per_period < -1 || given.path_samples_per_period > 1000 ||
      given.path_periods < 0 || given.path_periods > 100)
    throw InputError("path samples per period must be in [0, 1000] and path periods in [0, 100]");
  const Domain domain = DomainOf(given, *system);
  BasinBuildOptions o = given;
  if (o.path_samples_per_period < 0) o.path_samples_per_period = domain.size() <= 3 ? 64 : 4;
  const GridSpec raster = AdaptiveRaster(domain);
  Validate(raster, *system);
  const AdaptiveOptions a = AdaptiveOf(o, domain.size());
  CheckSharedOptions(o);

  DiscoveryOptions discovery;
  discovery.integrator = o.system.integrator;
  LabelingOptions labeling;
  labeling.threads = o.threads;
  labeling.chunk = o.chunk;
  labeling.labeler.integrator = LabelerIntegrator(o.system.integrator);
  labeling.stop = o.stop;
  Validate(labeling);

  // The partial file: the labels asked for so far, in order.
  pb::PartialGrid partial;
  *partial.mutable_system() = ToProto(*system, system->DefaultDomain());
  *partial.mutable_grid() = ToProto(raster);
  *partial.mutable_labeler() = ToProto(labeling.labeler, discovery);
  partial.set_chunk(static_cast<uint32_t>(o.chunk));
  *partial.mutable_adaptive() = ToProto(a, o);
  const std::string partial_path = o.out_path + ".partial";
  std::string cached;
  if (std::filesystem::exists(partial_path)) {
    cached = LoadPartialGrid(partial_path, partial).labels();
    err << "resuming from '" << partial_path << "': " << cached.size() << " labels\n";
  }
  const uint64_t resumed = cached.size();
  auto save = [&] {
    partial.set_labels(cached);
    partial.set_done(cached.size());
    SavePartialGrid(partial_path, partial);
  };

  const AttractorSet set = DiscoveredAttractors(system, discovery);
  const auto start = std::chrono::steady_clock::now();
  // The oracle: cached labels first (a rerun asks for the same states), then
  // the ground truth; the trajectories' states in both cases.
  size_t used = 0;
  const StateLabeler label = [&](std::span<const double> states, LabeledStates& got) {
    const size_t od = domain.size(), n = states.size() / od;
    const size_t have = std::min(n, cached.size() - std::min(cached.size(), used));
    got.labels.assign(cached.begin() + static_cast<std::ptrdiff_t>(used),
                      cached.begin() + static_cast<std::ptrdiff_t>(used + have));
    if (have < n) {
      std::vector<int8_t> fresh;
      const bool complete = LabelStates(system, set, states.subspan(have * od), labeling, fresh);
      // Keep the finished prefix for a rerun.
      size_t finished = 0;
      while (finished < fresh.size() && fresh[finished] != kNotLabeled) ++finished;
      cached.append(fresh.begin(), fresh.begin() + static_cast<std::ptrdiff_t>(finished));
      save();
      if (!complete) return false;
      got.labels.insert(got.labels.end(), fresh.begin(), fresh.end());
    }
    used += n;
    AddPaths(system, labeling.labeler.integrator, domain, states, got, o.path_samples_per_period,
             o.path_periods, o.threads);
    return true;
  };
  const AdaptiveSample sample =
      SampleAdaptively(domain, set, a, label, [&](const AdaptiveRound& r) {
        if (!o.progress) return;
        err << "adaptive: " << r.labels << "/" << a.max_labels << " labels, held-out accuracy "
            << Fmt("%.4f", r.estimated_accuracy) << " (" << r.correct << "/" << r.held_out << ")  "
            << Fmt("%.1f", SecondsSince(start)) << " s\n";
      });
  if (!sample.complete) {
    err << "interrupted: " << cached.size() << " labels saved to '" << partial_path
        << "'; rerun the same command to resume\n";
    return 130;
  }

  // The classifier: the nearest neighbours, served from the raster up to 3
  // observation dimensions.
  const KnnClassifier knn = Classifier(domain, set, sample, a.k);
  std::vector<int8_t> raster_labels(GridPoints(raster));
  {
    std::vector<std::thread> pool;
    for (int t = 0; t < o.threads; ++t)
      pool.emplace_back([&, t] {
        std::vector<double> obs(domain.size());
        const uint64_t n = raster_labels.size();
        for (uint64_t i = n * t / o.threads; i < n * (t + 1) / o.threads; ++i) {
          GridPoint(raster, i, obs);
          raster_labels[i] = static_cast<int8_t>(knn.VoteOf(obs.data()).label);
        }
      });
    for (auto& t : pool) t.join();
  }
  pb::BasinModel model;
  *model.mutable_system() = partial.system();
  *model.mutable_grid() = partial.grid();
  *model.mutable_labeler() = partial.labeler();
  for (pb::Attractor& at : ToProto(set)) *model.add_attractors() = std::move(at);
  model.set_classifier_kind(ClassifierKindName(ClassifierKind::kAdaptive));
  model.set_labels(std::string(raster_labels.begin(), raster_labels.end()));
  pb::AdaptiveModel& am = *model.mutable_adaptive();
  *am.mutable_spec() = partial.adaptive();
  am.set_labels_used(sample.labels.size() + sample.held_out_labels.size());
  am.set_path_points(sample.path_labels.size());
  am.set_reached_target(sample.reached_target);
  for (const AdaptiveRound& r : sample.rounds) {
    pb::AdaptiveRound& pr = *am.add_rounds();
    pr.set_labels(r.labels);
    pr.set_correct(static_cast<uint32_t>(r.correct));
    pr.set_held_out(static_cast<uint32_t>(r.held_out));
  }
  if (domain.size() <= 3) {
    am.set_raster_sigma(kAdaptiveRasterSigma);
  } else {
    am.set_knn_k(static_cast<uint32_t>(a.k));
    for (size_t i = 0; i < knn.size(); ++i)
      am.mutable_knn_points()->Add(knn.UnitPoint(i), knn.UnitPoint(i) + domain.size());
    std::string labels(knn.size(), '\0');
    for (size_t i = 0; i < knn.size(); ++i) labels[i] = static_cast<char>(knn.LabelOf(i));
    am.set_knn_labels(labels);
  }

  // The model's own estimate: its classifier on the held-out states.
  std::unique_ptr<BasinClassifier> classifier = MakeClassifier(model);
  std::vector<int> got(sample.held_out_labels.size());
  classifier->Classify(sample.held_out_states, got);
  int correct = 0;
  for (size_t i = 0; i < got.size(); ++i) correct += got[i] == sample.held_out_labels[i];
  const int held = static_cast<int>(got.size());
  const ProportionInterval ci = WilsonInterval(correct, held);
  am.set_held_out(static_cast<uint32_t>(held));
  am.set_held_out_correct(static_cast<uint32_t>(correct));
  am.set_estimated_accuracy(held > 0 ? static_cast<double>(correct) / held : 0.0);
  am.set_estimated_accuracy_lo(ci.lo);
  am.set_estimated_accuracy_hi(ci.hi);
  am.set_build_seconds(SecondsSince(start));

  // Seed + 1: other random states than the held-out ones.
  const AccuracyReport r =
      MeasureAccuracy(model, *classifier, o.check_samples, o.seed + 1, o.threads);
  SetAccuracy(r, &model);
  if (o.stop && o.stop->load()) {
    save();
    err << "interrupted while measuring accuracy: the labels are saved to '" << partial_path
        << "'; rerun the same command to finish\n";
    return 130;
  }
  SaveBasinModel(o.out_path, model);
  std::error_code ec;
  std::filesystem::remove(partial_path, ec);

  out << "adaptive: " << am.labels_used() << " labeled simulations (" << a.held_out << " held out";
  if (resumed > 0) out << ", " << resumed << " resumed";
  out << ") and " << am.path_points() << " states on their trajectories in "
      << Fmt("%.1f", am.build_seconds()) << " s with " << o.threads << " thread(s); target "
      << ShortestNumber(a.target_accuracy) << (sample.reached_target ? " reached" : " not reached")
      << "\n"
      << "estimated accuracy (held-out) " << Fmt("%.4f", am.estimated_accuracy()) << " (" << correct
      << "/" << held << ", 95% CI [" << Fmt("%.4f", ci.lo) << ", " << Fmt("%.4f", ci.hi) << "])\n"
      << "classifier adaptive ("
      << (domain.size() <= 3 ? "raster " + SizesText(raster) : "nearest neighbours")
      << "): accuracy random " << AccuracyText(r.random) << ", boundary "
      << AccuracyText(r.boundary) << ", latency " << Fmt("%.1f", r.latency_ns) << " ns\n"
      << "wrote '" << o.out_path << "'\n";
  return 0;
}

}  // namespace

int BuildBasinModel(const BasinBuildOptions& o, std::ostream& out, std::ostream& err) {
  if (o.method == "adaptive") return BuildAdaptiveModel(o, out, err);
  if (o.method != "grid")
    throw InputError("unknown basin method '" + o.method + "' (known: grid, adaptive)");
  SystemPtr system = BuildSystem(o.system);
  Validate(o.system.integrator);
  const ClassifierKind kind = ParseClassifierKind(o.classifier);
  if (kind == ClassifierKind::kAdaptive)
    throw InputError("--classifier adaptive: use --method adaptive");
  Build b{o, system, kind, CheckedGrid(o, *system, kind)};
  Prepare(b, err);

  const AttractorSet set = DiscoveredAttractors(system, b.discovery);
  const auto start = std::chrono::steady_clock::now();
  const bool complete = LabelTheGrid(b, set, err);
  const double wall = SecondsSince(start);
  if (!complete) {
    b.Save(b.labels);
    err << "interrupted: " << b.partial.done() << "/" << b.total << " points labeled, saved to '"
        << b.partial_path << "'; rerun the same command to resume\n";
    return 130;
  }

  pb::BasinModel model;
  *model.mutable_system() = b.partial.system();
  *model.mutable_grid() = b.partial.grid();
  *model.mutable_labeler() = b.partial.labeler();
  for (pb::Attractor& a : ToProto(set)) *model.add_attractors() = std::move(a);
  model.set_classifier_kind(ClassifierKindName(kind));
  model.set_labels(std::string(b.labels.begin(), b.labels.end()));
  uint64_t undecided = 0;
  for (int8_t l : b.labels) undecided += l == kUndecided;

  std::string said;  // the refinement's or the SVM's figures
  if (kind == ClassifierKind::kFast && RefineOf(o, b.grid.sizes.size()) > 1 &&
      !Refine(b, set, &model, &said, err)) {
    b.Save(b.labels);
    err << "interrupted while refining: the labeled grid is saved to '" << b.partial_path
        << "'; rerun the same command to finish\n";
    return 130;
  }
  if (kind == ClassifierKind::kSvm) FitTheSvm(b, &model, &said, err);

  std::unique_ptr<BasinClassifier> classifier = MakeClassifier(model);
  const AccuracyReport r = MeasureAccuracy(model, *classifier, o.check_samples, o.seed, o.threads);
  SetAccuracy(r, &model);
  if (o.stop && o.stop->load()) {
    b.Save(b.labels);
    err << "interrupted while measuring accuracy: the labeled grid is saved to '" << b.partial_path
        << "'; rerun the same command to finish\n";
    return 130;
  }
  SaveBasinModel(o.out_path, model);
  std::error_code ec;
  std::filesystem::remove(b.partial_path, ec);

  out << "labeled " << b.total << " grid points (" << SizesText(b.grid) << ") in "
      << Fmt("%.1f", wall) << " s with " << o.threads << " thread(s)";
  if (b.resumed > 0) out << " (" << b.resumed << " resumed)";
  out << ", " << undecided << " undecided\n"
      << said << "classifier " << model.classifier_kind() << ": accuracy random "
      << AccuracyText(r.random) << ", boundary " << AccuracyText(r.boundary) << ", latency "
      << Fmt("%.1f", r.latency_ns) << " ns\n"
      << "wrote '" << o.out_path << "'\n";
  return 0;
}

RewardBasins PrepareRewardBasins(const SystemConfig& system, const std::string& model_path) {
  const std::string path = model_path.empty() ? DefaultBasinModelPath(system) : model_path;
  if (model_path.empty() && !std::filesystem::exists(path)) {
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
    if (ec) throw InputError("cannot create cache directory for '" + path + "': " + ec.message());
    CheckWritableDirectory(path);  // before the build, not after it
    std::cerr << "building the basin model " << path << " (once per system)\n";
    BasinBuildOptions build;
    build.system = system;
    build.out_path = path;
    for (const auto& [name, b] : system.domain)
      build.domain.push_back(name + "=" + std::to_string(b.first) + ":" + std::to_string(b.second));
    if (BuildBasinModel(build, std::cerr, std::cerr) != 0)
      throw InputError("building the basin model was interrupted; rerun to resume");
  }
  return LoadRewardBasins(system, model_path);
}

}  // namespace attractor
