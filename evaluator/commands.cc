#include "evaluator/commands.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <istream>
#include <memory>
#include <ostream>
#include <sstream>
#include <vector>

#include <filesystem>
#include <functional>
#include <span>

#include "common/atomic_file.h"
#include "common/attractors.h"
#include "common/errors.h"
#include "common/labeler.h"
#include "common/proto_convert.h"
#include "evaluator/basin_grid.h"
#include "evaluator/basin_model.h"
#include "evaluator/grid_refinement.h"
#include "evaluator/svm_classifier.h"

namespace attractor {
namespace {

// Shortest representation that reads back exactly; "null" if not finite.
std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// The system, its integrator options validated.
SystemPtr Build(const SystemConfig& config) {
  SystemPtr system = BuildSystem(config);
  Validate(config.integrator);
  return system;
}

AttractorSet Discover(SystemPtr system, const SystemConfig& config) {
  DiscoveryOptions options;
  options.integrator = config.integrator;
  if (!config.domain.empty()) options.domain = ResolveDomain(*system, config);
  return DiscoverAttractors(system, options);
}

// A whole token as a finite number, or InputError naming the line.
double ParseValue(const std::string& token, int line) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (last - first > 1 && *first == '+' && first[1] != '-') ++first;
  double v = 0.0;
  const auto [end, ec] = std::from_chars(first, last, v);
  const std::string where = "stdin line " + std::to_string(line) + ": ";
  if (ec != std::errc() || end != last) throw InputError(where + "'" + token + "' is not a number");
  if (!std::isfinite(v)) throw InputError(where + "value '" + token + "' is not finite");
  return v;
}

// Reads observations from in as `label` does, calling flush(obs, lines) per
// batch of up to 4096.
void ReadObservations(std::istream& in, int od, const std::string& names,
                      const std::function<void(std::vector<double>&, std::vector<int>&)>& flush) {
  std::vector<double> obs;
  std::vector<int> lines;
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    const size_t start = text.find_first_not_of(" \t\r");
    if (start == std::string::npos || text[start] == '#') continue;
    std::istringstream fields(text);
    std::vector<std::string> tokens;
    for (std::string t; fields >> t;) tokens.push_back(t);
    if (static_cast<int>(tokens.size()) != od)
      throw InputError("stdin line " + std::to_string(line) + ": expected " + std::to_string(od) +
                       " values '" + names + "', got " + std::to_string(tokens.size()));
    for (const std::string& t : tokens) obs.push_back(ParseValue(t, line));
    lines.push_back(line);
    if (lines.size() >= 4096) {
      flush(obs, lines);
      obs.clear();
      lines.clear();
    }
  }
  flush(obs, lines);
}

// The ground-truth labeler's integrator options: its own defaults (looser
// than the episode's, labeler.h), except where the user changed a setting.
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

// "N" (every axis) or "N1,N2,...": one size per axis.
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

std::string Duration(double seconds) {
  if (!std::isfinite(seconds)) return "?";
  if (seconds < 60) return Fmt("%.0f s", seconds);
  return Fmt("%.0f min ", std::floor(seconds / 60)) + Fmt("%.0f s", std::fmod(seconds, 60));
}

std::string AccuracyText(const Accuracy& a) {
  const ProportionInterval ci = WilsonInterval(a.correct, a.samples);
  return Fmt("%.4f", a.accuracy()) + " (" + std::to_string(a.correct) + "/" +
         std::to_string(a.samples) + ", 95% CI [" + Fmt("%.4f", ci.lo) + ", " + Fmt("%.4f", ci.hi) +
         "])";
}

std::string AccuracyJson(const Accuracy& a) {
  const ProportionInterval ci = WilsonInterval(a.correct, a.samples);
  return "{\"accuracy\":" + Num(a.accuracy()) + ",\"correct\":" + std::to_string(a.correct) +
         ",\"samples\":" + std::to_string(a.samples) + ",\"ci95\":[" + Num(ci.lo) + "," +
         Num(ci.hi) + "]}";
}

}  // namespace

