#include "evaluator/reproduction_report.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <tuple>
#include <vector>

#include "common/atomic_file.h"
#include "common/basins/build.h"
#include "common/basins/reward_basins.h"
#include "common/errors.h"
#include "common/run/run_dir.h"
#include "common/systems.h"
#include "evaluator/basin_plot.h"
#include "evaluator/gnuplot.h"
#include "evaluator/switch_replay.h"

namespace attractor {
namespace {

namespace fs = std::filesystem;

// One run directory of the reproduction.
struct Run {
  std::string name;  // the subdirectory's name
  fs::path dir;
  RunConfig config;
  std::vector<CurveRow> rows;
};

// A run's stage: its final evaluation and when it first reached 90% verified.
struct Stage {
  int stage = 0;
  double bound = 0;
  CurveRow last;
  int to90 = -1;             // episode within the stage; -1: never
  double samples_to90 = -1;  // env steps since the previous stage ended
};

// (variant, algo, from, to): the seeds of one configuration.
struct Group {
  std::string variant, algo, from, to;
  std::vector<const Run*> runs;  // by seed
  std::string Direction() const { return from + "->" + to; }
};

struct Stats {
  double mean = 0, std = 0, min = 0, max = 0;
  int n = 0;
};

// Mean, sample standard deviation (n - 1; 0 for one value), min and max.
Stats Of(const std::vector<double>& v) {
  Stats s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  s.min = *std::min_element(v.begin(), v.end());
  s.max = *std::max_element(v.begin(), v.end());
  for (double x : v) s.mean += x;
  s.mean /= s.n;
  if (s.n > 1) {
    double ss = 0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.std = std::sqrt(ss / (s.n - 1));
  }
  return s;
}

std::string Num(double v) {
  std::ostringstream s;
  s << std::setprecision(6) << v;
  return s.str();
}

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// "mean ± std" (just the mean for one seed).
std::string PlusMinus(const Stats& s, int digits) {
  if (s.n < 2) return Fixed(s.mean, digits);
  return Fixed(s.mean, digits) + " ± " + Fixed(s.std, digits);
}

// The runs in dir: immediate subdirectories holding eval.csv and config.toml.
std::vector<Run> DiscoverRuns(const fs::path& dir) {
  if (!fs::is_directory(dir))
    throw InputError("reproduction directory '" + dir.string() + "' not found");
  std::vector<fs::path> found;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code e2;
    if (it->is_directory(e2) && fs::is_regular_file(it->path() / "eval.csv", e2) &&
        fs::is_regular_file(it->path() / "config.toml", e2))
      found.push_back(it->path());
  }
  if (ec) throw InputError("cannot read directory '" + dir.string() + "': " + ec.message());
  if (found.empty())
    throw InputError("'" + dir.string() +
                     "' holds no runs (subdirectories with eval.csv and config.toml)");
  std::sort(found.begin(), found.end());
  std::vector<Run> runs;
  for (const auto& p : found) {
    Run r;
    r.name = p.filename().string();
    r.dir = p;
    r.config = ReadRunConfig((p / "config.toml").string());
    r.rows = ReadCurve((p / "eval.csv").string());
    runs.push_back(std::move(r));
  }
  return runs;
}

// The stages of a run from its curve; each row's bound must be the
// curriculum's bound of its stage, stages in order.
std::vector<Stage> Stages(const Run& run) {
  const std::string csv = (run.dir / "eval.csv").string();
  std::vector<Stage> stages;
  double start_steps = 0, last_steps = 0;
  for (const auto& r : run.rows) {
    const std::string where = "'" + csv + "' line " + std::to_string(r.line);
    if (r.stage >= static_cast<int>(run.config.bounds.size()) ||
        // config.toml prints 6 significant digits, eval.csv 10.
        std::abs(r.bound - run.config.bounds[r.stage]) > 1e-5 * run.config.bounds[r.stage])
      throw InputError(where + ": stage " + std::to_string(r.stage) + " bound " + Num(r.bound) +
                       " is not in config.toml's bounds");
    if (stages.empty() || stages.back().stage != r.stage) {
      if (!stages.empty() && r.stage < stages.back().stage)
        throw InputError(where + ": stage " + std::to_string(r.stage) + " after stage " +
                         std::to_string(stages.back().stage));
      start_steps = last_steps;
      stages.push_back({r.stage, r.bound, r, -1, -1});
    }
    Stage& s = stages.back();
    s.last = r;
    if (s.to90 < 0 && r.verified >= 0.9) {
      s.to90 = r.episode;
      s.samples_to90 = r.env_steps - start_steps;
    }
    last_steps = r.env_steps;
  }
  return stages;
}

// The learning curve of a group at each global episode, over its seeds.
struct CurvePoint {
  int episode = 0, stage = 0;
  double bound = 0, steps = 0;
  Stats success, verified;
  double ret = 0, ret_std = 0;  // mean over seeds; std pooled over all rollouts
};

std::vector<CurvePoint> Aggregate(const Group& g) {
  std::map<int, std::vector<const CurveRow*>> at;
  for (const Run* r : g.runs)
    for (const auto& row : r->rows) at[row.global_episode].push_back(&row);
  std::vector<CurvePoint> out;
  for (const auto& [episode, rows] : at) {
    CurvePoint p;
    p.episode = episode;
    p.stage = rows.front()->stage;
    p.bound = rows.front()->bound;
    std::vector<double> s, v, steps;
    double second = 0;
    for (const CurveRow* r : rows) {
      s.push_back(r->success);
      v.push_back(r->verified);
      steps.push_back(r->env_steps);
      p.ret += r->ret;
      second += r->ret_std * r->ret_std + r->ret * r->ret;
    }
    const double n = static_cast<double>(rows.size());
    p.success = Of(s);
    p.verified = Of(v);
    p.steps = Of(steps).mean;
    p.ret /= n;
    p.ret_std = std::sqrt(std::max(0.0, second / n - p.ret * p.ret));
    out.push_back(p);
  }
  return out;
}

const char* kDirectionColours[] = {"#4477aa", "#cc3311", "#228833", "#aa3377"};
// As evaluator/basin_plot.cc colours the basins.
const char* kBasinColours[] = {"#4477aa", "#ee6677", "#228833", "#ccbb44", "#66ccee"};

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// A PNG rendered to a temporary name beside its final path, then renamed.
void Render(const std::string& gnuplot, const std::string& script_body, const TempDir& tmp,
            const std::string& png, int width, int height) {
  const std::string png_tmp = png + ".tmp." + std::to_string(getpid()) + ".png";
  std::ostringstream gp;
  gp << "set terminal pngcairo size " << width << "," << height << " font 'sans,10'\nset output "
     << GnuplotQuoted(png_tmp) << "\n"
     << script_body << "set output\n";
  RunGnuplot(gnuplot, gp.str(), tmp, png_tmp, png);
}

// The seed counts of a panel's title: "<direction> <n> seed(s)" per group.
std::string SeedList(const std::vector<const Group*>& groups) {
  std::string seeds;
  for (const Group* g : groups)
    seeds += (seeds.empty() ? "" : ", ") + g->Direction() + " " + std::to_string(g->runs.size()) +
             " seed" + (g->runs.size() > 1 ? "s" : "");
  return seeds;
}

// Stage boundaries: grey with the bound on the episode axis; per direction
// colour on the samples axis (where they differ).
std::string StageMarks(const std::vector<const Group*>& groups,
                       const std::map<const Group*, std::vector<CurvePoint>>& curves,
                       bool x_steps) {
  std::ostringstream gp;
  int arrow = 1;
  std::set<int> labelled;
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const auto& c = curves.at(groups[gi]);
    for (size_t i = 0; i < c.size(); ++i) {
      if (i > 0 && c[i].stage == c[i - 1].stage) continue;
      const double x = x_steps ? (i > 0 ? c[i - 1].steps : 0.0) : c[i].episode - 0.5;
      if (i > 0)
        gp << "set arrow " << arrow++ << " from " << x << ", graph 0 to " << x
           << ", graph 1 nohead dt 3 lw 1.2 lc rgb '"
           << (x_steps ? kDirectionColours[gi % 4] : "#777777") << "'\n";
      if (!x_steps && labelled.insert(c[i].episode).second)
        gp << "set label " << arrow++ << " " << GnuplotQuoted("F = " + Num(c[i].bound)) << " at "
           << (i > 0 ? x : c[i].episode) << ", graph 0.96 left offset 0.5,0 font ',9'\n";
    }
  }
  return gp.str();
}

