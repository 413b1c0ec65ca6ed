#include "evaluator/robustness.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <ostream>
#include <sstream>

#include "common/atomic_file.h"
#include "common/basins/build.h"
#include "common/basins/reward_basins.h"
#include "common/errors.h"
#include "common/format.h"
#include "common/labeler.h"
#include "common/policy/mlp_policy.h"
#include "common/rollout/evaluation.h"
#include "evaluator/attractor_sweep.h"
#include "evaluator/gnuplot.h"

namespace attractor {
namespace {

namespace fs = std::filesystem;

double Norm(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s);
}

// The plant of a "parameter" condition: its system, attractors and labeler,
// and the matched indices of the run's initial and target attractors.
struct Plant {
  SystemPtr system;
  double value = 0.0;
  std::unique_ptr<GroundTruthLabeler> truth;
  int to = -1;
  std::string note;
};

// initial, target: the model's attractors of the run (as discovered now,
// with every variable's max |value|, which older model files lack).
Plant MakePlant(const SystemConfig& base, const DynamicalSystem& model, const Attractor& initial,
                const Attractor& target, const EpisodeConfig& ep, const RobustnessCondition& c,
                const LabelerOptions& labeler) {
  Plant p;
  double nominal = 0.0;
  for (const Param& q : model.Params())
    if (q.name == c.parameter) nominal = q.value;
  p.value = nominal * c.value;
  SystemConfig config = base;
  config.params[c.parameter] = p.value;
  try {
    p.system = BuildSystem(config);
  } catch (const InputError& e) {
    p.note = std::string("the system refuses it: ") + e.what();
    return p;
  }
  DiscoveryOptions options;
  options.domain = ep.domain;
  options.integrator = base.integrator;
  const AttractorSet plant = DiscoverAttractors(p.system, options);
  const int from = MatchAttractor(initial, plant);
  const int to = MatchAttractor(target, plant);
  if (to < 0) {
    p.note = "plant has no attractor like " + target.name;
  } else if (from == to) {
    p.note = "plant's " + initial.name + " and " + target.name + " are one attractor";
  } else {
    // Without the initial attractor every state may end on the target's
    // continuation: verified, but no switch.
    if (from < 0) p.note = "plant has no attractor like " + initial.name;
    p.to = to;
  }
  if (!plant.attractors.empty())
    p.truth = std::make_unique<GroundTruthLabeler>(p.system, plant, labeler);
  return p;
}

RobustnessRow RowOf(double bound, const RobustnessCondition& c, const EvalResult& r) {
  RobustnessRow row;
  row.bound = bound;
  row.perturbation = c.perturbation;
  row.parameter = c.parameter;
  row.value = c.value;
  row.rollouts = r.rollouts;
  row.success = r.success;
  row.verified_success = r.verified_success;
  if (r.rollouts > 0) {
    const ProportionInterval ci =
        WilsonInterval(static_cast<int>(std::lround(r.verified_success * r.rollouts)), r.rollouts);
    // The interval holds the value (Wilson's rounds 1 to 0.9999999999999999).
    row.verified_lo = std::min(ci.lo, r.verified_success);
    row.verified_hi = std::max(ci.hi, r.verified_success);
  }
  row.mean_control_time = r.mean_control_time;
  row.mean_impulse = r.mean_impulse;
  return row;
}

// robustness.png: per stage, verified success (95% interval) and classifier
// success against the condition, the nominal value as a line.
void Figure(const RobustnessCommand& command, const std::string& gnuplot,
            const RobustnessReport& report, const std::vector<double>& bounds,
            const std::vector<RobustnessCondition>& conditions) {
  TempDir tmp;
  const std::string png = RunFile(command.run_dir, "robustness.png");
  const std::string png_tmp = png + ".tmp." + std::to_string(getpid()) + ".png";
  std::ostringstream gp;
  gp << "set terminal pngcairo size " << std::max(900, 34 * static_cast<int>(conditions.size()))
     << "," << 300 * bounds.size() + 60 << " font 'sans,9'\nset output " << GnuplotQuoted(png_tmp)
     << "\nset multiplot layout " << bounds.size() << ",1 title "
     << GnuplotQuoted(report.algo + " " + report.from + " -> " + report.to + ", " + report.system +
                      ": success under perturbations (" + std::to_string(report.rollouts) +
                      " rollouts each)")
     << "\nset grid ytics\nset yrange [0:1.05]\nset xtics rotate by -40 left\n"
     << "set ylabel 'success'\nset key below horizontal\nset bmargin 7\n";
  for (size_t b = 0; b < bounds.size(); ++b) {
    std::ostringstream d;
    double nominal = 0.0;
    int k = 0;
    for (const auto& r : report.rows) {
      if (r.bound != bounds[b]) continue;
      if (r.perturbation == "nominal") nominal = r.verified_success;
      d << k << ' ' << r.verified_success << ' ' << r.verified_lo << ' ' << r.verified_hi << ' '
        << r.success << " \"" << conditions[k].Label() << (r.note.empty() ? "" : " (!)") << "\"\n";
      ++k;
    }
    const std::string file = tmp / ("stage" + std::to_string(b) + ".dat");
    WriteFileAtomically(file, d.str());
    gp << "set title " << GnuplotQuoted("F = " + Printf("%g", bounds[b]))
       << "\nset xrange [-0.7:" << k - 0.3 << "]\nplot " << nominal
       << " with lines dt 2 lc rgb '#888888' title 'nominal verified', " << GnuplotQuoted(file)
       << " using 1:2:3:4:xtic(6) with yerrorbars pt 7 ps 0.8 lc rgb '#4477aa' title "
          "'verified (95% interval)', "
       << GnuplotQuoted(file)
       << " using 1:5 with points pt 6 ps 0.9 lc rgb '#ee6677' title 'classifier'\n";
  }
  gp << "unset multiplot\nset output\n";
  RunGnuplot(gnuplot, gp.str(), tmp, png_tmp, png);
}

std::string Table(const RobustnessReport& report, const std::vector<double>& bounds,
                  const std::vector<RobustnessCondition>& conditions) {
  std::ostringstream t;
  t << "verified success (classifier) of each stage's final policy, " << report.rollouts
    << " rollouts each; " << report.algo << " " << report.from << " -> " << report.to << "\n";
  t << Printf("%-22s", "perturbation");
  for (double b : bounds) t << Printf("  %-13s", ("F = " + Printf("%g", b)).c_str());
  t << "\n";
  for (size_t k = 0; k < conditions.size(); ++k) {
    t << Printf("%-22s", conditions[k].Label().c_str());
    std::string note;
    for (double b : bounds)
      for (const auto& r : report.rows)
        if (r.bound == b && r.perturbation == conditions[k].perturbation &&
            r.parameter == conditions[k].parameter && r.value == conditions[k].value) {
          t << Printf("  %.2f (%.2f)  ", r.verified_success, r.success);
          if (!r.note.empty()) note = r.note;
        }
    if (!note.empty()) t << "  " << note;
    t << "\n";
  }
  return t.str();
}

}  // namespace

