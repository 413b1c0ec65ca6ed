#include "evaluator/run_report.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <ostream>
#include <sstream>
#include <vector>

#include "common/atomic_file.h"
#include "common/basins/build.h"
#include "common/basins/reward_basins.h"
#include "common/episode.h"
#include "common/errors.h"
#include "common/integrator.h"
#include "common/policy/mlp_policy.h"
#include "common/policy/network_proto.h"
#include "common/run/run_dir.h"
#include "common/systems.h"
#include "evaluator/gnuplot.h"
#include "evaluator/switch_replay.h"

namespace attractor {
namespace {

namespace fs = std::filesystem;

std::string Fmt(double v, int digits = 2) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

// The run's algorithm, direction, reward setting and constraints.
struct RunIdentity {
  std::string algo, from, to, reward;
  Constraints constraints;
  double t1 = EpisodeConfig{}.t1, t2 = EpisodeConfig{}.t2;  // episode lengths
  double success_reward = EpisodeConfig{}.success_reward;
};

// The command's identity of the run, else (no algo given) config.toml's; the
// constraints and episode lengths are config.toml's whenever it exists.
RunIdentity IdentityOf(const ReportCommand& command, const fs::path& dir) {
  RunIdentity id{command.algo, command.from, command.to, command.reward, {}};
  // Without --algo config.toml is required (ReadRunConfig says so when missing).
  if (!id.algo.empty() && !fs::exists(dir / "config.toml")) return id;
  const RunConfig run = ReadRunConfig((dir / "config.toml").string());
  id.constraints = run.constraints;
  id.t1 = run.t1;
  id.t2 = run.t2;
  id.success_reward = run.success_reward;
  if (id.algo.empty()) {
    id.algo = run.algo;
    id.from = run.from;
    id.to = run.to;
    id.reward = run.reward;
  }
  return id;
}

// A stage of the run: its bound, final evaluation and first episode with 90%
// verified success (-1: never).
struct Stage {
  double bound;
  CurveRow last;
  int to90 = -1;
  double steps_at_start = 0;
};

// Stage summaries from the curve.
std::vector<Stage> StagesOf(const std::vector<CurveRow>& rows) {
  std::vector<Stage> stages;
  double prev_steps = 0;
  for (const auto& r : rows) {
    if (stages.empty() || stages.back().last.stage != r.stage)
      stages.push_back({r.bound, r, -1, prev_steps});
    auto& s = stages.back();
    s.last = r;
    if (s.to90 < 0 && r.verified >= 0.9) s.to90 = r.episode;
    prev_steps = r.env_steps;
  }
  return stages;
}

// The bounds of the stages, ", "-separated.
std::string BoundList(const std::vector<Stage>& stages) {
  std::string b;
  for (const auto& s : stages) b += (b.empty() ? "" : ", ") + Fmt(s.bound, 0);
  return b;
}

// Gnuplot arrows at the stage boundaries (on the episode axis).
std::string StageArrows(const std::vector<Stage>& stages) {
  std::ostringstream gp;
  for (size_t i = 1; i < stages.size(); ++i) {
    gp << "set arrow " << i << " from "
       << stages[i].last.global_episode - stages[i].last.episode + 0.5 << ", graph 0 to "
       << stages[i].last.global_episode - stages[i].last.episode + 0.5
       << ", graph 1 nohead dt 2 lc rgb '#888888'\n";
  }
  return gp.str();
}

// learning_curve.png: success and return against episode and against
// training samples; returns its path.
std::string LearningCurveFigure(const std::string& gnuplot, const TempDir& tmp, const fs::path& dir,
                                const std::vector<CurveRow>& rows, const std::vector<Stage>& stages,
                                const RunIdentity& id) {
  // Learning curve data: one block per stage (gnuplot's "index").
  {
    std::ostringstream d;
    for (const auto& r : rows)
      d << r.global_episode << ' ' << r.env_steps << ' ' << r.success << ' ' << r.verified << ' '
        << r.ret << ' ' << r.ret_std << '\n';
    WriteFileAtomically(tmp / "curve.dat", d.str());
  }
  const std::string curve_png = (dir / "learning_curve.png").string();
  const std::string curve_tmp = curve_png + ".tmp." + std::to_string(getpid()) + ".png";
  std::ostringstream gp;
  const std::string data = GnuplotQuoted(tmp / "curve.dat");
  gp << "set terminal pngcairo size 1100,800 font 'sans,10'\nset output "
     << GnuplotQuoted(curve_tmp) << "\nset multiplot layout 2,2 title "
     << GnuplotQuoted(id.algo + " " + id.from + " -> " + id.to + ": bounds " + BoundList(stages))
     << "\nset grid\nset key bottom right\n";
  gp << StageArrows(stages);
  gp << "set xlabel 'episode'\nset ylabel 'success rate'\nset yrange [0:1.05]\n"
     << "plot " << data << " using 1:3 with lines lw 1.5 title 'success (classifier)', " << data
     << " using 1:4 with lines lw 1.5 title 'verified (ground truth)'\n";
  gp << "unset arrow\nset xlabel 'training samples (control steps)'\n"
     << "plot " << data << " using 2:3 with lines lw 1.5 title 'success (classifier)', " << data
     << " using 2:4 with lines lw 1.5 title 'verified (ground truth)'\n";
  gp << StageArrows(stages);
  gp << "set xlabel 'episode'\nset ylabel 'return'\nset autoscale y\n"
     << "plot " << data << " using 1:($5-$6):($5+$6) with filledcurves fc rgb '#cccccc' "
     << "title 'mean +- std', " << data << " using 1:5 with lines lw 1.5 title 'mean return'\n";
  gp << "unset arrow\nset xlabel 'training samples (control steps)'\n"
     << "plot " << data << " using 2:($5-$6):($5+$6) with filledcurves fc rgb '#cccccc' "
     << "title 'mean +- std', " << data << " using 2:5 with lines lw 1.5 title 'mean return'\n"
     << "unset multiplot\nset output\n";
  RunGnuplot(gnuplot, gp.str(), tmp, curve_tmp, curve_png);
  return curve_png;
}

// The switch episodes of the run, but their bound; throws InputError when the
// model lacks the run's attractors.
EpisodeConfig SwitchEpisode(const AttractorSet& set, const RunIdentity& id,
                            const DynamicalSystem& system, const SystemConfig& config) {
  EpisodeConfig ep;
  ep.from = set.Find(id.from);
  ep.to = set.Find(id.to);
  if (ep.from < 0 || ep.to < 0)
    throw InputError("config.toml names attractors " + id.from + ", " + id.to + " (model has " +
                     set.Names() + ")");
  ep.domain = ResolveDomain(system, config);
  ep.constraints = id.constraints;
  ep.t1 = id.t1;
  ep.t2 = id.t2;
  ep.success_reward = id.success_reward;
  return ep;
}

// The policy of a policy file; throws InputError when it does not parse.
MlpPolicy ReadPolicy(const fs::path& pf, const ObservationScaler& scaler) {
  pb::NetworkParams params;
  {
    std::ifstream in(pf, std::ios::binary);
    if (!params.ParseFromIstream(&in)) throw InputError("'" + pf.string() + "' does not parse");
  }
  return MlpPolicy(MlpFromProto(params), scaler);
}

// Panel i of switch.png, the switch at bound: writes its data file and
// appends its samples to csv; returns its gnuplot commands.
std::string SwitchPanel(const TempDir& tmp, size_t i, double bound, const std::string& variable,
                        const std::vector<SwitchSample>& trace, std::ostringstream& csv) {
  std::ostringstream d;
  double c0 = -1, c1 = -1;
  for (const auto& s : trace) {
    d << s.t << ' ' << s.x() << ' ' << s.action << '\n';
    csv << i << ',' << bound << ',' << s.t;
    for (double v : s.obs) csv << ',' << v;
    csv << ',' << s.action << ',' << s.phase << '\n';
    if (s.phase == 2 && c0 < 0) c0 = s.t - 0.05;
    if (s.phase == 2) c1 = s.t;
  }
  const std::string file = tmp / ("switch" + std::to_string(i) + ".dat");
  WriteFileAtomically(file, d.str());
  std::ostringstream sgp;
  sgp << "set title "
      << GnuplotQuoted("F = " + Fmt(bound, 0) + ": control " + Fmt(std::max(0.0, c1 - c0)) +
                       " time units")
      << "\nset xlabel 't'\nset ylabel " << GnuplotQuoted(variable)
      << "\nset y2label 'action'\nset y2tics\nset ytics "
         "nomirror\n"
      << "set y2range [" << -1.2 * bound << ":" << 1.2 * bound << "]\n"
      << "set object 1 rect from " << c0 << ", graph 0 to " << c1
      << ", graph 1 fc rgb '#ffe0b0' fs solid 0.6 behind\n"
      << "plot " << GnuplotQuoted(file) << " using 1:2 with lines lw 1.2 lc rgb '#4477aa' title "
      << GnuplotQuoted(variable) << ", " << GnuplotQuoted(file)
      << " using 1:3 axes x1y2 with steps lw 1 lc rgb '#ee6677' "
      << "title 'action (shaded: control)'\nunset object 1\n";
  return sgp.str();
}

// switch.png and switch.csv: one switch per stage with a policy file, replayed
// with the reward basin model; returns the number drawn (0: nothing written).
int SwitchFigure(const ReportCommand& command, const std::string& gnuplot, const TempDir& tmp,
                 const fs::path& dir, const std::vector<Stage>& stages, const RunIdentity& id) {
  SystemPtr system = BuildSystem(command.system);
  RewardBasins basins = PrepareRewardBasins(command.system, command.basin_model);
  EpisodeConfig ep = SwitchEpisode(basins.classifier->attractors(), id, *system, command.system);
  const ObservationScaler scaler(ep.domain);
  std::ostringstream csv, sgp;
  // Header: the observation's coordinates by name (x,v,phi for Duffing).
  csv << "stage,bound,t";
  for (const Interval& c : ep.domain) csv << ',' << c.name;
  csv << ",action,phase\n";
  const std::string switch_png = (dir / "switch.png").string();
  const std::string switch_tmp = switch_png + ".tmp." + std::to_string(getpid()) + ".png";
  sgp << "set terminal pngcairo size 1100," << 330 * stages.size() << " font 'sans,10'\nset output "
      << GnuplotQuoted(switch_tmp) << "\nset multiplot layout " << stages.size() << ",1 title "
      << GnuplotQuoted(id.algo + " " + id.from + " -> " + id.to) << "\nset grid\n";
  int drawn = 0;
  for (size_t i = 0; i < stages.size(); ++i) {
    std::ostringstream name;
    name << "policy-F" << stages[i].bound << ".pb";
    const fs::path pf = dir / name.str();
    if (!fs::exists(pf)) continue;
    const MlpPolicy policy = ReadPolicy(pf, scaler);
    ep.bound = stages[i].bound;
    const auto trace = SimulateSwitch(system, *basins.For(id.reward), policy, ep, command.seed,
                                      command.system.integrator);
    sgp << SwitchPanel(tmp, i, ep.bound, system->Variables()[0], trace, csv);
    ++drawn;
  }
  sgp << "unset multiplot\nset output\n";
  if (drawn > 0) {
    RunGnuplot(gnuplot, sgp.str(), tmp, switch_tmp, switch_png);
    WriteFileAtomically((dir / "switch.csv").string(), csv.str());
  }
  return drawn;
}

// How the run ended, from its summary.json (": completed", ": failed
// (reason)"); empty when the file is absent or does not say.
std::string EndOf(const fs::path& dir) {
  const fs::path summary = dir / "summary.json";
  if (!fs::exists(summary)) return "";
  const RunSummary s = ReadSummary(summary.string());
  if (s.status.empty()) return "";
  return ": " + s.status + (s.reason.empty() ? "" : " (" + s.reason + ")");
}

// report.md: how the run ended (first line), the stage table and the figures
// (switch.png if drawn).
std::string ReportMd(const RunIdentity& id, const std::vector<Stage>& stages, bool switch_drawn,
                     const std::string& end) {
  std::ostringstream md;
  md << "# " << id.algo << " " << id.from << " -> " << id.to << end << "\n\n"
     << "| bound | success | verified | episodes | episodes to 90% verified | samples | "
        "control time | impulse |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& s : stages)
    md << "| " << s.bound << " | " << Fmt(s.last.success) << " | " << Fmt(s.last.verified) << " | "
       << s.last.episode << " | " << (s.to90 < 0 ? std::string("never") : std::to_string(s.to90))
       << " | " << static_cast<long>(s.last.env_steps - s.steps_at_start) << " | "
       << Fmt(s.last.time) << " | " << Fmt(s.last.impulse) << " |\n";
  md << "\nSuccess: the reward classifier said the target basin was reached; verified: the "
        "ground truth agrees. Final evaluation of each stage.\n\n"
     << "![learning curve](learning_curve.png)\n\n";
  if (switch_drawn) md << "![controlled switch](switch.png)\n";
  return md.str();
}

}  // namespace

SwitchStart DrawSwitchStart(SystemPtr system, BasinClassifier& basins, const EpisodeConfig& ep,
                            uint64_t seed, const IntegratorOptions& integ) {
  std::shared_ptr<BasinClassifier> shared(&basins, [](BasinClassifier*) {});
  EnvBatch env(system, shared, ep, 1, integ);
  const uint64_t seeds[1] = {seed};
  env.Reset(seeds);
  const auto s0 = env.initial_state(0);
  return {std::vector<double>(s0.begin(), s0.end()), env.phase1_duration(0)};
}

SwitchTrace SimulateSwitch(SystemPtr system, BasinClassifier& basins, const MlpPolicy& policy,
                           const EpisodeConfig& ep, const SwitchStart& start,
                           const IntegratorOptions& integ, double t0, double free_time) {
  const double omega = system->ForcingFrequency();
  const int dim = system->Dim();
  BatchIntegrator integrator(system, integ);
  std::vector<double> x(start.s0.begin(), start.s0.begin() + dim);
  double phase = ObsPhase(*system, start.s0.data()), t = t0;
  // The observation now: the state, and the phase if forced.
  auto obs = [&] {
    std::vector<double> o = x;
    if (system->Forced()) o.push_back(phase);
    return o;
  };
  SwitchTrace trace;
  auto& out = trace.samples;
  out.push_back({t, obs(), 0.0, 1});
  auto advance = [&](double u, double d, int part) {
    integrator.Advance(x, std::span<const double>(&phase, 1), std::span<const double>(&u, 1), d);
    phase = AdvancePhase(phase, omega, d);
    t += d;
    out.push_back({t, obs(), u, part});
  };
  const double fine = 0.05, t1 = start.phase1;
  // Phase 1: free motion.
  for (int k = 0, n = static_cast<int>(std::ceil(t1 / fine)); k < n; ++k)
    advance(0.0, std::min(fine, t1 - k * fine), 1);
  // Phase 2: the policy until the classifier says the target basin.
  trace.control_start = t;
  // The action the episode applies: projected onto the constraints (the clip
  // without them); leaving a state limit ends the control (a failure).
  const Constraints& c = ep.constraints;
  Validate(c, *system);  // InputError for a variable the system does not have
  const std::vector<std::string> vars = system->Variables();
  double previous = 0.0, used = 0.0;
  for (int step = 0; step < MaxControlSteps(ep); ++step) {
    const std::vector<double> now = obs();
    double a = 0.0;
    policy.Act(now, static_cast<int>(now.size()), std::span(&a, 1));
    const double m = c.impulse_budget ? BudgetMagnitude(*c.impulse_budget - used, *c.impulse_budget,
                                                        ep.dt, c.slew_limit)
                                      : std::numeric_limits<double>::infinity();
    const double u = ProjectAction(
        ep.bound * a,
        FeasibleInterval(EffectiveBound(c, ep.bound, step, ep.dt), previous, c.slew_limit, m));
    previous = u;
    used += std::abs(u) * ep.dt;
    for (int k = 0; k < 5; ++k) advance(u, ep.dt / 5, 2);
    const std::vector<double> next = obs();
    bool outside = false;
    for (const StateLimit& l : c.state_limits) {
      const double v = next[std::find(vars.begin(), vars.end(), l.name) - vars.begin()];
      outside = outside || !(v >= l.lo && v <= l.hi);
    }
    if (outside) break;
    int label = kUndecided;
    basins.Classify(next, std::span(&label, 1));
    if (label == ep.to) {
      trace.reached = true;
      break;
    }
  }
  trace.control_end = t;
  // Free motion afterwards.
  for (int k = 0, n = static_cast<int>(std::ceil(free_time / fine - 1e-9)); k < n; ++k)
    advance(0.0, fine, 3);
  return trace;
}

std::vector<SwitchSample> SimulateSwitch(SystemPtr system, BasinClassifier& basins,
                                         const MlpPolicy& policy, const EpisodeConfig& ep,
                                         uint64_t seed, const IntegratorOptions& integ) {
  return SimulateSwitch(system, basins, policy, ep,
                        DrawSwitchStart(system, basins, ep, seed, integ), integ)
      .samples;
}

void RunReport(const ReportCommand& command, std::ostream& out) {
  const fs::path dir = command.run_dir;
  if (!fs::is_directory(dir)) throw InputError("run directory '" + command.run_dir + "' not found");
  CheckRunDirectoryWritable(command.run_dir);  // the figures and report.md go there
  const auto rows = ReadCurve((dir / "eval.csv").string());
  const RunIdentity id = IdentityOf(command, dir);
  const std::string gnuplot = FindGnuplot(command.gnuplot);
  const std::vector<Stage> stages = StagesOf(rows);
  TempDir tmp;
  const std::string curve_png = LearningCurveFigure(gnuplot, tmp, dir, rows, stages, id);
  const int drawn = SwitchFigure(command, gnuplot, tmp, dir, stages, id);
  WriteFileAtomically((dir / "report.md").string(), ReportMd(id, stages, drawn > 0, EndOf(dir)));
  out << "wrote " << (dir / "report.md").string() << ", " << curve_png
      << (drawn > 0 ? ", " + (dir / "switch.png").string() : std::string()) << "\n";
}

}  // namespace attractor