// A panel's plot command: per group a band and its lines (return, or success).
std::string PanelPlot(const std::vector<const Group*>& groups,
                      const std::map<const Group*, std::string>& data, const std::string& xcol,
                      bool is_return) {
  std::ostringstream gp;
  gp << "plot ";
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const std::string f = GnuplotQuoted(data.at(groups[gi]));
    const std::string colour = std::string("lc rgb '") + kDirectionColours[gi % 4] + "'";
    const std::string fill = std::string("fc rgb '") + kDirectionColours[gi % 4] + "'";
    const std::string dir = groups[gi]->Direction();
    if (gi) gp << ", ";
    if (is_return) {
      gp << f << " using " << xcol << ":($9-$10):($9+$10) with filledcurves " << fill
         << " fs transparent solid 0.18 noborder title " << GnuplotQuoted(dir + " ± std") << ", "
         << f << " using " << xcol << ":9 with lines lw 2 " << colour << " title "
         << GnuplotQuoted(dir + " mean return");
    } else {
      gp << f << " using " << xcol << ":7:8 with filledcurves " << fill
         << " fs transparent solid 0.15 noborder title "
         << GnuplotQuoted(dir + " verified min..max") << ", " << f << " using " << xcol
         << ":6 with lines lw 2 dt 1 " << colour << " title "
         << GnuplotQuoted(dir + " verified (ground truth)") << ", " << f << " using " << xcol
         << ":3 with lines lw 1.3 dt 2 " << colour << " title "
         << GnuplotQuoted(dir + " classifier");
    }
  }
  gp << "\n";
  return gp.str();
}