std::string RobustnessCondition::Label() const {
  if (perturbation == "nominal") return "nominal";
  if (perturbation == "parameter") return parameter + " x" + Printf("%g", value);
  if (perturbation == "obs_noise") return "obs noise " + Printf("%g", 100 * value) + "%";
  if (perturbation == "action_delay")
    return "delay " + Printf("%g", value) + (value == 1 ? " step" : " steps");
  if (perturbation == "actuator_gain") return "gain " + Printf("%g", value);
  return perturbation;
}

std::vector<RobustnessCondition> RobustnessConditions(const std::vector<Param>& params,
                                                      const std::vector<double>& scales) {
  std::vector<RobustnessCondition> c = {{"nominal", "", 1.0}};
  for (const Param& p : params)
    for (double s : scales) c.push_back({"parameter", p.name, s});
  for (double s : {0.01, 0.05, 0.10}) c.push_back({"obs_noise", "", s});
  c.push_back({"action_delay", "", 1.0});
  for (double g : {0.8, 1.2}) c.push_back({"actuator_gain", "", g});
  return c;
}

EpisodeConfig PerturbedEpisode(const EpisodeConfig& episode, const RobustnessCondition& c) {
  EpisodeConfig ep = episode;
  if (c.perturbation == "obs_noise") ep.perturbation.obs_noise = c.value;
  if (c.perturbation == "action_delay") ep.perturbation.action_delay = static_cast<int>(c.value);
  if (c.perturbation == "actuator_gain") ep.perturbation.actuator_gain = c.value;
  return ep;
}

int MatchAttractor(const Attractor& a, const AttractorSet& plant, double match_tol) {
  int best = -1;
  double best_d = 0.0;
  for (size_t i = 0; i < plant.attractors.size(); ++i) {
    const Attractor& b = plant.attractors[i];
    if (a.points.empty() || b.points.empty() || a.points[0].size() != b.points[0].size()) continue;
    const bool a_cycle = a.cycle_time > 0.0, b_cycle = b.cycle_time > 0.0;
    if (a_cycle != b_cycle) continue;  // autonomous: a fixed point is no limit cycle
    const double d = AttractorDistance(a, b);
    const double scale = std::max({1.0, Norm(a.max_abs), Norm(b.max_abs)});
    if (d <= match_tol * scale && (best < 0 || d < best_d)) {
      best = static_cast<int>(i);
      best_d = d;
    }
  }
  return best;
}

