#include "evaluator/commands.h"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <istream>
#include <memory>
#include <ostream>
#include <sstream>
#include <vector>

#include <filesystem>

#include <functional>
#include <nlohmann/json.hpp>
#include <span>

#include "common/atomic_file.h"
#include "common/attractors.h"
#include "common/basins/basin_grid.h"
#include "common/basins/basin_model.h"
#include "common/basins/grid_refinement.h"
#include "common/basins/svm_classifier.h"
#include "common/errors.h"
#include "common/format.h"
#include "common/labeler.h"
#include "common/proto_convert.h"
#include "common/run/run_dir.h"
#include "evaluator/attractor_sweep.h"
#include "evaluator/gnuplot.h"
#include "evaluator/policy_export.h"

namespace attractor {
namespace {

using Json = nlohmann::ordered_json;

// One JSON document and a newline; non-finite numbers are null, strings
// escaped (invalid UTF-8 replaced), doubles round-trip.
std::string Dump(const Json& j) {
  return j.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n";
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

Json AccuracyJson(const Accuracy& a) {
  const ProportionInterval ci = WilsonInterval(a.correct, a.samples);
  return {{"accuracy", a.accuracy()},
          {"correct", a.correct},
          {"samples", a.samples},
          {"ci95", {ci.lo, ci.hi}}};
}

// The discovery of `attractors`, with or without a sweep: its samples, seed,
// integrator and --domain. Throws InputError on bad options.
DiscoveryOptions AttractorsOptions(const AttractorsCommand& command,
                                   const DynamicalSystem& system) {
  DiscoveryOptions options;
  options.samples = command.samples;
  options.seed = command.seed;
  options.integrator = command.system.integrator;
  if (!command.system.domain.empty()) options.domain = ResolveDomain(system, command.system);
  Validate(options, system);
  return options;
}

// An attractor of `attractors --json`: name, period (forcing periods
// (forced), the cycle's time (autonomous cycle), 0 (fixed point)), points,
// max_abs per variable, basin fraction of n samples and its Wilson interval.
Json AttractorJson(const Attractor& a, const std::vector<std::string>& vars, int n) {
  const ProportionInterval ci = WilsonInterval(a.samples, n);
  Json max_abs = Json::object();
  for (size_t j = 0; j < vars.size() && j < a.max_abs.size(); ++j) max_abs[vars[j]] = a.max_abs[j];
  return {{"name", a.name},
          {"period", a.cycle_time > 0.0 ? Json(a.cycle_time) : Json(a.period)},
          {"points", a.points},
          {"max_abs", max_abs},
          {"basin_fraction", n > 0 ? double(a.samples) / n : 0.0},
          {"basin_fraction_ci95", {ci.lo, ci.hi}}};
}

// The period column: forcing periods, or a limit cycle's time.
std::string PeriodText(const Attractor& a) {
  return a.cycle_time > 0.0 ? Printf("%.4g", a.cycle_time) : std::to_string(a.period);
}

// "0.505 [0.436, 0.574]": the basin fraction of n samples and its interval.
std::string FractionText(const Attractor& a, int n) {
  const ProportionInterval ci = WilsonInterval(a.samples, n);
  return Printf("%.3f [%.3f, %.3f]", n > 0 ? double(a.samples) / n : 0.0, ci.lo, ci.hi);
}

const char* kBranchColours[] = {"#4477aa", "#ee6677", "#228833", "#ccbb44", "#66ccee", "#aa3377"};

// One value of a sweep: its attractors (named and ordered by branch) and the
// branch of each.
struct SweepPoint {
  double value = 0.0;
  AttractorSet set;
  std::vector<int> branch;
};

// The sweep figure: max |first variable| of each branch against the
// parameter (top), its basin fraction with the 95% interval (bottom).
void DrawSweepFigure(const AttractorsCommand& command, const std::string& gnuplot,
                     const std::string& parameter, const std::string& variable,
                     const std::vector<SweepPoint>& points, const Continuation& c) {
  TempDir tmp;
  // One data file per branch: "value max_abs fraction lo hi".
  for (size_t b = 0; b < c.branches.size(); ++b) {
    std::ofstream data(tmp / ("branch" + std::to_string(b) + ".dat"));
    for (const SweepPoint& p : points)
      for (size_t i = 0; i < p.set.attractors.size(); ++i) {
        if (p.branch[i] != static_cast<int>(b)) continue;
        const Attractor& a = p.set.attractors[i];
        const int n = p.set.discovery_samples;
        const ProportionInterval ci = WilsonInterval(a.samples, n);
        data << Printf("%.17g %.17g %.17g %.17g %.17g\n", p.value, a.max_abs[0],
                       n > 0 ? double(a.samples) / n : 0.0, ci.lo, ci.hi);
      }
    if (!data) throw std::runtime_error("cannot write the plot data");
  }
  const double lo = points.front().value, hi = points.back().value;
  const double pad = 0.02 * (hi - lo);
  const std::string png_tmp = command.figure + ".tmp." + std::to_string(getpid()) + ".png";
  std::ostringstream gp;
  gp << "set terminal pngcairo size 900,800 font 'sans,10'\nset output " << GnuplotQuoted(png_tmp)
     << "\nset multiplot layout 2,1 title "
     << GnuplotQuoted("attractors along " + parameter + " (" + std::to_string(points.size()) +
                      " values, " + std::to_string(command.samples) + " samples each)")
     << "\nset xrange [" << Printf("%.17g", lo - pad) << ":" << Printf("%.17g", hi + pad)
     << "]\nset grid\nset key outside right top\nset xlabel " << GnuplotQuoted(parameter) << "\n";
  auto plots = [&](const std::string& using_style) {
    if (c.branches.empty()) return std::string("NaN notitle");
    std::string line;
    for (size_t b = 0; b < c.branches.size(); ++b)
      line += (b ? ", " : "") + GnuplotQuoted(tmp / ("branch" + std::to_string(b) + ".dat")) +
              " using " + using_style + " pt 7 ps 0.8 lw 1.5 lc rgb '" + kBranchColours[b % 6] +
              "' title " + GnuplotQuoted(c.branches[b].name);
    return line;
  };
  // (No branch at all: empty panels; gnuplot cannot autoscale nothing.)
  gp << "set ylabel " << GnuplotQuoted("max |" + variable + "|")
     << "\nset yrange [0:" << (c.branches.empty() ? "1" : "*") << "]\n"
     << "set title 'amplitude'\nplot " << plots("1:2 with linespoints") << "\n"
     << "set ylabel 'basin fraction'\nset yrange [0:1.05]\n"
     << "set title 'basin fraction (95% Wilson interval)'\nplot "
     << plots("1:3:4:5 with yerrorlines") << "\nunset multiplot\nset output\n";
  RunGnuplot(gnuplot, gp.str(), tmp, png_tmp, command.figure);
}

// `attractors --sweep`: see commands.h.
void RunAttractorsSweep(const AttractorsCommand& command, std::ostream& out,
                        std::ostream* progress) {
  const SweepSpec spec = ParseSweepSpec(command.sweep);
  SystemPtr base = Build(command.system);
  std::string known;
  bool found = false;
  for (const Param& p : base->Params()) {
    known += (known.empty() ? "" : ", ") + p.name;
    found = found || p.name == spec.parameter;
  }
  if (!found)
    throw InputError("unknown sweep parameter '" + spec.parameter + "' of " + base->Name() +
                     " (known: " + (known.empty() ? "none" : known) + ")");
  if (!std::isfinite(command.match_tol) || !(command.match_tol > 0.0))
    throw InputError("match tolerance must be a finite number > 0, got " +
                     ShortestNumber(command.match_tol));
  const DiscoveryOptions options = AttractorsOptions(command, *base);
  std::string gnuplot;
  if (!command.figure.empty()) {
    gnuplot = FindGnuplot(command.gnuplot);
    CheckWritableDirectory(command.figure);
  }
  // Every value's system first, so that a value the system refuses stops
  // the sweep before any simulation.
  const std::vector<double> values = SweepValues(spec);
  std::vector<SystemPtr> systems;
  for (double v : values) {
    SystemConfig config = command.system;
    config.params[spec.parameter] = v;
    try {
      systems.push_back(BuildSystem(config));
    } catch (const InputError& e) {
      throw InputError("--sweep " + spec.parameter + "=" + ShortestNumber(v) + ": " + e.what());
    }
  }

  const auto start = std::chrono::steady_clock::now();
  std::vector<SweepPoint> points(values.size());
  std::vector<AttractorSet> sets;
  for (size_t i = 0; i < values.size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    points[i].value = values[i];
    points[i].set = DiscoverAttractors(systems[i], options);
    sets.push_back(points[i].set);
    if (progress) {
      const double dt =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      *progress << "sweep " << spec.parameter << " " << i + 1 << "/" << values.size() << ": "
                << spec.parameter << "=" << ShortestNumber(values[i]) << ", "
                << points[i].set.attractors.size() << " attractor(s), "
                << points[i].set.undecided_samples << " undecided (" << Fmt("%.2f", dt) << " s)"
                << std::endl;
    }
  }
  const Continuation c = ContinueAttractors(sets, base->Forced(), command.match_tol);
  // Names from the branches; each value's attractors in branch order.
  for (size_t i = 0; i < points.size(); ++i) {
    SweepPoint& p = points[i];
    std::vector<size_t> order(p.set.attractors.size());
    for (size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return c.branch[i][a] < c.branch[i][b]; });
    std::vector<Attractor> sorted;
    for (size_t k : order) {
      sorted.push_back(p.set.attractors[k]);
      sorted.back().name = c.branches[c.branch[i][k]].name;
      p.branch.push_back(c.branch[i][k]);
    }
    p.set.attractors = std::move(sorted);
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::vector<std::string> vars = base->Variables();
  if (!command.figure.empty())
    DrawSweepFigure(command, gnuplot, spec.parameter, vars[0], points, c);

  if (command.json) {
    Json params = Json::object();
    for (const Param& p : base->Params())
      if (p.name != spec.parameter) params[p.name] = p.value;
    Json json_values = Json::array();
    for (const SweepPoint& p : points) {
      Json attractors = Json::array();
      for (const Attractor& a : p.set.attractors)
        attractors.push_back(AttractorJson(a, vars, p.set.discovery_samples));
      json_values.push_back(
          {{"value", p.value}, {"attractors", attractors}, {"undecided", p.set.undecided_samples}});
    }
    Json branches = Json::array();
    for (const Branch& b : c.branches)
      branches.push_back({{"name", b.name}, {"first", values[b.first]}, {"last", values[b.last]}});
    Json j = {{"system", base->Name()},      {"variables", vars},
              {"forced", base->Forced()},    {"params", params},
              {"parameter", spec.parameter}, {"samples", command.samples},
              {"seed", command.seed},        {"match_tol", command.match_tol},
              {"values", json_values},       {"branches", branches},
              {"wall_seconds", wall}};
    if (!command.figure.empty()) j["figure"] = command.figure;
    out << Dump(j);
    return;
  }

  out << "system " << base->Name() << ":";
  for (const Param& p : base->Params())
    if (p.name != spec.parameter) out << " " << p.name << "=" << ShortestNumber(p.value);
  out << "\nsweep " << spec.parameter << " from " << ShortestNumber(spec.lo) << " to "
      << ShortestNumber(spec.hi) << ", " << values.size() << " values, " << command.samples
      << " samples each (seed " << command.seed << "), wall time " << Fmt("%.2f", wall)
      << " s\nbranches:";
  for (size_t b = 0; b < c.branches.size(); ++b)
    out << (b ? "," : "") << " " << c.branches[b].name << " " << spec.parameter << " "
        << ShortestNumber(values[c.branches[b].first]) << ".."
        << ShortestNumber(values[c.branches[b].last]);
  out << (c.branches.empty() ? " none\n" : "\n");
  for (size_t i = 0; i < points.size(); ++i) {
    const SweepPoint& p = points[i];
    const int n = p.set.discovery_samples;
    out << "\n"
        << spec.parameter << " = " << ShortestNumber(p.value) << " (" << i + 1 << "/"
        << points.size() << "): " << p.set.attractors.size() << " attractor(s), "
        << p.set.undecided_samples << " undecided\n";
    if (p.set.attractors.empty()) continue;
    out << Printf("%-6s %6s", "name", "period");
    for (const auto& v : vars) out << Printf(" %10s", ("max|" + v + "|").c_str());
    out << "  basin fraction [95% CI]\n";
    for (const Attractor& a : p.set.attractors) {
      out << Printf("%-6s %6s", a.name.c_str(), PeriodText(a).c_str());
      for (double m : a.max_abs) out << Printf(" %10.6f", m);
      out << "  " << FractionText(a, n) << "\n";
    }
  }
  if (!command.figure.empty()) out << "\nwrote '" << command.figure << "'\n";
}

}  // namespace

void RunAttractors(const AttractorsCommand& command, std::ostream& out, std::ostream* progress) {
  if (!command.sweep.empty()) return RunAttractorsSweep(command, out, progress);
  if (!command.figure.empty())
    throw InputError("--figure draws a sweep: give --sweep NAME=LO:HI:N");
  SystemPtr system = Build(command.system);
  const DiscoveryOptions options = AttractorsOptions(command, *system);
  const auto start = std::chrono::steady_clock::now();
  const AttractorSet set = DiscoverAttractors(system, options);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const int n = set.discovery_samples;

  if (command.json) {
    Json params = Json::object();
    for (const Param& p : system->Params()) params[p.name] = p.value;
    const std::vector<std::string> vars = system->Variables();
    Json attractors = Json::array();
    for (const Attractor& a : set.attractors) attractors.push_back(AttractorJson(a, vars, n));
    out << Dump({{"system", system->Name()},
                 {"variables", vars},
                 {"forced", system->Forced()},
                 {"params", params},
                 {"attractors", attractors},
                 {"undecided", set.undecided_samples},
                 {"diverged", set.diverged_samples},
                 {"samples", n},
                 {"wall_seconds", wall}});
    return;
  }

  out << "system " << system->Name() << ":";
  for (const Param& p : system->Params()) out << " " << p.name << "=" << ShortestNumber(p.value);
  out << "\n"
      << set.attractors.size() << " attractor(s) from " << n << " samples (seed " << command.seed
      << "), " << set.undecided_samples << " undecided";
  if (set.diverged_samples > 0)
    out << " (" << set.diverged_samples << " diverged: no bounded attractor with these parameters)";
  out << ", wall time " << Fmt("%.2f", wall) << " s\n";
  // One row per point: name, period, the point (at phi = 0 if forced), then
  // on the first row max |value| per variable and the basin fraction.
  const std::vector<std::string> vars = system->Variables();
  const std::string at = system->Forced() ? "(phi=0)" : "";
  out << Printf("%-6s %6s", "name", "period");
  for (const auto& v : vars) out << Printf(" %12s", (v + at).c_str());
  for (const auto& v : vars) out << Printf(" %10s", ("max|" + v + "|").c_str());
  out << "  basin fraction [95% CI]\n";
  // A limit cycle: its first point, its period in time units.
  for (const Attractor& a : set.attractors) {
    const size_t rows = a.cycle_time > 0.0 ? 1 : a.points.size();
    for (size_t p = 0; p < rows; ++p) {
      out << (p == 0 ? Printf("%-6s %6s", a.name.c_str(), PeriodText(a).c_str())
                     : Printf("%-6s %6s", "", ""));
      for (double x : a.points[p]) out << Printf(" %12.6f", x);
      if (p == 0) {
        for (double m : a.max_abs) out << Printf(" %10.6f", m);
        out << "  " << FractionText(a, n);
      }
      out << "\n";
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

  const int od = system->ObsDim();
  std::string names;
  for (const Interval& c : system->DefaultDomain()) names += (names.empty() ? "" : " ") + c.name;
  Json json_labels = Json::array();
  auto flush = [&](std::vector<double>& obs, std::vector<int>& lines) {
    std::vector<Label> labels(lines.size());
    labeler.Label(obs, labels);
    for (size_t i = 0; i < labels.size(); ++i) {
      const std::string name = labels[i].attractor == kUndecided
                                   ? "undecided"
                                   : set.attractors[labels[i].attractor].name;
      if (command.json)
        json_labels.push_back({{"line", lines[i]}, {"name", name}, {"time", labels[i].time}});
      else
        out << name << " " << Fmt("%.6g", labels[i].time) << "\n";
    }
    out.flush();
  };

  ReadObservations(in, od, names, flush);
  if (command.json) {
    Json attractors = Json::array();
    for (const Attractor& a : set.attractors) attractors.push_back(a.name);
    out << Dump({{"system", system->Name()}, {"attractors", attractors}, {"labels", json_labels}});
  }
}

void RunEpisode(const EpisodeCommand& command, std::ostream& out) {
  if (!std::isfinite(command.action)) throw InputError("episode action must be finite");
  SystemPtr system = Build(command.system);
  const AttractorSet set = Discover(system, command.system);
  EpisodeConfig config = command.episode;
  if (!command.system.domain.empty()) config.domain = ResolveDomain(*system, command.system);
  config.from = set.Require(command.from, "initial");
  config.to = set.Require(command.to, "target");
  Validate(config, *system, set);
  LabelerOptions options;
  options.integrator = LabelerIntegrator(command.system.integrator);
  auto labeler = std::make_shared<GroundTruthLabeler>(system, set, options);
  Env env(system, labeler, config, command.system.integrator);

  std::vector<double> obs = env.Reset(command.seed);
  auto row = [&](int step, const std::vector<double>& o, const std::string& action,
                 const std::string& reward) {
    out << step << "," << ShortestNumber(step * config.dt);
    for (double v : o) out << "," << ShortestNumber(v);
    out << "," << action << "," << reward << "\n";
  };
  out << "step,t";
  for (const Interval& c : system->DefaultDomain()) out << "," << c.name;
  out << ",action,reward\n";
  row(0, obs, "", "");
  for (int step = 1;; ++step) {
    const Env::StepResult r = env.Step(command.action);
    row(step, r.obs, ShortestNumber(env.batch().applied_action(0)), ShortestNumber(r.reward));
    if (r.done) break;
  }
  EnvBatch& batch = env.batch();
  out << "# s0=";
  const auto s0 = batch.initial_state(0);
  for (size_t j = 0; j < s0.size(); ++j) out << (j ? "," : "") << ShortestNumber(s0[j]);
  out << " phase1=" << ShortestNumber(batch.phase1_duration(0)) << "\n";
  out << "# reached=" << (batch.reached(0) ? 1 : 0) << " steps=" << batch.steps(0)
      << " return=" << ShortestNumber(batch.episode_return(0)) << "\n";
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
    out << Dump({{"file", command.path},
                 {"classifier", model.classifier_kind()},
                 {"grid", SizesText(grid)},
                 {"seed", command.seed},
                 {"random", AccuracyJson(r.random)},
                 {"boundary", AccuracyJson(r.boundary)},
                 {"latency_ns", r.latency_ns},
                 {"built",
                  {{"accuracy_random", model.accuracy_random()},
                   {"accuracy_boundary", model.accuracy_boundary()},
                   {"latency_ns", model.latency_ns()}}}});
    return;
  }
  out << "model '" << command.path << "': classifier " << model.classifier_kind() << ", grid "
      << SizesText(grid) << ", seed " << command.seed << "\n"
      << "accuracy random   " << AccuracyText(r.random) << "\n"
      << "accuracy boundary " << AccuracyText(r.boundary) << "\n"
      << "latency " << Fmt("%.1f", r.latency_ns) << " ns per query\n";
}

void RunBasinsInfo(const BasinsInfoCommand& command, std::ostream& out) {
  const pb::BasinModel model = LoadBasinModel(command.path, nullptr);
  SystemPtr system = SystemFromProto(model.system());
  const GridSpec grid = GridFromProto(model.grid());
  const bool adaptive = ParseClassifierKind(model.classifier_kind()) == ClassifierKind::kAdaptive;
  const pb::AdaptiveModel& a = model.adaptive();
  uint64_t labels = a.labels_used();
  int correct = static_cast<int>(a.held_out_correct()), n = static_cast<int>(a.held_out());
  if (!adaptive) {
    labels = GridPoints(grid) + static_cast<uint64_t>(model.refined_points_size());
    n = static_cast<int>(model.samples_random());
    correct = static_cast<int>(std::lround(model.accuracy_random() * n));
  }
  const ProportionInterval ci = WilsonInterval(correct, n);
  const double estimate = n > 0 ? static_cast<double>(correct) / n : 0.0;
  nlohmann::json names = nlohmann::json::array();
  for (const pb::Attractor& at : model.attractors()) names.push_back(at.name());
  std::string variables;
  for (const Interval& d : grid.domain) variables += (variables.empty() ? "" : " ") + d.name;
  if (command.json) {
    nlohmann::json j = {{"file", command.path},
                        {"system", model.system().name()},
                        {"classifier", model.classifier_kind()},
                        {"dimension", grid.domain.size()},
                        {"attractors", names},
                        {"labels_used", labels},
                        {"estimated_accuracy", estimate},
                        {"estimated_accuracy_ci95", {ci.lo, ci.hi}},
                        {"estimate_from", adaptive ? "held-out states" : "build-time random states"},
                        {"built",
                         {{"accuracy_random", model.accuracy_random()},
                          {"accuracy_boundary", model.accuracy_boundary()},
                          {"latency_ns", model.latency_ns()}}}};
    if (adaptive) {
      j["path_points"] = a.path_points();
      j["reached_target"] = a.reached_target();
      j["target_accuracy"] = a.spec().target_accuracy();
      j["max_labels"] = a.spec().max_labels();
      j["build_seconds"] = a.build_seconds();
      nlohmann::json rounds = nlohmann::json::array();
      for (const pb::AdaptiveRound& r : a.rounds())
        rounds.push_back({{"labels", r.labels()},
                          {"held_out_accuracy",
                           r.held_out() > 0 ? static_cast<double>(r.correct()) / r.held_out() : 0.0}});
      j["rounds"] = rounds;
    }
    out << Dump(j);
    return;
  }
  out << "model '" << command.path << "': system " << model.system().name() << ", classifier "
      << model.classifier_kind() << ", dimension " << grid.domain.size() << " (" << variables
      << "), attractors";
  for (const auto& name : names) out << " " << name.get<std::string>();
  out << "\nlabels used " << labels;
  if (adaptive) out << " (and " << a.path_points() << " states on their trajectories)";
  out << "\nestimated accuracy " << Fmt("%.4f", estimate) << " (" << correct << "/" << n
      << ", 95% CI [" << Fmt("%.4f", ci.lo) << ", " << Fmt("%.4f", ci.hi) << "], "
      << (adaptive ? "held-out states" : "build-time random states") << ")\n"
      << "built: accuracy random " << Fmt("%.4f", model.accuracy_random()) << ", boundary "
      << Fmt("%.4f", model.accuracy_boundary()) << ", latency " << Fmt("%.1f", model.latency_ns())
      << " ns\n";
}

void RunBasinsClassify(const BasinsClassifyCommand& command, std::istream& in, std::ostream& out) {
  SystemPtr system = Build(command.system);
  const pb::SystemSpec expected = ToProto(*system, system->DefaultDomain());
  const pb::BasinModel model = LoadBasinModel(command.path, &expected);
  std::unique_ptr<BasinClassifier> classifier = MakeClassifier(model);
  const AttractorSet& set = classifier->attractors();
  std::string names;
  for (const Interval& c : system->DefaultDomain()) names += (names.empty() ? "" : " ") + c.name;
  ReadObservations(in, system->ObsDim(), names,
                   [&](std::vector<double>& obs, std::vector<int>& lines) {
                     std::vector<int> labels(lines.size());
                     classifier->Classify(obs, labels);
                     for (int l : labels)
                       out << (l == kUndecided ? "undecided" : set.attractors[l].name) << "\n";
                     out.flush();
                   });
}

namespace {

// "4,481"
std::string GroupedCount(long long n) {
  std::string digits = std::to_string(n), s;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) s += ',';
    s += digits[i];
  }
  return s;
}

}  // namespace

void RunExport(const ExportCommand& command, std::ostream& out) {
  const auto start = std::chrono::steady_clock::now();
  if (command.format != "onnx" && command.format != "c-header")
    throw InputError("unknown export format '" + command.format + "' (known: onnx, c-header)");
  const std::optional<double> bound = command.bound ? command.bound : PolicyFileBound(command.path);
  if (!bound)
    throw InputError("no --bound given and policy file '" + command.path +
                     "' is not named policy-F<bound>.pb");
  if (!std::isfinite(*bound) || *bound <= 0)
    throw InputError("export bound must be finite and > 0, got " + Fmt("%g", *bound));
  std::error_code ec;
  if (!command.force && std::filesystem::exists(command.out_path, ec))
    throw InputError("'" + command.out_path + "' exists; pass --force to overwrite it");

  const SystemPtr system = Build(command.system);
  const Domain domain = ResolveDomain(*system, command.system);
  const MlpPolicy policy = LoadPolicyFor(command.path, *system, domain);
  const PolicyExport p{policy.network(), domain, *bound, system->Name(), command.path};
  WriteFileAtomically(command.out_path, command.format == "onnx" ? OnnxModel(p) : CHeader(p));

  std::string names;
  for (const Interval& c : domain) names += (names.empty() ? "" : ",") + c.name;
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  out << "wrote " << command.out_path << ": " << command.format << ", "
      << GroupedCount(policy.network().num_params()) << " parameters, obs [" << names
      << "], F=" << ShortestNumber(*bound) << ", " << Fmt("%.1f", ms) << " ms\n";
}

}  // namespace attractor