// One panel of the learning-curve figure: panels 0, 1 success, 2, 3 return;
// even panels CEM, odd DDPG.
std::string LearningCurvePanel(int panel, const std::vector<const Group*>& groups,
                               const std::map<const Group*, std::string>& data,
                               const std::map<const Group*, std::vector<CurvePoint>>& curves,
                               bool x_steps) {
  const bool is_return = panel >= 2;
  const std::string algo = panel % 2 == 0 ? "CEM" : "DDPG";
  const std::string seeds = SeedList(groups);
  const char* letters = "abcd";
  std::ostringstream gp;
  gp << "unset arrow\nunset label\nset title "
     << GnuplotQuoted(std::string("(") + letters[panel] + ") " + algo +
                      (is_return ? " return" : " success rate") +
                      (seeds.empty() ? "" : " (" + seeds + ")"))
     << "\n";
  if (is_return)
    gp << "set ylabel 'return'\nset autoscale y\n";
  else
    gp << "set ylabel 'success rate'\nset yrange [0:1.15]\n";
  gp << StageMarks(groups, curves, x_steps);
  if (groups.empty()) {
    gp << "set label 1 " << GnuplotQuoted("no " + algo + " runs")
       << " at graph 0.5, graph 0.5 center\nset xrange [0:1]\nset yrange [0:1]\n"
       // A line outside the range: an empty panel (NaN alone is an error).
       << "plot -1 notitle\nset autoscale x\n";
    return gp.str();
  }
  gp << PanelPlot(groups, data, x_steps ? "2" : "1", is_return);
  return gp.str();
}

// The four-panel learning-curve figure; x_steps: against environment samples.
std::string LearningCurveScript(const std::vector<const Group*>& cem,
                                const std::vector<const Group*>& ddpg,
                                const std::map<const Group*, std::string>& data,
                                const std::map<const Group*, std::vector<CurvePoint>>& curves,
                                const std::string& variant, bool x_steps) {
  std::ostringstream gp;
  gp << "set multiplot layout 2,2 title "
     << GnuplotQuoted("Learning curves (variant " + variant +
                      "; colour: direction; solid: verified (ground truth), dashed: classifier; "
                      "bands: min..max over seeds, return: mean ± std)")
     << "\nset grid\nset key bottom right font ',8'\n";
  gp << "set xlabel "
     << GnuplotQuoted(x_steps ? "environment samples (control steps, mean over seeds)" : "episode")
     << "\n";
  for (int panel = 0; panel < 4; ++panel)
    gp << LearningCurvePanel(panel, panel % 2 == 0 ? cem : ddpg, data, curves, x_steps);
  gp << "unset multiplot\n";
  return gp.str();
}

// The stages of every run.
using StagesByRun = std::map<const Run*, std::vector<Stage>>;
StagesByRun StagesOfRuns(const std::vector<Run>& runs) {
  StagesByRun stages;
  for (const auto& r : runs) stages[&r] = Stages(r);
  return stages;
}

// Throws InputError when a run's from or to is not an attractor of the model.
void CheckAttractors(const std::vector<Run>& runs, const AttractorSet& set) {
  for (const auto& r : runs)
    for (const std::string& name : {r.config.from, r.config.to})
      if (set.Find(name) < 0)
        throw InputError("'" + (r.dir / "config.toml").string() + "': attractor '" + name +
                         "' is not in the basin model (" + set.Names() + ")");
}

