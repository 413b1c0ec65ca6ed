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

#include "common/atomic_file.h"
#include "common/attractors.h"
#include "common/basins/grid_refinement.h"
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

GridSpec CheckedGrid(const BasinBuildOptions& o, const DynamicalSystem& system,
                     ClassifierKind kind) {
  if (o.threads < 1 || o.threads > 256)
    throw InputError("threads must be in [1, 256], got " + std::to_string(o.threads));
  if (o.check_samples < 1)
    throw InputError("check samples must be >= 1, got " + std::to_string(o.check_samples));
  if (o.chunk < 1) throw InputError("chunk must be >= 1");
  if (o.refine < 0 || o.refine > kMaxRefine)
    throw InputError("refine must be in [1, " + std::to_string(kMaxRefine) + "], got " +
                     std::to_string(o.refine));
  if (o.out_path.empty()) throw InputError("--out FILE is required");
  GridSpec grid;
  grid.domain = system.DefaultDomain();
  grid.sizes = ParseGridSizes(o.grid == "auto" ? AutoGridText(grid.domain.size()) : o.grid,
                              grid.domain.size());

  SystemConfig with_domain = o.system;
  for (const std::string& d : o.domain) {
    const auto [name, iv] = ParseDomainAssignment(d);
    with_domain.domain[name] = {iv.lo, iv.hi};
  }
  grid.domain = ResolveDomain(system, with_domain);
  Validate(grid, system);
  // Memory allows more labels than time does: each is a free simulation.
  if (const uint64_t points = GridPoints(grid); points > kMaxGridPoints)
    throw InputError("a grid of " + std::to_string(points) + " labels (" + SizesText(grid) +
                     ") is too many to simulate (limit " + std::to_string(kMaxGridPoints) +
                     "): a full grid grows as N^d; pass a coarser --grid");
  const int refine = RefineOf(o, grid.sizes.size());
  if (kind == ClassifierKind::kFast && refine > 1) Validate(RefineGrid(grid, refine), system);
  CheckWritableDirectory(o.out_path);
  if (std::filesystem::is_directory(o.out_path))
    throw InputError("cannot write '" + o.out_path + "': is a directory");
  return grid;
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
  DiscoveryOptions discovery;
  LabelingOptions labeling;
  pb::PartialGrid partial;
  std::string partial_path;
  uint64_t total = 0;
  std::vector<int8_t> labels;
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

}  // namespace

int BuildBasinModel(const BasinBuildOptions& o, std::ostream& out, std::ostream& err) {
  SystemPtr system = BuildSystem(o.system);
  Validate(o.system.integrator);
  const ClassifierKind kind = ParseClassifierKind(o.classifier);
  Build b{o, system, kind, CheckedGrid(o, *system, kind)};
  Prepare(b, err);

  const AttractorSet set = DiscoverAttractors(system, b.discovery);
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
  model.set_accuracy_random(r.random.accuracy());
  model.set_samples_random(static_cast<uint32_t>(r.random.samples));
  model.set_accuracy_boundary(r.boundary.accuracy());
  model.set_samples_boundary(static_cast<uint32_t>(r.boundary.samples));
  model.set_latency_ns(r.latency_ns);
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