ProportionInterval WilsonInterval(int k, int n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double p = static_cast<double>(k) / n;
  const double z2 = z * z;
  const double denom = 1.0 + z2 / n;
  const double center = (p + z2 / (2.0 * n)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom;
  return {std::max(0.0, center - half), std::min(1.0, center + half)};
}

void RunAttractors(const AttractorsCommand& command, std::ostream& out) {
  SystemPtr system = Build(command.system);
  DiscoveryOptions options;
  options.samples = command.samples;
  options.seed = command.seed;
  options.integrator = command.system.integrator;
  Validate(options, *system);
  const auto start = std::chrono::steady_clock::now();
  const AttractorSet set = DiscoverAttractors(system, options);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const int n = set.discovery_samples;

  if (command.json) {
    out << "{\"system\":" << JsonString(system->Name()) << ",\"params\":{";
    const auto& params = system->Params();
    for (size_t i = 0; i < params.size(); ++i)
      out << (i ? "," : "") << JsonString(params[i].name) << ":" << Num(params[i].value);
    out << "},\"attractors\":[";
    for (size_t i = 0; i < set.attractors.size(); ++i) {
      const Attractor& a = set.attractors[i];
      const ProportionInterval ci = WilsonInterval(a.samples, n);
      out << (i ? "," : "") << "{\"name\":" << JsonString(a.name) << ",\"period\":" << a.period
          << ",\"points\":[";
      for (size_t p = 0; p < a.points.size(); ++p) {
        out << (p ? "," : "") << "[";
        for (size_t j = 0; j < a.points[p].size(); ++j)
          out << (j ? "," : "") << Num(a.points[p][j]);
        out << "]";
      }
      out << "],\"max_abs_x\":" << Num(a.max_abs_x)
          << ",\"basin_fraction\":" << Num(n > 0 ? double(a.samples) / n : 0.0)
          << ",\"basin_fraction_ci95\":[" << Num(ci.lo) << "," << Num(ci.hi) << "]}";
    }
    out << "],\"undecided\":" << set.undecided_samples << ",\"samples\":" << n
        << ",\"wall_seconds\":" << Num(wall) << "}\n";
    return;
  }

  out << "system " << system->Name() << ":";
  for (const Param& p : system->Params()) out << " " << p.name << "=" << Num(p.value);
  out << "\n"
      << set.attractors.size() << " attractor(s) from " << n << " samples (seed " << command.seed
      << "), " << set.undecided_samples << " undecided, wall time " << Fmt("%.2f", wall) << " s\n";
  char line[256];
  std::snprintf(line, sizeof line, "%-6s %6s %12s %12s %10s  %s\n", "name", "period", "x(phi=0)",
                "v(phi=0)", "max|x|", "basin fraction [95% CI]");
  out << line;
  for (const Attractor& a : set.attractors) {
    const ProportionInterval ci = WilsonInterval(a.samples, n);
    for (size_t p = 0; p < a.points.size(); ++p) {
      const double x = a.points[p].size() > 0 ? a.points[p][0] : NAN;
      const double v = a.points[p].size() > 1 ? a.points[p][1] : NAN;
      if (p == 0) {
        std::snprintf(line, sizeof line, "%-6s %6d %12.6f %12.6f %10.6f  %.3f [%.3f, %.3f]\n",
                      a.name.c_str(), a.period, x, v, a.max_abs_x,
                      n > 0 ? double(a.samples) / n : 0.0, ci.lo, ci.hi);
      } else {
        std::snprintf(line, sizeof line, "%-6s %6s %12.6f %12.6f\n", "", "", x, v);
      }
      out << line;
    }
  }
}

void RunLabel(const LabelCommand& command, std::istream& in, std::ostream& out) {
  if (!std::isfinite(command.horizon) || !(command.horizon > 0.0))
    throw InputError("label horizon must be a finite number > 0");
  SystemPtr system = Build(command.system);
  LabelerOptions options;
  options.horizon = command.horizon;
  options.integrator = LabelerIntegrator(command.system.integrator);
  Validate(options);
  const AttractorSet set = Discover(system, command.system);
  GroundTruthLabeler labeler(system, set, options);

  const int od = system->Dim() + 1;
  std::string names;
  for (const Interval& c : system->DefaultDomain()) names += (names.empty() ? "" : " ") + c.name;
  bool first = true;
  auto flush = [&](std::vector<double>& obs, std::vector<int>& lines) {
    std::vector<Label> labels(lines.size());
    labeler.Label(obs, labels);
    for (size_t i = 0; i < labels.size(); ++i) {
      const std::string name = labels[i].attractor == kUndecided
                                   ? "undecided"
                                   : set.attractors[labels[i].attractor].name;
      if (command.json) {
        out << (first ? "" : ",") << "{\"line\":" << lines[i] << ",\"name\":" << JsonString(name)
            << ",\"time\":" << Num(labels[i].time) << "}";
      } else {
        out << name << " " << Fmt("%.6g", labels[i].time) << "\n";
      }
      first = false;
    }
    out.flush();
  };

  if (command.json) {
    out << "{\"system\":" << JsonString(system->Name()) << ",\"attractors\":[";
    for (size_t i = 0; i < set.attractors.size(); ++i)
      out << (i ? "," : "") << JsonString(set.attractors[i].name);
    out << "],\"labels\":[";
  }
  ReadObservations(in, od, names, flush);
  if (command.json) out << "]}\n";
}

void RunEpisode(const EpisodeCommand& command, std::ostream& out) {
  if (!std::isfinite(command.action)) throw InputError("episode action must be finite");
  SystemPtr system = Build(command.system);
  const AttractorSet set = Discover(system, command.system);
  EpisodeConfig config = command.episode;
  if (!command.system.domain.empty()) config.domain = ResolveDomain(*system, command.system);
  config.from = set.Find(command.from);
  config.to = set.Find(command.to);
  if (config.from < 0)
    throw InputError("unknown initial attractor '" + command.from + "' (known: " + set.Names() +
                     ")");
  if (config.to < 0)
    throw InputError("unknown target attractor '" + command.to + "' (known: " + set.Names() + ")");
  Validate(config, *system, set);
  LabelerOptions options;
  options.integrator = LabelerIntegrator(command.system.integrator);
  auto labeler = std::make_shared<GroundTruthLabeler>(system, set, options);
  Env env(system, labeler, config, command.system.integrator);

  std::vector<double> obs = env.Reset(command.seed);
  auto row = [&](int step, const std::vector<double>& o, const std::string& action,
                 const std::string& reward) {
    out << step << "," << Num(step * config.dt);
    for (double v : o) out << "," << Num(v);
    out << "," << action << "," << reward << "\n";
  };
  out << "step,t";
  for (const Interval& c : system->DefaultDomain()) out << "," << c.name;
  out << ",action,reward\n";
  row(0, obs, "", "");
  for (int step = 1;; ++step) {
    const Env::StepResult r = env.Step(command.action);
    row(step, r.obs, Num(env.batch().applied_action(0)), Num(r.reward));
    if (r.done) break;
  }
  EnvBatch& batch = env.batch();
  out << "# s0=";
  const auto s0 = batch.initial_state(0);
  for (size_t j = 0; j < s0.size(); ++j) out << (j ? "," : "") << Num(s0[j]);
  out << " phase1=" << Num(batch.phase1_duration(0)) << "\n";
  out << "# reached=" << (batch.reached(0) ? 1 : 0) << " steps=" << batch.steps(0)
      << " return=" << Num(batch.episode_return(0)) << "\n";
}

int RunBasinsBuild(const BasinsBuildCommand& command, std::ostream& out, std::ostream& err) {
  SystemPtr system = Build(command.system);
  const ClassifierKind kind = ParseClassifierKind(command.classifier);
  if (command.threads < 1 || command.threads > 256)
    throw InputError("threads must be in [1, 256], got " + std::to_string(command.threads));
  if (command.check_samples < 1)
    throw InputError("check samples must be >= 1, got " + std::to_string(command.check_samples));
  if (command.chunk < 1) throw InputError("chunk must be >= 1");
  if (command.refine < 1 || command.refine > kMaxRefine)
    throw InputError("refine must be in [1, " + std::to_string(kMaxRefine) + "], got " +
                     std::to_string(command.refine));
  if (command.out_path.empty()) throw InputError("--out FILE is required");
  GridSpec grid;
  grid.domain = system->DefaultDomain();
  grid.sizes = ParseGridSizes(command.grid, grid.domain.size());
  SystemConfig with_domain = command.system;
  for (const std::string& d : command.domain) {
    const auto [name, iv] = ParseDomainAssignment(d);
    with_domain.domain[name] = {iv.lo, iv.hi};
  }
  grid.domain = ResolveDomain(*system, with_domain);
  Validate(grid, *system);
  if (kind == ClassifierKind::kFast && command.refine > 1)
    Validate(RefineGrid(grid, command.refine), *system);
  CheckWritableDirectory(command.out_path);
  if (std::filesystem::is_directory(command.out_path))
    throw InputError("cannot write '" + command.out_path + "': is a directory");

  DiscoveryOptions discovery;
  discovery.integrator = command.system.integrator;
  LabelingOptions labeling;
  labeling.threads = command.threads;
  labeling.chunk = command.chunk;
  labeling.labeler.integrator = LabelerIntegrator(command.system.integrator);
  labeling.stop = command.stop;
  labeling.max_chunks = command.max_chunks;
  Validate(labeling);
  if (kind == ClassifierKind::kSvm) Validate(command.svm);

  pb::PartialGrid partial;
  *partial.mutable_system() = ToProto(*system, system->DefaultDomain());
  *partial.mutable_grid() = ToProto(grid);
  *partial.mutable_labeler() = ToProto(labeling.labeler, discovery);
  partial.set_chunk(static_cast<uint32_t>(command.chunk));
  const std::string partial_path = command.out_path + ".partial";
  const uint64_t total = GridPoints(grid);
  std::vector<int8_t> labels(total, kNotLabeled);
  uint64_t resumed = 0;
  if (std::filesystem::exists(partial_path)) {
    const pb::PartialGrid p = LoadPartialGrid(partial_path, partial);
    labels.assign(p.labels().begin(), p.labels().end());
    for (int8_t l : labels) resumed += l != kNotLabeled;
    err << "resuming from '" << partial_path << "': " << resumed << "/" << total
        << " points labeled\n";
  }

  const AttractorSet set = DiscoverAttractors(system, discovery);
  auto save = [&](std::span<const int8_t> snapshot) {
    uint64_t done = 0;
    for (int8_t l : snapshot) done += l != kNotLabeled;
    partial.set_labels(std::string(snapshot.begin(), snapshot.end()));
    partial.set_done(done);
    SavePartialGrid(partial_path, partial);
  };
  labeling.on_save = save;
  if (command.progress) {
    labeling.on_progress = [&](const LabelingProgress& p) {
      const double left = p.rate > 0 ? static_cast<double>(p.total - p.done) / p.rate : NAN;
      err << "\rlabeling " << p.done << "/" << p.total
          << Fmt(" (%.1f%%)", 100.0 * static_cast<double>(p.done) / static_cast<double>(p.total))
          << Fmt("  %.0f points/s", p.rate) << "  " << Duration(left) << " left   " << std::flush;
    };
  }
  const auto start = std::chrono::steady_clock::now();
  const bool complete = LabelGrid(system, set, grid, labeling, labels);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (command.progress) err << "\n";
  if (!complete) {
    save(labels);
    err << "interrupted: " << partial.done() << "/" << total << " points labeled, saved to '"
        << partial_path << "'; rerun the same command to resume\n";
    return 130;
  }

  pb::BasinModel model;
  *model.mutable_system() = partial.system();
  *model.mutable_grid() = partial.grid();
  *model.mutable_labeler() = partial.labeler();
  for (pb::Attractor& a : ToProto(set)) *model.add_attractors() = std::move(a);
  model.set_classifier_kind(ClassifierKindName(kind));
  model.set_labels(std::string(labels.begin(), labels.end()));
  uint64_t undecided = 0;
  for (int8_t l : labels) undecided += l == kUndecided;

  std::string refine_text;
  if (kind == ClassifierKind::kFast && command.refine > 1) {
    const auto refine_start = std::chrono::steady_clock::now();
    const std::vector<uint64_t> points = RefinementPoints(grid, labels, command.refine);
    std::vector<int8_t> point_labels;
    if (command.progress)
      err << "refining boundary cells " << command.refine << "x per axis: labeling "
          << points.size() << " more points\n";
    if (!LabelPoints(system, set, RefineGrid(grid, command.refine), points, labeling,
                     point_labels)) {
      save(labels);
      err << "interrupted while refining: the labeled grid is saved to '" << partial_path
          << "'; rerun the same command to finish\n";
      return 130;
    }
    model.set_refine(static_cast<uint32_t>(command.refine));
    for (uint64_t d : DeltaEncode(points)) model.add_refined_points(d);
    model.set_refined_labels(std::string(point_labels.begin(), point_labels.end()));
    refine_text = "refined boundary cells " + std::to_string(command.refine) +
                  "x per axis: " + std::to_string(points.size()) + " more points labeled in " +
                  Fmt("%.1f", std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                           refine_start)
                                  .count()) +
                  " s\n";
  }

  if (kind == ClassifierKind::kSvm) {
    if (command.progress)
      err << "fitting the SVM (" << command.svm.train_points << " training, "
          << command.svm.search_points << " search, "
          << command.svm.validation_points << " validation points, "
          << command.svm.c_values.size() * command.svm.gamma_values.size()
          << " (C, gamma) candidates)\n";
    *model.mutable_svm() = FitSvm(grid, labels, command.svm);
    const pb::SvmModel& s = model.svm();
    refine_text += "svm: C " + Num(s.c()) + ", gamma " + Num(s.gamma()) + ", " +
                   std::to_string(s.support_vectors()) + " support vectors from " +
                   std::to_string(s.train_points()) + " training points, search validation accuracy " +
                   Fmt("%.4f", s.validation_accuracy()) + " on " +
                   std::to_string(s.validation_points()) + ", fit " +
                   Fmt("%.1f", s.fit_seconds()) + " s\n";
  }

  std::unique_ptr<BasinClassifier> classifier = MakeClassifier(model);
  const AccuracyReport r =
      MeasureAccuracy(model, *classifier, command.check_samples, command.seed, command.threads);
  model.set_accuracy_random(r.random.accuracy());
  model.set_samples_random(static_cast<uint32_t>(r.random.samples));
  model.set_accuracy_boundary(r.boundary.accuracy());
  model.set_samples_boundary(static_cast<uint32_t>(r.boundary.samples));
  model.set_latency_ns(r.latency_ns);
  if (command.stop && command.stop->load()) {
    save(labels);
    err << "interrupted while measuring accuracy: the labeled grid is saved to '" << partial_path
        << "'; rerun the same command to finish\n";
    return 130;
  }
  SaveBasinModel(command.out_path, model);
  std::error_code ec;
  std::filesystem::remove(partial_path, ec);

  out << "labeled " << total << " grid points (" << SizesText(grid) << ") in " << Fmt("%.1f", wall)
      << " s with " << command.threads << " thread(s)";
  if (resumed > 0) out << " (" << resumed << " resumed)";
  out << ", " << undecided << " undecided\n"
      << refine_text << "classifier " << model.classifier_kind() << ": accuracy random " << AccuracyText(r.random)
      << ", boundary " << AccuracyText(r.boundary) << ", latency " << Fmt("%.1f", r.latency_ns)
      << " ns\n"
      << "wrote '" << command.out_path << "'\n";
  return 0;
}