// Groups of seeds, sorted: "paper" first, then variant, algo, direction; the
// runs of a group by seed. Throws InputError for two runs of one seed.
std::vector<Group> GroupRuns(const std::vector<Run>& runs, const AttractorSet& set) {
  auto rank = [&](const Run& r) {
    return std::make_tuple(r.config.VariantName() != "paper", r.config.VariantName(), r.config.algo,
                           set.Find(r.config.from), set.Find(r.config.to));
  };
  std::map<decltype(rank(runs[0])), Group> by_key;
  for (const auto& r : runs) {
    Group& g = by_key[rank(r)];
    g.variant = r.config.VariantName();
    g.algo = r.config.algo;
    g.from = r.config.from;
    g.to = r.config.to;
    for (const Run* other : g.runs)
      if (other->config.seed == r.config.seed)
        throw InputError("runs '" + other->name + "' and '" + r.name + "' are both " + g.algo +
                         " " + g.Direction() + " seed " + std::to_string(r.config.seed) +
                         " (variant " + g.variant + ")");
    g.runs.push_back(&r);
  }
  std::vector<Group> groups;
  for (auto& [key, g] : by_key) {
    std::sort(g.runs.begin(), g.runs.end(),
              [](const Run* a, const Run* b) { return a->config.seed < b->config.seed; });
    groups.push_back(g);
  }
  return groups;
}

// Bounds, largest first.
using Bounds = std::set<double, std::greater<double>>;

// The bounds of any stage of a group's runs.
Bounds GroupBounds(const Group& g, const StagesByRun& stages) {
  Bounds bounds;
  for (const Run* r : g.runs)
    for (const Stage& s : stages.at(r)) bounds.insert(s.bound);
  return bounds;
}

// One row of the tables: a group's statistics at one bound over its seeds.
struct RowStats {
  Stats success, verified, to90, samples90, time, impulse, wall;
  int never = 0;  // seeds that never reached 90% verified
};

// The statistics of the final evaluations of the stages of g with this bound.
RowStats RowStatsOf(const Group& g, double bound, const StagesByRun& stages) {
  std::vector<double> success, verified, to90, samples90, time, impulse, wall;
  int never = 0;
  for (const Run* r : g.runs)
    for (const Stage& s : stages.at(r)) {
      if (s.bound != bound) continue;
      success.push_back(s.last.success);
      verified.push_back(s.last.verified);
      time.push_back(s.last.time);
      impulse.push_back(s.last.impulse);
      wall.push_back(r->rows.back().wall);
      if (s.to90 < 0) {
        ++never;
      } else {
        to90.push_back(s.to90);
        samples90.push_back(s.samples_to90);
      }
    }
  return {Of(success), Of(verified), Of(to90), Of(samples90),
          Of(time),    Of(impulse),  Of(wall), never};
}

// The mean (else the std) of s; "-1" when no seed reached 90%.
std::string OrNever(const Stats& s, bool mean) {
  return s.n == 0 ? std::string("-1") : Num(mean ? s.mean : s.std);
}

// A row of table.csv.
std::string CsvRow(const Group& g, double bound, const RowStats& r) {
  std::ostringstream csv;
  csv << g.variant << ',' << g.algo << ',' << g.from << ',' << g.to << ',' << Num(bound) << ','
      << r.success.n << ',' << Num(r.success.mean) << ',' << Num(r.success.std) << ','
      << Num(r.verified.mean) << ',' << Num(r.verified.std) << ',' << Num(r.verified.min) << ','
      << OrNever(r.to90, true) << ',' << OrNever(r.to90, false) << ',' << r.never << ','
      << OrNever(r.samples90, true) << ',' << OrNever(r.samples90, false) << ',' << Num(r.time.mean)
      << ',' << Num(r.impulse.mean) << ',' << Num(r.wall.mean) << '\n';
  return csv.str();
}

// A row of report.md's table.
std::string MdRow(const Group& g, double bound, const RowStats& r) {
  std::ostringstream md;
  md << "| " << g.variant << " | " << g.algo << " | " << g.Direction() << " | " << Num(bound)
     << " | " << r.success.n << " | " << PlusMinus(r.success, 2) << " | "
     << PlusMinus(r.verified, 2) << " | " << Fixed(r.verified.min, 2) << " | "
     << (r.to90.n ? PlusMinus(r.to90, 1) : std::string("never")) << " (" << r.never << ") | "
     << (r.samples90.n ? PlusMinus(r.samples90, 0) : std::string("never")) << " | "
     << Fixed(r.time.mean, 2) << " | " << Fixed(r.impulse.mean, 2) << " | " << Fixed(r.wall.mean, 1)
     << " |\n";
  return md.str();
}

// table.csv and the markdown table: one row per (group, bound).
struct Table {
  std::string csv, md;
  int rows = 0;
};

// The tables of the groups.
Table BuildTable(const std::vector<Group>& groups, const StagesByRun& stages) {
  Table t;
  t.csv = std::string(kReproductionTableHeader) + "\n";
  t.md =
      "| variant | algo | direction | F | seeds | success | verified | verified min | "
      "episodes to 90% verified (never) | samples to 90% | control time | impulse | "
      "wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Group& g : groups)
    for (double bound : GroupBounds(g, stages)) {
      const RowStats r = RowStatsOf(g, bound, stages);
      t.csv += CsvRow(g, bound, r);
      t.md += MdRow(g, bound, r);
      ++t.rows;
    }
  return t;
}

