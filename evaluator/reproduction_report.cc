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
  const std::string xcol = x_steps ? "2" : "1";
  gp << "set xlabel "
     << GnuplotQuoted(x_steps ? "environment samples (control steps, mean over seeds)" : "episode")
     << "\n";
  const char* letters = "abcd";
  for (int panel = 0; panel < 4; ++panel) {
    const bool is_return = panel >= 2;
    const auto& groups = panel % 2 == 0 ? cem : ddpg;
    const std::string algo = panel % 2 == 0 ? "CEM" : "DDPG";
    std::string seeds;
    for (const Group* g : groups)
      seeds += (seeds.empty() ? "" : ", ") + g->Direction() + " " + std::to_string(g->runs.size()) +
               " seed" + (g->runs.size() > 1 ? "s" : "");
    gp << "unset arrow\nunset label\nset title "
       << GnuplotQuoted(std::string("(") + letters[panel] + ") " + algo +
                        (is_return ? " return" : " success rate") +
                        (seeds.empty() ? "" : " (" + seeds + ")"))
       << "\n";
    if (is_return)
      gp << "set ylabel 'return'\nset autoscale y\n";
    else
      gp << "set ylabel 'success rate'\nset yrange [0:1.15]\n";
    // Stage boundaries: grey with the bound on the episode axis; per direction
    // colour on the samples axis (where they differ).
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
    if (groups.empty()) {
      gp << "set label 1 " << GnuplotQuoted("no " + algo + " runs")
         << " at graph 0.5, graph 0.5 center\nset xrange [0:1]\nset yrange [0:1]\n"
         // A line outside the range: an empty panel (NaN alone is an error).
         << "plot -1 notitle\nset autoscale x\n";
      continue;
    }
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
  }
  gp << "unset multiplot\n";
  return gp.str();
}

}  // namespace