void RunBasinsCheck(const BasinsCheckCommand& command, std::ostream& out) {
  SystemPtr system = Build(command.system);
  if (command.samples < 1)
    throw InputError("samples must be >= 1, got " + std::to_string(command.samples));
  if (command.threads < 1 || command.threads > 256)
    throw InputError("threads must be in [1, 256], got " + std::to_string(command.threads));
  const pb::SystemSpec expected = ToProto(*system, system->DefaultDomain());
  const pb::BasinModel model = LoadBasinModel(command.path, &expected);
  std::unique_ptr<BasinClassifier> classifier = MakeClassifier(model);
  const AccuracyReport r =
      MeasureAccuracy(model, *classifier, command.samples, command.seed, command.threads);
  const GridSpec grid = GridFromProto(model.grid());
  if (command.json) {
    out << "{\"file\":" << JsonString(command.path)
        << ",\"classifier\":" << JsonString(model.classifier_kind())
        << ",\"grid\":" << JsonString(SizesText(grid)) << ",\"seed\":" << command.seed
        << ",\"random\":" << AccuracyJson(r.random) << ",\"boundary\":" << AccuracyJson(r.boundary)
        << ",\"latency_ns\":" << Num(r.latency_ns)
        << ",\"built\":{\"accuracy_random\":" << Num(model.accuracy_random())
        << ",\"accuracy_boundary\":" << Num(model.accuracy_boundary())
        << ",\"latency_ns\":" << Num(model.latency_ns()) << "}}\n";
    return;
  }
  out << "model '" << command.path << "': classifier " << model.classifier_kind() << ", grid "
      << SizesText(grid) << ", seed " << command.seed << "\n"
      << "accuracy random   " << AccuracyText(r.random) << "\n"
      << "accuracy boundary " << AccuracyText(r.boundary) << "\n"
      << "latency " << Fmt("%.1f", r.latency_ns) << " ns per query\n";
}

void RunBasinsClassify(const BasinsClassifyCommand& command, std::istream& in, std::ostream& out) {
  SystemPtr system = Build(command.system);
  const pb::SystemSpec expected = ToProto(*system, system->DefaultDomain());
  const pb::BasinModel model = LoadBasinModel(command.path, &expected);
  std::unique_ptr<BasinClassifier> classifier = MakeClassifier(model);
  const AttractorSet& set = classifier->attractors();
  std::string names;
  for (const Interval& c : system->DefaultDomain()) names += (names.empty() ? "" : " ") + c.name;
  ReadObservations(in, system->Dim() + 1, names,
                   [&](std::vector<double>& obs, std::vector<int>& lines) {
                     std::vector<int> labels(lines.size());
                     classifier->Classify(obs, labels);
                     for (int l : labels)
                       out << (l == kUndecided ? "undecided" : set.attractors[l].name) << "\n";
                     out.flush();
                   });
}

}  // namespace attractor