// The variants that get figures, in the order of the groups.
std::vector<std::string> FigureVariants(const std::vector<Group>& groups) {
  std::vector<std::string> fig_variants;
  for (const Group& g : groups)
    if (std::find(fig_variants.begin(), fig_variants.end(), g.variant) == fig_variants.end())
      fig_variants.push_back(g.variant);
  return fig_variants;
}

// What the figures are drawn with, and where.
struct FigureContext {
  const ReproductionCommand& command;
  const fs::path& dir;
  const std::string& gnuplot;
  const SystemPtr& system;
  RewardBasins& basins;
  const AttractorSet& set;
  const Domain& domain;
  const int k;  // attractors
  const TempDir& tmp;
  int n_data = 0;  // data files written into tmp (their unique numbers)
};

// The learning-curve data files in tmp (one per group) and the curves.
struct CurveData {
  // Per group: "episode steps success s_min s_max verified v_min v_max
  // return return_std".
  std::map<const Group*, std::string> data;
  std::map<const Group*, std::vector<CurvePoint>> curves;
};

// Aggregates the curve of every group in cem and ddpg and writes its data file.
CurveData WriteCurveData(FigureContext& fc, const std::vector<const Group*>& cem,
                         const std::vector<const Group*>& ddpg) {
  CurveData c;
  for (const auto* list : {&cem, &ddpg})
    for (const Group* g : *list) {
      c.curves[g] = Aggregate(*g);
      std::ostringstream d;
      d << std::setprecision(8);
      for (const auto& p : c.curves[g])
        d << p.episode << ' ' << p.steps << ' ' << p.success.mean << ' ' << p.success.min << ' '
          << p.success.max << ' ' << p.verified.mean << ' ' << p.verified.min << ' '
          << p.verified.max << ' ' << p.ret << ' ' << p.ret_std << '\n';
      c.data[g] = fc.tmp / ("curve" + std::to_string(fc.n_data++) + ".dat");
      WriteFileAtomically(c.data[g], d.str());
    }
  return c;
}

// learning_curves<suffix>.png and learning_curves_samples<suffix>.png; their names.
std::vector<std::string> LearningCurveFigures(FigureContext& fc,
                                              const std::vector<const Group*>& cem,
                                              const std::vector<const Group*>& ddpg,
                                              const std::string& variant,
                                              const std::string& suffix) {
  const CurveData c = WriteCurveData(fc, cem, ddpg);
  std::vector<std::string> names;
  for (const bool x_steps : {false, true}) {
    const std::string name =
        std::string(x_steps ? "learning_curves_samples" : "learning_curves") + suffix + ".png";
    Render(fc.gnuplot, LearningCurveScript(cem, ddpg, c.data, c.curves, variant, x_steps), fc.tmp,
           (fc.dir / name).string(), 1400, 1000);
    names.push_back(name);
  }
  return names;
}

// The switch figure's directions: the first (lowest attractor index first),
// then its reverse if there is a group of it.
std::vector<const Group*> SwitchPair(const std::vector<const Group*>& list) {
  const Group* first = list.front();
  const Group* second = nullptr;
  for (const Group* g : list)
    if (g->from == first->to && g->to == first->from) second = g;
  return second ? std::vector<const Group*>{first, second} : std::vector<const Group*>{first};
}

// One panel of a switch figure: the switches of the pair's directions at one
// bound, one after the other.
struct PanelSwitches {
  std::vector<SwitchSample> samples;
  std::vector<int> segment_of;  // index into pair
  std::vector<bool> break_before;
  std::string title;
  std::vector<std::pair<double, double>> control;
};

// The start of a switch: the end of the previous switch (samples) if it is in
// ep.from's basin (true), else a fresh state of episode seed 1 (false).
std::pair<SwitchStart, bool> StartAfter(FigureContext& fc, const std::vector<SwitchSample>& samples,
                                        const EpisodeConfig& ep, BasinClassifier& reward) {
  if (!samples.empty()) {
    const SwitchSample& e = samples.back();
    int label = kUndecided;
    fc.basins.classifier->Classify(e.obs, std::span(&label, 1));
    if (label == ep.from) return {SwitchStart{e.obs, 0.0}, true};
  }
  return {DrawSwitchStart(fc.system, reward, ep, 1, fc.command.system.integrator), false};
}

