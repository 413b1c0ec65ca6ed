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

#include "common/attractors.h"
#include "common/errors.h"
#include "common/labeler.h"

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
  options.integrator = command.system.integrator;
  Validate(options);
  const AttractorSet set = Discover(system, command.system);
  GroundTruthLabeler labeler(system, set, options);

  const int od = system->Dim() + 1;
  std::string names;
  for (const Interval& c : system->DefaultDomain()) names += (names.empty() ? "" : " ") + c.name;
  std::vector<double> obs;
  std::vector<int> lines;
  bool first = true;
  auto flush = [&] {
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
    obs.clear();
    lines.clear();
  };

  if (command.json) {
    out << "{\"system\":" << JsonString(system->Name()) << ",\"attractors\":[";
    for (size_t i = 0; i < set.attractors.size(); ++i)
      out << (i ? "," : "") << JsonString(set.attractors[i].name);
    out << "],\"labels\":[";
  }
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
    if (lines.size() >= 4096) flush();
  }
  flush();
  if (command.json) out << "]}\n";
}

void RunEpisode(const EpisodeCommand& command, std::ostream& out) {
  if (!std::isfinite(command.action)) throw InputError("episode action must be finite");
  SystemPtr system = Build(command.system);
  const AttractorSet set = Discover(system, command.system);
  EpisodeConfig config = command.episode;
  config.from = set.Find(command.from);
  config.to = set.Find(command.to);
  if (config.from < 0)
    throw InputError("unknown initial attractor '" + command.from + "' (known: " + set.Names() +
                     ")");
  if (config.to < 0)
    throw InputError("unknown target attractor '" + command.to + "' (known: " + set.Names() + ")");
  Validate(config, *system, set);
  LabelerOptions options;
  options.integrator = command.system.integrator;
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

}  // namespace attractor