void RunRobustness(const RobustnessCommand& command, std::ostream& out, std::ostream* progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (command.rollouts < 1) throw InputError("--rollouts must be >= 1");
  if (command.param_scales.empty()) throw InputError("--param-scales must list a factor");
  for (double s : command.param_scales)
    if (!std::isfinite(s) || !(s > 0.0))
      throw InputError("--param-scales: " + Printf("%g", s) + " is not a finite number > 0");
  const std::string& dir = command.run_dir;
  if (!fs::is_directory(dir)) throw InputError("run directory '" + dir + "' does not exist");
  CheckNoRobustness(dir);
  CheckRunDirectoryWritable(dir);  // before the measurement
  const std::string gnuplot = FindGnuplot(command.gnuplot);
  const RunConfig run = ReadRunConfig(RunFile(dir, "config.toml"));
  SystemPtr system = BuildSystem(command.system);
  RewardBasins basins = PrepareRewardBasins(command.system, command.basin_model);
  const AttractorSet& set = basins.classifier->attractors();
  EpisodeConfig ep;
  ep.from = set.Find(run.from);
  ep.to = set.Find(run.to);
  if (ep.from < 0 || ep.to < 0)
    throw InputError("config.toml names attractors " + run.from + ", " + run.to +
                     " (the model has " + set.Names() + ")");
  ep.domain = ResolveDomain(*system, command.system);
  ep.constraints = run.constraints;
  ep.t1 = run.t1;
  ep.t2 = run.t2;
  ep.success_reward = run.success_reward;
  ep.reward = run.reward;
  std::shared_ptr<BasinClassifier> reward = basins.For(run.reward);

  // The stages with a policy file, in curriculum order.
  std::vector<double> bounds;
  std::vector<MlpPolicy> policies;
  for (double b : run.bounds) {
    const std::string pf = RunFile(dir, PolicyFileName(b));
    if (!fs::exists(pf)) continue;
    policies.push_back(LoadPolicyFor(pf, *system, ep.domain));
    bounds.push_back(b);
  }
  if (bounds.empty())
    throw InputError("'" + dir + "' holds no policy file (policy-F<bound>.pb) of its bounds");

  const std::vector<RobustnessCondition> conditions =
      RobustnessConditions(system->Params(), command.param_scales);
  RobustnessReport report;
  report.system = system->Name();
  report.algo = run.algo;
  report.from = run.from;
  report.to = run.to;
  report.rollouts = command.rollouts;
  report.seed = command.seed;
  EvalConfig eval;
  eval.rollouts = command.rollouts;
  eval.seed = command.seed;
  // The run's attractors for matching a plant's: the model's, as discovery
  // finds them now (a model file may lack max |value| of every variable).
  std::vector<Attractor> reference = {set.attractors[ep.from], set.attractors[ep.to]};
  {
    DiscoveryOptions options;
    options.domain = ep.domain;
    options.integrator = command.system.integrator;
    const AttractorSet now = DiscoverAttractors(system, options);
    for (Attractor& a : reference)
      if (const int i = MatchAttractor(a, now); i >= 0 && now.attractors[i].name == a.name)
        a = now.attractors[i];
  }
  // Rows in stage order, then condition order.
  std::vector<std::vector<RobustnessRow>> rows(bounds.size());
  for (const RobustnessCondition& c : conditions) {
    if (progress) *progress << "[robustness] " << c.Label() << std::flush;
    SystemPtr plant = system;
    GroundTruthLabeler* truth = basins.truth.get();
    EvalConfig e = eval;
    Plant p;
    if (c.perturbation == "parameter") {
      p = MakePlant(command.system, *system, reference[0], reference[1], ep, c, basins.labeler);
      plant = p.system;
      truth = p.truth.get();
      e.verify_target = p.to >= 0 ? p.to : -2;
    }
    for (size_t b = 0; b < bounds.size(); ++b) {
      EpisodeConfig pe = PerturbedEpisode(ep, c);
      pe.bound = bounds[b];
      RobustnessRow row;
      if (plant && truth) {
        row = RowOf(bounds[b], c,
                    Evaluate(policies[b], plant, reward, *truth, pe, e, command.system.integrator));
      } else {
        row = RowOf(bounds[b], c, EvalResult{});
        row.rollouts = 0;
      }
      row.plant_value = p.value;
      row.note = p.note;
      rows[b].push_back(row);
      if (progress) *progress << Printf("  F=%g: %.2f", bounds[b], row.verified_success);
    }
    if (progress) *progress << (p.note.empty() ? "" : "  (" + p.note + ")") << "\n";
  }
  for (auto& stage : rows) report.rows.insert(report.rows.end(), stage.begin(), stage.end());
  report.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WriteRobustness(dir, report);
  Figure(command, gnuplot, report, bounds, conditions);
  if (command.json)
    out << RobustnessJson(report);
  else
    out << Table(report, bounds, conditions) << "wrote " << RunFile(dir, "robustness.csv") << ", "
        << RunFile(dir, "robustness.json") << ", " << RunFile(dir, "robustness.png") << " ("
        << Printf("%.0f", report.wall_seconds) << " s)\n";
}

}  // namespace attractor