// Appends the switch of direction pair[d] at bound by the policy of its lowest
// seed to p (just "no policy" in the title when the run has none).
void AppendSwitch(FigureContext& fc, const std::vector<const Group*>& pair, size_t d, double bound,
                  PanelSwitches& p) {
  const Run& run = *pair[d]->runs.front();
  const fs::path pf = run.dir / PolicyFileName(bound);
  if (!fs::exists(pf)) {
    p.title += std::string(p.title.empty() ? "" : "; ") + pair[d]->Direction() + ": no policy";
    return;
  }
  const MlpPolicy policy = LoadPolicy(pf.string(), fc.domain);
  EpisodeConfig ep;
  ep.bound = bound;
  ep.from = fc.set.Find(pair[d]->from);
  ep.to = fc.set.Find(pair[d]->to);
  ep.domain = fc.domain;
  ep.reward = run.config.reward;
  ep.constraints = run.config.constraints;
  BasinClassifier& reward = *fc.basins.For(run.config.reward);
  const double t0 = p.samples.empty() ? 0.0 : p.samples.back().t;
  const auto [start, continued] = StartAfter(fc, p.samples, ep, reward);
  const SwitchTrace trace =
      SimulateSwitch(fc.system, reward, policy, ep, start, fc.command.system.integrator, t0);
  for (size_t i = continued ? 1 : 0; i < trace.samples.size(); ++i) {
    p.samples.push_back(trace.samples[i]);
    p.segment_of.push_back(static_cast<int>(d));
    p.break_before.push_back(!continued && i == 0 && p.samples.size() > 1);
  }
  p.control.push_back({trace.control_start, trace.control_end});
  p.title += std::string(p.title.empty() ? "" : "; ") + pair[d]->Direction() + " (seed " +
             std::to_string(run.config.seed) + ") control " +
             Fixed(trace.control_end - trace.control_start, 2) +
             (trace.reached ? "" : ", target not reached") +
             (d > 0 ? (continued ? ", continued" : ", fresh " + pair[d]->from + " state") : "");
}

// The switches of a panel at bound, direction by direction.
PanelSwitches SimulatePanel(FigureContext& fc, const std::vector<const Group*>& pair,
                            double bound) {
  PanelSwitches p;
  for (size_t d = 0; d < pair.size(); ++d) AppendSwitch(fc, pair, d, bound, p);
  return p;
}

// Writes a panel's data file (columns: t, x per basin (k), x undecided, x
// under control, action; basin by the model's classifier) and appends its
// samples to the switch csv; returns the data file's path.
std::string WritePanelData(FigureContext& fc, const PanelSwitches& p,
                           const std::vector<const Group*>& pair, double bound,
                           const std::string& algo, int panel, std::ostringstream& scsv) {
  const auto& samples = p.samples;
  std::vector<double> obs;
  for (const auto& s : samples) obs.insert(obs.end(), s.obs.begin(), s.obs.end());
  std::vector<int> labels(samples.size(), kUndecided);
  fc.basins.classifier->Classify(obs, labels);
  const int k = fc.k;
  // Control: its own colour.
  auto category = [&](size_t i) {
    if (samples[i].phase == 2) return k + 1;
    return labels[i] >= 0 && labels[i] < k ? labels[i] : k;
  };
  std::ostringstream d;
  d << std::setprecision(8);
  for (size_t i = 0; i < samples.size(); ++i) {
    if (p.break_before[i]) d << '\n';
    std::vector<std::string> cols(k + 2, "NaN");
    cols[category(i)] = Num(samples[i].x());
    // Join the segments: the previous category's line ends here too.
    if (i > 0 && !p.break_before[i] && category(i - 1) != category(i))
      cols[category(i - 1)] = Num(samples[i].x());
    d << samples[i].t;
    for (const auto& c : cols) d << ' ' << c;
    d << ' ' << samples[i].action << '\n';
    const std::string label = labels[i] >= 0 && labels[i] < k ? fc.set.attractors[labels[i]].name
                                                              : std::string("undecided");
    scsv << Num(bound) << ',' << pair[p.segment_of[i]]->Direction() << ',' << samples[i].t;
    for (double v : samples[i].obs) scsv << ',' << v;
    scsv << ',' << samples[i].action << ',' << samples[i].phase << ',' << label << '\n';
  }
  const std::string file = fc.tmp / (algo + "_switch" + std::to_string(panel) + "_" +
                                     std::to_string(fc.n_data++) + ".dat");
  WriteFileAtomically(file, d.str());
  return file;
}