void RunReproduction(const ReproductionCommand& command, std::ostream& out) {
  const fs::path dir = command.repro_dir;
  const std::vector<Run> runs = DiscoverRuns(dir);
  std::map<const Run*, std::vector<Stage>> stages;
  for (const auto& r : runs) stages[&r] = Stages(r);
  const std::string gnuplot = FindGnuplot(command.gnuplot);
  SystemPtr system = BuildSystem(command.system);
  RewardBasins basins = PrepareRewardBasins(command.system, command.basin_model);
  const AttractorSet& set = basins.classifier->attractors();
  for (const auto& r : runs)
    for (const std::string& name : {r.config.from, r.config.to})
      if (set.Find(name) < 0)
        throw InputError("'" + (r.dir / "config.toml").string() + "': attractor '" + name +
                         "' is not in the basin model (" + set.Names() + ")");

  // Groups of seeds, sorted: "paper" first, then variant, algo, direction.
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

  // table.csv and the markdown table: one row per (group, bound).
  std::ostringstream csv, md_table;
  csv << kReproductionTableHeader << "\n";
  md_table << "| variant | algo | direction | F | seeds | success | verified | verified min | "
              "episodes to 90% verified (never) | samples to 90% | control time | impulse | "
              "wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  int table_rows = 0;
  for (const Group& g : groups) {
    std::set<double, std::greater<double>> bounds;
    for (const Run* r : g.runs)
      for (const Stage& s : stages[r]) bounds.insert(s.bound);
    for (double bound : bounds) {
      std::vector<double> success, verified, to90, samples90, time, impulse, wall;
      int never = 0;
      for (const Run* r : g.runs)
        for (const Stage& s : stages[r]) {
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
      const Stats su = Of(success), ve = Of(verified), e90 = Of(to90), s90 = Of(samples90),
                  ti = Of(time), im = Of(impulse), wa = Of(wall);
      auto or_never = [](const Stats& s, bool mean) {
        return s.n == 0 ? std::string("-1") : Num(mean ? s.mean : s.std);
      };
      csv << g.variant << ',' << g.algo << ',' << g.from << ',' << g.to << ',' << Num(bound) << ','
          << su.n << ',' << Num(su.mean) << ',' << Num(su.std) << ',' << Num(ve.mean) << ','
          << Num(ve.std) << ',' << Num(ve.min) << ',' << or_never(e90, true) << ','
          << or_never(e90, false) << ',' << never << ',' << or_never(s90, true) << ','
          << or_never(s90, false) << ',' << Num(ti.mean) << ',' << Num(im.mean) << ','
          << Num(wa.mean) << '\n';
      md_table << "| " << g.variant << " | " << g.algo << " | " << g.Direction() << " | "
               << Num(bound) << " | " << su.n << " | " << PlusMinus(su, 2) << " | "
               << PlusMinus(ve, 2) << " | " << Fixed(ve.min, 2) << " | "
               << (e90.n ? PlusMinus(e90, 1) : std::string("never")) << " (" << never << ") | "
               << (s90.n ? PlusMinus(s90, 0) : std::string("never")) << " | " << Fixed(ti.mean, 2)
               << " | " << Fixed(im.mean, 2) << " | " << Fixed(wa.mean, 1) << " |\n";
      ++table_rows;
    }
  }
  const std::string table_path = (dir / "table.csv").string();
  WriteFileAtomically(table_path, csv.str());
  std::vector<std::string> written = {"table.csv"};

  // The figures: a set per variant, "paper" (else the first) without a
  // suffix, every other variant's names ending in "-<variant>".
  std::vector<std::string> fig_variants;
  for (const Group& g : groups)
    if (std::find(fig_variants.begin(), fig_variants.end(), g.variant) == fig_variants.end())
      fig_variants.push_back(g.variant);
  const Domain domain = ResolveDomain(*system, command.system);
  const int k = static_cast<int>(set.attractors.size());
  TempDir tmp;
  int n_data = 0;
  // Per variant: its learning-curve figures and its switch figures.
  std::vector<std::pair<std::string, std::vector<std::string>>> figure_sets;
  for (const std::string& fig_variant : fig_variants) {
    const std::string suffix = fig_variant == fig_variants.front() ? "" : "-" + fig_variant;
    std::vector<std::string> figures;
    std::vector<const Group*> cem, ddpg;
    for (const Group& g : groups)
      if (g.variant == fig_variant) {
        if (g.algo == "cem") cem.push_back(&g);
        if (g.algo == "ddpg") ddpg.push_back(&g);
      }
    // Learning curves: data per group ("episode steps success s_min s_max
    // verified v_min v_max return return_std").
    std::map<const Group*, std::string> data;
    std::map<const Group*, std::vector<CurvePoint>> curves;
    for (const auto* list : {&cem, &ddpg})
      for (const Group* g : *list) {
        curves[g] = Aggregate(*g);
        std::ostringstream d;
        d << std::setprecision(8);
        for (const auto& p : curves[g])
          d << p.episode << ' ' << p.steps << ' ' << p.success.mean << ' ' << p.success.min << ' '
            << p.success.max << ' ' << p.verified.mean << ' ' << p.verified.min << ' '
            << p.verified.max << ' ' << p.ret << ' ' << p.ret_std << '\n';
        data[g] = tmp / ("curve" + std::to_string(n_data++) + ".dat");
        WriteFileAtomically(data[g], d.str());
      }
    for (const bool x_steps : {false, true}) {
      const std::string name =
          std::string(x_steps ? "learning_curves_samples" : "learning_curves") + suffix + ".png";
      Render(gnuplot, LearningCurveScript(cem, ddpg, data, curves, fig_variant, x_steps), tmp,
             (dir / name).string(), 1400, 1000);
      written.push_back(name);
      figures.push_back(name);
    }

    // Switch figures: per algorithm, per bound one continuous x(t).
    for (const auto* list : {&cem, &ddpg}) {
      if (list->empty()) continue;
      // The first direction (lowest attractor index first), then its reverse.
      const Group* first = list->front();
      const Group* second = nullptr;
      for (const Group* g : *list)
        if (g->from == first->to && g->to == first->from) second = g;
      const std::vector<const Group*> pair =
          second ? std::vector<const Group*>{first, second} : std::vector<const Group*>{first};
      std::set<double, std::greater<double>> bounds;
      for (const Group* g : pair)
        for (double b : g->runs.front()->config.bounds) bounds.insert(b);
      const std::string algo = first->algo;
      std::ostringstream sgp, scsv;
      scsv << "bound,segment,t,x,v,phi,action,phase,label\n";
      int panel = 0;
      for (double bound : bounds) {
        std::vector<SwitchSample> samples;
        std::vector<int> segment_of;  // index into pair
        std::vector<bool> break_before;
        std::string title;
        std::vector<std::pair<double, double>> control;
        for (size_t d = 0; d < pair.size(); ++d) {
          const Run& run = *pair[d]->runs.front();
          const fs::path pf = run.dir / PolicyFileName(bound);
          if (!fs::exists(pf)) {
            title += std::string(title.empty() ? "" : "; ") + pair[d]->Direction() + ": no policy";
            continue;
          }
          const MlpPolicy policy = LoadPolicy(pf.string(), domain);
          EpisodeConfig ep;
          ep.bound = bound;
          ep.from = set.Find(pair[d]->from);
          ep.to = set.Find(pair[d]->to);
          ep.domain = domain;
          ep.reward = run.config.reward;
          BasinClassifier& reward = *basins.For(run.config.reward);
          // Continue from the end of the previous switch if it is in this
          // switch's initial basin; else a fresh state of this episode seed.
          SwitchStart start;
          double t0 = samples.empty() ? 0.0 : samples.back().t;
          bool continued = false;
          if (!samples.empty()) {
            const SwitchSample& e = samples.back();
            const double obs[3] = {e.x, e.v, e.phi};
            int label = kUndecided;
            basins.classifier->Classify(obs, std::span(&label, 1));
            if (label == ep.from) {
              start = {{e.x, e.v, e.phi}, 0.0};
              continued = true;
            }
          }
          if (!continued) start = DrawSwitchStart(system, reward, ep, 1, command.system.integrator);
          const SwitchTrace trace =
              SimulateSwitch(system, reward, policy, ep, start, command.system.integrator, t0);
          for (size_t i = continued ? 1 : 0; i < trace.samples.size(); ++i) {
            samples.push_back(trace.samples[i]);
            segment_of.push_back(static_cast<int>(d));
            break_before.push_back(!continued && i == 0 && samples.size() > 1);
          }
          control.push_back({trace.control_start, trace.control_end});
          title +=
              std::string(title.empty() ? "" : "; ") + pair[d]->Direction() + " (seed " +
              std::to_string(run.config.seed) + ") control " +
              Fixed(trace.control_end - trace.control_start, 2) +
              (trace.reached ? "" : ", target not reached") +
              (d > 0 ? (continued ? ", continued" : ", fresh " + pair[d]->from + " state") : "");
        }
        if (samples.empty()) continue;
        // Basin of each sample by the model's classifier (control: its own colour).
        std::vector<double> obs;
        for (const auto& s : samples) obs.insert(obs.end(), {s.x, s.v, s.phi});
        std::vector<int> labels(samples.size(), kUndecided);
        basins.classifier->Classify(obs, labels);
        // Columns: t, x per basin (k), x undecided, x under control, action.
        auto category = [&](size_t i) {
          if (samples[i].phase == 2) return k + 1;
          return labels[i] >= 0 && labels[i] < k ? labels[i] : k;
        };
        std::ostringstream d;
        d << std::setprecision(8);
        for (size_t i = 0; i < samples.size(); ++i) {
          if (break_before[i]) d << '\n';
          std::vector<std::string> cols(k + 2, "NaN");
          cols[category(i)] = Num(samples[i].x);
          // Join the segments: the previous category's line ends here too.
          if (i > 0 && !break_before[i] && category(i - 1) != category(i))
            cols[category(i - 1)] = Num(samples[i].x);
          d << samples[i].t;
          for (const auto& c : cols) d << ' ' << c;
          d << ' ' << samples[i].action << '\n';
          const std::string label = labels[i] >= 0 && labels[i] < k ? set.attractors[labels[i]].name
                                                                    : std::string("undecided");
          scsv << Num(bound) << ',' << pair[segment_of[i]]->Direction() << ',' << samples[i].t
               << ',' << samples[i].x << ',' << samples[i].v << ',' << samples[i].phi << ','
               << samples[i].action << ',' << samples[i].phase << ',' << label << '\n';
        }
        const std::string file = tmp / (algo + "_switch" + std::to_string(panel) + "_" +
                                        std::to_string(n_data++) + ".dat");
        WriteFileAtomically(file, d.str());
        const std::string f = GnuplotQuoted(file);
        sgp << "set title "
            << GnuplotQuoted("(" + std::string(1, static_cast<char>('a' + panel)) +
                             ") F = " + Num(bound) + ": " + title)
            << "\nset xlabel 't'\nset ylabel 'x'\nset y2label 'action'\nset y2tics\n"
            << "set ytics nomirror\nset y2range [" << -1.3 * bound << ":" << 1.3 * bound << "]\n";
        for (size_t c = 0; c < control.size(); ++c)
          sgp << "set object " << c + 1 << " rect from " << control[c].first << ", graph 0 to "
              << control[c].second << ", graph 1 fc rgb '#ffe0b0' fs solid 0.6 noborder behind\n";
        sgp << "plot ";
        for (int a = 0; a < k; ++a)
          sgp << f << " using 1:" << a + 2 << " with lines lw 1.3 lc rgb '" << kBasinColours[a % 5]
              << "' title " << GnuplotQuoted("x in " + set.attractors[a].name + "'s basin") << ", ";
        sgp << f << " using 1:" << k + 2 << " with lines lw 1.3 lc rgb '#aaaaaa' title "
            << "'x undecided', " << f << " using 1:" << k + 3
            << " with lines lw 1.5 dt 2 lc rgb 'black' title 'x under control (shaded)', " << f
            << " using 1:" << k + 4
            << " axes x1y2 with steps lw 1 lc rgb '#aa3377' title 'action (right axis)'\n";
        for (size_t c = 0; c < control.size(); ++c) sgp << "unset object " << c + 1 << "\n";
        ++panel;
      }
      if (panel == 0) continue;
      const std::string name = "switch_" + algo + suffix + ".png";
      std::ostringstream body;
      body << "set multiplot layout " << panel << ",1 title "
           << GnuplotQuoted(Upper(algo) + ": attractor selection, variant " + fig_variant +
                            " (colours: basin by the model's classifier)")
           << "\nset grid\nset key outside right top font ',8'\n"
           << sgp.str() << "unset multiplot\n";
      Render(gnuplot, body.str(), tmp, (dir / name).string(), 1400, 60 + 330 * panel);
      WriteFileAtomically((dir / ("switch_" + algo + suffix + ".csv")).string(), scsv.str());
      written.push_back(name);
      figures.push_back(name);
    }
    figure_sets.emplace_back(fig_variant, std::move(figures));
  }

  // The basin figure of the model.
  {
    BasinsPlotCommand plot;
    plot.system = command.system;
    plot.path = basins.path;
    plot.out_path = (dir / "basins.png").string();
    plot.csv_path = tmp / "basins.csv";  // the raster (megabytes): not kept
    plot.gnuplot = gnuplot;
    std::ostringstream said;
    RunBasinsPlot(plot, said);
    written.push_back("basins.png");
  }

  // report.md: coverage, the table and the figures.
  std::set<uint64_t> seeds;
  std::set<std::string> variants;
  size_t min_seeds = runs.size(), max_seeds = 0;
  for (const Group& g : groups) {
    variants.insert(g.variant);
    min_seeds = std::min(min_seeds, g.runs.size());
    max_seeds = std::max(max_seeds, g.runs.size());
    for (const Run* r : g.runs) seeds.insert(r->config.seed);
  }
  auto join = [](const auto& items) {
    std::ostringstream s;
    for (const auto& i : items) s << (s.tellp() > 0 ? ", " : "") << i;
    return s.str();
  };
  std::ostringstream md;
  md << "# Reproduction: " << fs::absolute(dir).lexically_normal().filename().string() << "\n\n"
     << "Covers " << runs.size() << " runs in " << groups.size()
     << " (variant, algorithm, direction) groups, " << min_seeds
     << (max_seeds != min_seeds ? "–" + std::to_string(max_seeds) : std::string()) << " seed"
     << (max_seeds > 1 ? "s" : "") << " each (seeds " << join(seeds) << "; variants "
     << join(variants) << ").\n\n"
     << md_table.str()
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
  md << "## Basins of attraction\n\nModel: `" << basins.path << "`\n\n![basins](basins.png)\n";
  WriteFileAtomically((dir / "report.md").string(), md.str());
  written.push_back("report.md");

  out << "wrote " << join(written) << " in " << dir.string() << " (" << runs.size() << " runs, "
      << table_rows << " table rows)\n";
}

}  // namespace attractor
