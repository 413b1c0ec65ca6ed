#include "common/basins/basin_model.h"

#include <chrono>
#include <cmath>
#include <thread>

#include "common/atomic_file.h"
#include "common/basins/fast_classifier.h"
#include "common/basins/grid_refinement.h"
#include "common/basins/knn_classifier.h"
#include "common/basins/svm_classifier.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/rng.h"

namespace attractor {
namespace {

// Serialization with the content hash cleared, and its hash.
template <typename Message>
std::string HashOf(Message m) {
  m.clear_content_hash();
  std::string bytes;
  m.SerializeToString(&bytes);
  return Fnv1a64Bytes(bytes);
}

// Parses path as a Message and checks its content hash.
template <typename Message>
Message ReadChecked(const std::string& path, const char* what) {
  const std::string bytes = ReadWholeFile(path);
  Message m;
  if (!m.ParseFromString(bytes))
    throw InputError("'" + path + "' is not a " + what +
                     " (parse failure: truncated or corrupted)");
  if (m.content_hash().empty())
    throw InputError("'" + path + "' is not a " + what +
                     " (no content hash: empty, truncated or corrupted)");
  if (m.content_hash() != HashOf(m))
    throw InputError("'" + path + "': content hash mismatch (" + what + " truncated or corrupted)");
  return m;
}

void CheckSystem(const std::string& path, const pb::SystemSpec& expected,
                 const pb::SystemSpec& got) {
  try {
    CheckSameSystem(expected, got);
  } catch (const InputError& e) {
    throw InputError("'" + path + "' was " + e.what());
  }
}

}  // namespace

ClassifierKind ParseClassifierKind(const std::string& name) {
  if (name == "fast") return ClassifierKind::kFast;
  if (name == "truth") return ClassifierKind::kTruth;
  if (name == "svm") return ClassifierKind::kSvm;
  if (name == "adaptive") return ClassifierKind::kAdaptive;
  throw InputError("unknown classifier kind '" + name + "' (known: fast, truth, svm, adaptive)");
}

std::string ClassifierKindName(ClassifierKind kind) {
  switch (kind) {
    case ClassifierKind::kFast:
      return "fast";
    case ClassifierKind::kTruth:
      return "truth";
    case ClassifierKind::kSvm:
      return "svm";
    case ClassifierKind::kAdaptive:
      return "adaptive";
  }
  return "?";
}

std::vector<pb::Attractor> ToProto(const AttractorSet& set) {
  std::vector<pb::Attractor> out;
  for (const Attractor& a : set.attractors) {
    pb::Attractor p;
    p.set_name(a.name);
    p.set_period(static_cast<uint32_t>(a.period));
    for (const auto& point : a.points)
      for (double v : point) p.add_points(v);
    p.set_max_abs_x(a.max_abs.empty() ? 0.0 : a.max_abs[0]);
    for (double v : a.max_abs) p.add_max_abs(v);
    p.set_cycle_time(a.cycle_time);
    p.set_samples(static_cast<uint32_t>(a.samples));
    out.push_back(std::move(p));
  }
  return out;
}

AttractorSet AttractorsFromProto(const google::protobuf::RepeatedPtrField<pb::Attractor>& list,
                                 int dim) {
  AttractorSet set;
  for (const pb::Attractor& p : list) {
    // A period-k orbit has k points, a fixed point (period 0) one, a limit
    // cycle (cycle_time > 0) its samples.
    const bool cycle = p.cycle_time() > 0.0;
    const int count =
        cycle ? p.points_size() / std::max(1, dim) : std::max<int>(1, static_cast<int>(p.period()));
    if (p.period() > 1000 || count < 1 || p.points_size() != count * dim ||
        (p.max_abs_size() != 0 && p.max_abs_size() != dim) || !std::isfinite(p.cycle_time()))
      throw InputError("attractor '" + p.name() + "' has " + std::to_string(p.points_size()) +
                       " point values for period " + std::to_string(p.period()) + " and " +
                       std::to_string(p.max_abs_size()) + " max |value|s (state dimension " +
                       std::to_string(dim) + ")");
    Attractor a;
    a.name = p.name();
    a.period = static_cast<int>(p.period());
    a.cycle_time = p.cycle_time();
    for (int k = 0; k < count; ++k)
      a.points.emplace_back(p.points().begin() + k * dim, p.points().begin() + (k + 1) * dim);
    // Files from before max_abs: the first variable's only.
    if (p.max_abs_size() == dim)
      a.max_abs.assign(p.max_abs().begin(), p.max_abs().end());
    else
      a.max_abs = {p.max_abs_x()};
    a.samples = static_cast<int>(p.samples());
    set.discovery_samples += a.samples;
    set.attractors.push_back(std::move(a));
  }
  return set;
}

pb::LabelerSpec ToProto(const LabelerOptions& labeler, const DiscoveryOptions& discovery) {
  pb::LabelerSpec s;
  s.set_horizon(labeler.horizon);
  s.set_integrator_method(labeler.integrator.method);
  s.set_rtol(labeler.integrator.rtol);
  s.set_atol(labeler.integrator.atol);
  s.set_initial_step(labeler.integrator.initial_step);
  s.set_max_steps(labeler.integrator.max_steps);
  s.set_discovery_samples(static_cast<uint32_t>(discovery.samples));
  s.set_discovery_seed(discovery.seed);
  return s;
}

LabelerOptions LabelerFromProto(const pb::LabelerSpec& spec) {
  LabelerOptions o;
  o.horizon = spec.horizon();
  o.integrator.method = spec.integrator_method();
  o.integrator.rtol = spec.rtol();
  o.integrator.atol = spec.atol();
  o.integrator.initial_step = spec.initial_step();
  o.integrator.max_steps = spec.max_steps();
  Validate(o);
  return o;
}

void SaveBasinModel(const std::string& path, pb::BasinModel model) {
  model.set_schema_version(kBasinModelSchema);
  model.set_content_hash(HashOf(model));
  WriteFileAtomically(path, model.SerializeAsString());
}

pb::BasinModel LoadBasinModel(const std::string& path, const pb::SystemSpec* expected) {
  pb::BasinModel m = ReadChecked<pb::BasinModel>(path, "basin model");
  if (m.schema_version() != kBasinModelSchema)
    throw InputError("'" + path + "' has basin model schema version " +
                     std::to_string(m.schema_version()) + ", this build reads " +
                     std::to_string(kBasinModelSchema));
  if (expected) CheckSystem(path, *expected, m.system());
  try {
    SystemPtr system = SystemFromProto(m.system());
    Validate(GridFromProto(m.grid()), *system);
    if (ParseClassifierKind(m.classifier_kind()) == ClassifierKind::kSvm &&
        m.svm().libsvm_model().empty())
      throw InputError("svm classifier without an SVM model");
    if (ParseClassifierKind(m.classifier_kind()) == ClassifierKind::kAdaptive) {
      const pb::AdaptiveModel& a = m.adaptive();
      const size_t dim = static_cast<size_t>(system->ObsDim());
      if (!m.has_adaptive()) throw InputError("adaptive classifier without its sample");
      if (a.knn_points_size() % dim != 0 ||
          a.knn_labels().size() != static_cast<size_t>(a.knn_points_size()) / dim)
        throw InputError("adaptive classifier: nearest-neighbour states and labels differ");
      if (a.knn_labels().empty() && !(a.raster_sigma() > 0.0 && a.raster_sigma() <= 3.0))
        throw InputError("adaptive classifier: raster smoothing out of range");
    }
    LabelerFromProto(m.labeler());
    if (m.labels().size() != GridPoints(GridFromProto(m.grid())))
      throw InputError(std::to_string(m.labels().size()) + " labels for " +
                       std::to_string(GridPoints(GridFromProto(m.grid()))) + " grid points");
    AttractorsFromProto(m.attractors(), system->Dim());
    if (m.refine() > static_cast<uint32_t>(kMaxRefine))
      throw InputError("refine factor " + std::to_string(m.refine()) + " out of range");
    if (m.refined_labels().size() != static_cast<size_t>(m.refined_points_size()))
      throw InputError("refined labels do not match the refined points");
  } catch (const InputError& e) {
    throw InputError("'" + path + "': " + e.what());
  }
  return m;
}

std::string PartialSpecHash(const pb::PartialGrid& p) {
  std::string adaptive;
  if (p.has_adaptive()) adaptive = '\0' + p.adaptive().SerializeAsString();
  return Fnv1a64Bytes(p.system().SerializeAsString() + '\0' + p.grid().SerializeAsString() + '\0' +
                      p.labeler().SerializeAsString() + '\0' + std::to_string(p.chunk()) +
                      adaptive);
}

void SavePartialGrid(const std::string& path, pb::PartialGrid partial) {
  partial.set_schema_version(kPartialGridSchema);
  partial.set_spec_hash(PartialSpecHash(partial));
  partial.set_content_hash(HashOf(partial));
  WriteFileAtomically(path, partial.SerializeAsString());
}

pb::PartialGrid LoadPartialGrid(const std::string& path, const pb::PartialGrid& expected) {
  pb::PartialGrid p = ReadChecked<pb::PartialGrid>(path, "partial grid");
  const std::string hint = "; delete it or rerun with the options it was made with";
  if (p.schema_version() != kPartialGridSchema)
    throw InputError("'" + path + "' has partial grid schema version " +
                     std::to_string(p.schema_version()) + hint);
  try {
    CheckSameSystem(expected.system(), p.system());
  } catch (const InputError& e) {
    throw InputError("'" + path + "' was " + e.what() + hint);
  }
  if (p.grid().SerializeAsString() != expected.grid().SerializeAsString())
    throw InputError("'" + path + "' is for another grid (sizes or domain)" + hint);
  if (p.labeler().SerializeAsString() != expected.labeler().SerializeAsString())
    throw InputError("'" + path + "' is for other labeler settings (horizon, integrator)" + hint);
  if (p.chunk() != expected.chunk())
    throw InputError("'" + path + "' is for chunk size " + std::to_string(p.chunk()) + hint);
  if (p.adaptive().SerializeAsString() != expected.adaptive().SerializeAsString())
    throw InputError("'" + path + "' is for other adaptive settings (method, labels, seed)" + hint);
  pb::PartialGrid spec = expected;
  spec.clear_labels();
  if (p.spec_hash() != PartialSpecHash(spec))
    throw InputError("'" + path + "' is for another spec (hash differs)" + hint);
  if (!p.has_adaptive() && p.labels().size() != GridPoints(GridFromProto(p.grid())))
    throw InputError("'" + path + "' has the wrong number of labels" + hint);
  return p;
}

std::unique_ptr<BasinClassifier> MakeClassifier(const pb::BasinModel& model) {
  SystemPtr system = SystemFromProto(model.system());
  AttractorSet set = AttractorsFromProto(model.attractors(), system->Dim());
  const ClassifierKind kind = ParseClassifierKind(model.classifier_kind());
  if (kind == ClassifierKind::kTruth)
    return std::make_unique<GroundTruthLabeler>(system, set, LabelerFromProto(model.labeler()));
  if (kind == ClassifierKind::kSvm)
    return std::make_unique<SvmClassifier>(model.svm(), GridFromProto(model.grid()), set);
  std::vector<int8_t> labels(model.labels().begin(), model.labels().end());
  const GridSpec grid = GridFromProto(model.grid());
  if (kind == ClassifierKind::kAdaptive) {
    const pb::AdaptiveModel& a = model.adaptive();
    if (a.knn_labels().empty())
      return std::make_unique<FastClassifier>(grid, std::move(labels), set, a.raster_sigma());
    const std::vector<float> unit(a.knn_points().begin(), a.knn_points().end());
    const std::vector<int8_t> knn_labels(a.knn_labels().begin(), a.knn_labels().end());
    return std::make_unique<KnnClassifier>(KnnClassifier::FromUnitBox(
        grid.domain, unit, knn_labels, set, static_cast<int>(a.knn_k())));
  }
  if (model.refine() <= 1) return std::make_unique<FastClassifier>(grid, std::move(labels), set);
  const int factor = static_cast<int>(model.refine());
  const std::vector<uint64_t> points = DeltaDecode(
      std::vector<uint64_t>(model.refined_points().begin(), model.refined_points().end()));
  const std::vector<int8_t> point_labels(model.refined_labels().begin(),
                                         model.refined_labels().end());
  // Smoothing sigma: 1 fine step (measured on 50^3 refined 2x, 20000 states:
  // 0.7 / 1.0 / 1.5 / 2.0 gave 99.58 / 99.74 / 99.74 / 99.65% random).
  return std::make_unique<FastClassifier>(
      RefineGrid(grid, factor), RefinedLabels(grid, labels, factor, points, point_labels), set);
}

FastClassifier BoundaryCells(const pb::BasinModel& model, BasinClassifier& classifier) {
  SystemPtr system = SystemFromProto(model.system());
  const AttractorSet set = AttractorsFromProto(model.attractors(), system->Dim());
  GridSpec grid = GridFromProto(model.grid());
  std::vector<int8_t> labels(model.labels().begin(), model.labels().end());
  if (ParseClassifierKind(model.classifier_kind()) == ClassifierKind::kAdaptive &&
      grid.sizes.size() <= 3) {
    // The raster's cells are 3x finer than a 50-per-axis grid's: label one of
    // those with the model's classifier instead.
    grid.sizes.assign(grid.sizes.size(), kBoundaryCellsPerAxis);
    labels.resize(GridPoints(grid));
    std::vector<double> obs(grid.sizes.size());
    int got = 0;
    for (uint64_t i = 0; i < labels.size(); ++i) {
      GridPoint(grid, i, obs);
      classifier.Classify(obs, std::span<int>(&got, 1));
      labels[i] = static_cast<int8_t>(got);
    }
  }
  return FastClassifier(grid, std::move(labels), set);
}

AccuracyReport MeasureAccuracy(const pb::BasinModel& model, BasinClassifier& classifier,
                               int samples, uint64_t seed, int threads) {
  if (samples < 1) throw InputError("accuracy samples must be >= 1");
  if (threads < 1) throw InputError("threads must be >= 1");
  SystemPtr system = SystemFromProto(model.system());
  const AttractorSet set = AttractorsFromProto(model.attractors(), system->Dim());
  const GridSpec grid = GridFromProto(model.grid());
  const int axes = static_cast<int>(grid.sizes.size());
  const FastClassifier cells = BoundaryCells(model, classifier);
  Rng rng(seed);
  auto draw = [&](double* obs) {
    for (int a = 0; a < axes; ++a) obs[a] = rng.Uniform(grid.domain[a].lo, grid.domain[a].hi);
  };
  const size_t n = static_cast<size_t>(samples);
  std::vector<double> obs(2 * n * axes);
  for (size_t i = 0; i < n; ++i) draw(&obs[i * axes]);
  // Boundary states; give up after many tries (a grid with one basin).
  size_t found = 0;
  for (uint64_t tries = 0; found < n && tries < 1000 * n; ++tries) {
    double* o = &obs[(n + found) * axes];
    draw(o);
    if (cells.OnBoundary(o)) ++found;
  }
  obs.resize((n + found) * axes);
  const size_t total = n + found;

  // Ground truth, split between threads.
  std::vector<int> truth(total), got(total);
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(threads);
  const LabelerOptions options = LabelerFromProto(model.labeler());
  for (int t = 0; t < threads; ++t) {
    const size_t begin = total * t / threads, end = total * (t + 1) / threads;
    pool.emplace_back([&, t, begin, end] {
      try {
        GroundTruthLabeler labeler(system, set, options);
        labeler.Classify(std::span<const double>(obs).subspan(begin * axes, (end - begin) * axes),
                         std::span<int>(truth).subspan(begin, end - begin));
      } catch (...) {
        errors[t] = std::current_exception();
      }
    });
  }
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);

  // Single-observation calls, timed.
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  for (size_t i = 0; i < total; ++i)
    classifier.Classify(std::span<const double>(obs).subspan(i * axes, axes),
                        std::span<int>(got).subspan(i, 1));
  double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  long calls = static_cast<long>(total);
  // Repeat fast classifiers over the same states for a stable figure.
  while (elapsed < 0.05 && calls < 100000000) {
    const auto again = Clock::now();
    int sink = 0;
    for (size_t i = 0; i < total; ++i) {
      classifier.Classify(std::span<const double>(obs).subspan(i * axes, axes),
                          std::span<int>(&sink, 1));
    }
    elapsed += std::chrono::duration<double>(Clock::now() - again).count();
    calls += static_cast<long>(total);
  }

  AccuracyReport r;
  r.latency_ns = 1e9 * elapsed / static_cast<double>(calls);
  for (size_t i = 0; i < total; ++i) {
    Accuracy& a = i < n ? r.random : r.boundary;
    ++a.samples;
    if (got[i] == truth[i]) ++a.correct;
    if (truth[i] == kUndecided) ++r.undecided_truth;
  }
  return r;
}

}  // namespace attractor