// The gnuplot commands of a switch panel drawn from its data file.
std::string PanelScript(const FigureContext& fc, const PanelSwitches& p, const std::string& file,
                        double bound, int panel) {
  const int k = fc.k;
  const std::string f = GnuplotQuoted(file);
  std::ostringstream sgp;
  sgp << "set title "
      << GnuplotQuoted("(" + std::string(1, static_cast<char>('a' + panel)) +
                       ") F = " + Num(bound) + ": " + p.title)
      << "\nset xlabel 't'\nset ylabel 'x'\nset y2label 'action'\nset y2tics\n"
      << "set ytics nomirror\nset y2range [" << -1.3 * bound << ":" << 1.3 * bound << "]\n";
  for (size_t c = 0; c < p.control.size(); ++c)
    sgp << "set object " << c + 1 << " rect from " << p.control[c].first << ", graph 0 to "
        << p.control[c].second << ", graph 1 fc rgb '#ffe0b0' fs solid 0.6 noborder behind\n";
  sgp << "plot ";
  for (int a = 0; a < k; ++a)
    sgp << f << " using 1:" << a + 2 << " with lines lw 1.3 lc rgb '" << kBasinColours[a % 5]
        << "' title " << GnuplotQuoted("x in " + fc.set.attractors[a].name + "'s basin") << ", ";
  sgp << f << " using 1:" << k + 2 << " with lines lw 1.3 lc rgb '#aaaaaa' title "
      << "'x undecided', " << f << " using 1:" << k + 3
      << " with lines lw 1.5 dt 2 lc rgb 'black' title 'x under control (shaded)', " << f
      << " using 1:" << k + 4
      << " axes x1y2 with steps lw 1 lc rgb '#aa3377' title 'action (right axis)'\n";
  for (size_t c = 0; c < p.control.size(); ++c) sgp << "unset object " << c + 1 << "\n";
  return sgp.str();
}

// switch_<algo><suffix>.png and .csv of one algorithm's groups (list) of a
// variant: per bound one continuous x(t); returns the figure's name, empty
// when there is no group or no panel.
std::string SwitchFigure(FigureContext& fc, const std::vector<const Group*>& list,
                         const std::string& variant, const std::string& suffix) {
  if (list.empty()) return "";
  const std::vector<const Group*> pair = SwitchPair(list);
  Bounds bounds;
  for (const Group* g : pair)
    for (double b : g->runs.front()->config.bounds) bounds.insert(b);
  const std::string algo = pair.front()->algo;
  std::ostringstream sgp, scsv;
  scsv << "bound,segment,t";
  for (const Interval& c : fc.domain) scsv << ',' << c.name;
  scsv << ",action,phase,label\n";
  int panel = 0;
  for (double bound : bounds) {
    const PanelSwitches p = SimulatePanel(fc, pair, bound);
    if (p.samples.empty()) continue;
    const std::string file = WritePanelData(fc, p, pair, bound, algo, panel, scsv);
    sgp << PanelScript(fc, p, file, bound, panel);
    ++panel;
  }
  if (panel == 0) return "";
  const std::string name = "switch_" + algo + suffix + ".png";
  std::ostringstream body;
  body << "set multiplot layout " << panel << ",1 title "
       << GnuplotQuoted(Upper(algo) + ": attractor selection, variant " + variant +
                        " (colours: basin by the model's classifier)")
       << "\nset grid\nset key outside right top font ',8'\n"
       << sgp.str() << "unset multiplot\n";
  Render(fc.gnuplot, body.str(), fc.tmp, (fc.dir / name).string(), 1400, 60 + 330 * panel);
  WriteFileAtomically((fc.dir / ("switch_" + algo + suffix + ".csv")).string(), scsv.str());
  return name;
}

// The figures of a variant (names ending in suffix): learning curves, then
// the switches of CEM and of DDPG; returns their names.
std::vector<std::string> VariantFigures(FigureContext& fc, const std::vector<Group>& groups,
                                        const std::string& variant, const std::string& suffix) {
  std::vector<const Group*> cem, ddpg;
  for (const Group& g : groups)
    if (g.variant == variant) {
      if (g.algo == "cem") cem.push_back(&g);
      if (g.algo == "ddpg") ddpg.push_back(&g);
    }
  std::vector<std::string> figures = LearningCurveFigures(fc, cem, ddpg, variant, suffix);
  for (const auto* list : {&cem, &ddpg}) {
    const std::string name = SwitchFigure(fc, *list, variant, suffix);
    if (!name.empty()) figures.push_back(name);
  }
  return figures;
}

// basins.png: the basin figure of the model (its raster is not kept).
void BasinFigure(const FigureContext& fc) {
  BasinsPlotCommand plot;
  plot.system = fc.command.system;
  plot.path = fc.basins.path;
  plot.out_path = (fc.dir / "basins.png").string();
  plot.csv_path = fc.tmp / "basins.csv";  // the raster (megabytes): not kept
  plot.gnuplot = fc.gnuplot;
  std::ostringstream said;
  RunBasinsPlot(plot, said);
}

// The items, ", "-separated.
template <typename Items>
std::string Join(const Items& items) {
  std::ostringstream s;
  for (const auto& i : items) s << (s.tellp() > 0 ? ", " : "") << i;
  return s.str();
}

// Per variant: its figures' names.
using FigureSets = std::vector<std::pair<std::string, std::vector<std::string>>>;

// report.md's coverage: runs, groups, seeds per group, the seeds and variants.
std::string Coverage(const std::vector<Run>& runs, const std::vector<Group>& groups) {
  std::set<uint64_t> seeds;
  std::set<std::string> variants;
  size_t min_seeds = runs.size(), max_seeds = 0;
  for (const Group& g : groups) {
    variants.insert(g.variant);
    min_seeds = std::min(min_seeds, g.runs.size());
    max_seeds = std::max(max_seeds, g.runs.size());
    for (const Run* r : g.runs) seeds.insert(r->config.seed);
  }
  std::ostringstream md;
  md << "Covers " << runs.size() << " runs in " << groups.size()
     << " (variant, algorithm, direction) groups, " << min_seeds
     << (max_seeds != min_seeds ? "–" + std::to_string(max_seeds) : std::string()) << " seed"
     << (max_seeds > 1 ? "s" : "") << " each (seeds " << Join(seeds) << "; variants "
     << Join(variants) << ").";
  return md.str();
}

// report.md: coverage, the table and the figures.
std::string ReportMd(const fs::path& dir, const std::vector<Run>& runs,
                     const std::vector<Group>& groups, const std::string& md_table,
                     const FigureSets& figure_sets, const std::string& model_path) {
  std::ostringstream md;
  md << "# Reproduction: " << fs::absolute(dir).lexically_normal().filename().string() << "\n\n"
     << Coverage(runs, groups) << "\n\n"
     << md_table
     << "\nMean ± std over seeds (sample std); final evaluation of each stage. Success: the "
        "reward classifier said the target basin was reached; verified: the ground truth "
        "agrees. Episodes to 90%: first episode of the stage with verified success >= 0.9 "
        "(seeds that never reached it in parentheses); samples: environment steps in the stage "
        "until then. Data: table.csv.\n\n";
  for (const auto& [variant, figures] : figure_sets) {
    md << "## Figures of variant " << variant
       << " (learning curves; attractor selection by the lowest seed of each direction)\n\n";
    for (const auto& f : figures) md << "![" << f << "](" << f << ")\n\n";
  }
  md << "## Basins of attraction\n\nModel: `" << model_path << "`\n\n![basins](basins.png)\n";
  return md.str();
}

}  // namespace

void RunReproduction(const ReproductionCommand& command, std::ostream& out) {
  const fs::path dir = command.repro_dir;
  const std::vector<Run> runs = DiscoverRuns(dir);
  CheckRunDirectoryWritable(command.repro_dir);  // table.csv, report.md and the figures go there
  const StagesByRun stages = StagesOfRuns(runs);
  const std::string gnuplot = FindGnuplot(command.gnuplot);
  SystemPtr system = BuildSystem(command.system);
  RewardBasins basins = PrepareRewardBasins(command.system, command.basin_model);
  const AttractorSet& set = basins.classifier->attractors();
  CheckAttractors(runs, set);
  const std::vector<Group> groups = GroupRuns(runs, set);

  const Table table = BuildTable(groups, stages);
  WriteFileAtomically((dir / "table.csv").string(), table.csv);
  std::vector<std::string> written = {"table.csv"};

  // The figures: a set per variant, "paper" (else the first) without a
  // suffix, every other variant's names ending in "-<variant>".
  const std::vector<std::string> fig_variants = FigureVariants(groups);
  const Domain domain = ResolveDomain(*system, command.system);
  const int k = static_cast<int>(set.attractors.size());
  TempDir tmp;
  FigureContext fc{command, dir, gnuplot, system, basins, set, domain, k, tmp};
  FigureSets figure_sets;
  for (const std::string& variant : fig_variants) {
    const std::string suffix = variant == fig_variants.front() ? "" : "-" + variant;
    std::vector<std::string> figures = VariantFigures(fc, groups, variant, suffix);
    written.insert(written.end(), figures.begin(), figures.end());
    figure_sets.emplace_back(variant, std::move(figures));
  }
  BasinFigure(fc);
  written.push_back("basins.png");

  WriteFileAtomically((dir / "report.md").string(),
                      ReportMd(dir, runs, groups, table.md, figure_sets, basins.path));
  written.push_back("report.md");
  out << "wrote " << Join(written) << " in " << dir.string() << " (" << runs.size() << " runs, "
      << table.rows << " table rows)\n";
}

}  // namespace attractor
