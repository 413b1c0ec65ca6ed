// attractor-evaluator: attractors, ground-truth basin labels, single episodes
// and basin models of a forced dynamical system. Thin front end over
// commands.h.
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/basins/build.h"
#include "common/basins/reward_basins.h"
#include "common/cli/run_main.h"
#include "common/cli/system_flags.h"
#include "common/config.h"
#include "common/dds/cli_flags.h"
#include "common/errors.h"
#include "common/systems.h"
#include "evaluator/basin_plot.h"
#include "evaluator/commands.h"
#include "evaluator/eval_process.h"
#include "evaluator/reproduction_report.h"
#include "evaluator/run_report.h"

namespace {

using attractor::SystemConfig;

constexpr char kProgram[] = "attractor-evaluator";

using attractor::cli::AddSystemFlags;
using attractor::cli::kNonNegative;
using attractor::cli::Resolve;
using attractor::cli::SystemFlags;

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Attractors, ground-truth basin labels, single episodes and basin models of a forced "
      "system.",
      kProgram};
  app.require_subcommand(1);

  attractor::AttractorsCommand attractors;
  SystemFlags attractors_flags;
  CLI::App* attractors_cmd = app.add_subcommand(
      "attractors", "Find the attractors of the uncontrolled system and their basin fractions");
  AddSystemFlags(attractors_cmd, attractors_flags, /*with_domain=*/true);
  attractors_cmd->add_option("--samples", attractors.samples, "random initial states")
      ->capture_default_str();
  attractors_cmd->add_option("--seed", attractors.seed, "random seed")
      ->check(kNonNegative)
      ->capture_default_str();
  attractors_cmd->add_flag("--json", attractors.json, "print one JSON object");

  attractor::LabelCommand label;
  SystemFlags label_flags;
  CLI::App* label_cmd = app.add_subcommand(
      "label",
      "Read observations 'x v phi' from stdin (one per line; blank and # lines skipped) and print "
      "'NAME TIME' per line: the attractor the free system settles on (or 'undecided') and the "
      "simulated time until the decision");
  AddSystemFlags(label_cmd, label_flags);
  label_cmd->add_option("--horizon", label.horizon, "max free-simulation time per observation")
      ->capture_default_str();
  label_cmd->add_flag("--json", label.json, "print one JSON object");

  attractor::EpisodeCommand episode;
  SystemFlags episode_flags;
  CLI::App* episode_cmd = app.add_subcommand(
      "episode",
      "Run one episode with a constant action and the ground-truth labeler as target-basin test; "
      "print CSV 'step,t,x,v,phi,action,reward': row 0 is the Phase-2 start (action and reward "
      "empty), then one row per control step, t = time since Phase 2 began; then the comment "
      "lines '# s0=x,v,phi phase1=T1' and '# reached=0|1 steps=N return=R'");
  AddSystemFlags(episode_cmd, episode_flags, /*with_domain=*/true);
  episode_cmd->add_option("--from", episode.from, "initial attractor")->capture_default_str();
  episode_cmd->add_option("--to", episode.to, "target attractor")->capture_default_str();
  episode_cmd->add_option("--bound", episode.episode.bound, "action bound F (> 0)")
      ->capture_default_str();
  episode_cmd->add_option("--dt", episode.episode.dt, "control step (> 0)")->capture_default_str();
  episode_cmd->add_option("--t1", episode.episode.t1, "Phase 1 base duration (>= 0)")
      ->capture_default_str();
  episode_cmd->add_option("--t2", episode.episode.t2, "Phase 2 time limit (> 0)")
      ->capture_default_str();
  episode_cmd->add_option("--seed", episode.seed, "episode seed (initial state, Phase 1 length)")
      ->check(kNonNegative)
      ->capture_default_str();
  episode_cmd->add_option("--action", episode.action, "constant action, clipped to [-F, F]")
      ->type_name("U")
      ->capture_default_str();

  CLI::App* basins_cmd =
      app.add_subcommand("basins", "Build, check and use basin models (labeled grids)");
  basins_cmd->require_subcommand(1);

  attractor::BasinBuildOptions build;
  SystemFlags build_flags;
  CLI::App* build_cmd = basins_cmd->add_subcommand(
      "build",
      "Label a grid of observations with the ground truth (progress on stderr; Ctrl-C saves "
      "FILE.partial, rerunning continues it), measure the classifier's accuracy and write the "
      "model atomically. Labels use the labeler's integrator tolerances (rtol = atol = 1e-6) "
      "unless --rtol, --atol or --method are given");
  AddSystemFlags(build_cmd, build_flags);
  build_cmd->add_option("--out", build.out_path, "model file to write")
      ->type_name("FILE")
      ->required();
  build_cmd->add_option("--grid", build.grid, "points per axis: N, or N1,N2,N3 per axis")
      ->type_name("N")
      ->capture_default_str();
  build_cmd
      ->add_option("--domain", build.domain,
                   "grid range of a coordinate, repeatable (default: the system's domain)")
      ->type_name("NAME=LO:HI")
      ->allow_extra_args(false);
  build_cmd->add_option("--classifier", build.classifier, "classifier kind: fast, truth or svm")
      ->capture_default_str();
  build_cmd
      ->add_option("--svm-train", build.svm.train_points,
                   "svm: random grid points the final model trains on")
      ->capture_default_str();
  build_cmd
      ->add_option("--svm-search", build.svm.search_points,
                   "svm: the first of them, to train each (C, gamma) candidate on")
      ->capture_default_str();
  build_cmd
      ->add_option("--svm-validation", build.svm.validation_points,
                   "svm: further held-out grid points to choose C and gamma on")
      ->capture_default_str();
  build_cmd->add_option("--svm-c", build.svm.c_values, "svm: candidate C values")
      ->delimiter(',')
      ->capture_default_str();
  build_cmd
      ->add_option("--svm-gamma", build.svm.gamma_values,
                   "svm: candidate RBF gamma values (features scaled to [-1, 1])")
      ->delimiter(',')
      ->capture_default_str();
  build_cmd->add_option("--threads", build.threads, "labeling threads")->capture_default_str();
  build_cmd
      ->add_option("--check-samples", build.check_samples,
                   "ground-truth states for each accuracy figure (random, boundary)")
      ->capture_default_str();
  build_cmd->add_option("--seed", build.seed, "seed of the accuracy states")
      ->check(kNonNegative)
      ->capture_default_str();
  build_cmd->add_option("--chunk", build.chunk, "grid points per labeling chunk")
      ->capture_default_str();
  build_cmd
      ->add_option("--refine", build.refine,
                   "fast: refine boundary cells (mixed corner labels) this many times per axis, "
                   "labeling their new points with the ground truth; 1 = no refinement")
      ->capture_default_str();
  bool no_progress = false;
  build_cmd->add_flag("--no-progress", no_progress, "no progress line on stderr");

  attractor::BasinsCheckCommand check;
  SystemFlags check_flags;
  CLI::App* check_cmd = basins_cmd->add_subcommand(
      "check",
      "Accuracy of a model's classifier against the ground truth on fresh uniform random states "
      "and near-boundary states, and its query latency");
  AddSystemFlags(check_cmd, check_flags);
  check_cmd->add_option("FILE", check.path, "model file")->required();
  check_cmd->add_option("--samples", check.samples, "states for each accuracy figure")
      ->capture_default_str();
  check_cmd->add_option("--seed", check.seed, "random seed")
      ->check(kNonNegative)
      ->capture_default_str();
  check_cmd->add_option("--threads", check.threads, "ground-truth threads")->capture_default_str();
  check_cmd->add_flag("--json", check.json, "print one JSON object");

  attractor::BasinsClassifyCommand classify;
  SystemFlags classify_flags;
  CLI::App* classify_cmd = basins_cmd->add_subcommand(
      "classify",
      "Read observations 'x v phi' from stdin (one per line; blank and # lines skipped) and print "
      "the name of the basin's attractor (or 'undecided') per line, by the model's classifier");
  AddSystemFlags(classify_cmd, classify_flags);
  classify_cmd->add_option("FILE", classify.path, "model file")->required();

  attractor::BasinsPlotCommand plot;
  SystemFlags plot_flags;
  attractor::ReportCommand report;
  SystemFlags report_flags;
  CLI::App* report_cmd = app.add_subcommand(
      "report",
      "Figures and report of a training run directory: learning_curve.png, switch.png (+ csv, "
      "one controlled switch per stage policy, replayed) and report.md");
  AddSystemFlags(report_cmd, report_flags, /*with_domain=*/true);
  report_cmd
      ->add_option("RUN_DIR", report.run_dir,
                   "run directory (eval.csv, config.toml, "
                   "policy-F*.pb)")
      ->required();
  report_cmd
      ->add_option("--basin-model", report.basin_model,
                   "basin model of the run (default: the cached model of the system)")
      ->type_name("FILE");
  report_cmd->add_option("--seed", report.seed, "initial state of the replayed switches")
      ->check(kNonNegative)
      ->capture_default_str();
  report_cmd->add_option("--gnuplot", report.gnuplot, "gnuplot program")->capture_default_str();

  attractor::ReproductionCommand reproduction;
  SystemFlags reproduction_flags;
  CLI::App* reproduction_cmd = app.add_subcommand(
      "reproduction",
      "Report of a reproduction of the paper: REPRO_DIR holds one run directory per (algorithm, "
      "direction, seed[, variant]); writes table.csv, report.md, learning_curves.png, "
      "learning_curves_samples.png, switch_cem.png, switch_ddpg.png (+ csv) and basins.png "
      "into it; every variant V but the first gets its own figures, named *-V.png");
  AddSystemFlags(reproduction_cmd, reproduction_flags, /*with_domain=*/true);
  reproduction_cmd
      ->add_option("REPRO_DIR", reproduction.repro_dir,
                   "directory of run directories (each with eval.csv, config.toml, policy-F*.pb)")
      ->required();
  reproduction_cmd
      ->add_option("--basin-model", reproduction.basin_model,
                   "basin model of the runs (default: the cached model of the system)")
      ->type_name("FILE");
  reproduction_cmd->add_option("--gnuplot", reproduction.gnuplot, "gnuplot program")
      ->capture_default_str();

  attractor::EvaluatorOptions run;
  SystemFlags run_flags;
  bool run_no_report = false;
  CLI::App* run_cmd = app.add_subcommand(
      "run",
      "The evaluator process of a distributed run: evaluates the learner's policy after every "
      "episode (over DDS), publishes EvalReport, appends to eval.csv and at the end writes "
      "summary.json and the report");
  AddSystemFlags(run_cmd, run_flags, /*with_domain=*/true);
  attractor::dds::AddParticipantFlags(run_cmd, run.participant, "run id (DDS partition)")
      ->required();
  run_cmd->add_option("--run-dir", run.run_dir, "where eval.csv, summary.json and the report go")
      ->required();
  run_cmd->add_option("--eval-rollouts", run.eval.rollouts, "evaluation rollouts per policy")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  run_cmd
      ->add_option("--idle-timeout", run.idle_timeout,
                   "fail after this many seconds without a policy from the learner")
      ->capture_default_str();
  run_cmd
      ->add_option("--basin-model", run.basin_model,
                   "basin model for the reward (default: the cached model of the system)")
      ->type_name("FILE");
  run_cmd->add_flag("--no-report", run_no_report, "no figures and report.md at the end");
  run_cmd->add_flag("--every-episode", run.every_episode,
                    "evaluate every episode's policy, never skip when behind (complete learning "
                    "curves; the evaluator may finish well after the learner)");
  run_cmd->add_option("--gnuplot", run.gnuplot, "gnuplot program")->capture_default_str();

  CLI::App* plot_cmd = basins_cmd->add_subcommand(
      "plot",
      "Plot x-x' slices of a model's basins at several phases (the model's classifier on a "
      "raster, the attractors' orbits on top) with gnuplot to a PNG, and the raster as CSV "
      "'phi,x,v,label,name'");
  AddSystemFlags(plot_cmd, plot_flags);
  plot_cmd->add_option("FILE", plot.path, "model file")->required();
  plot_cmd->add_option("--out", plot.out_path, "PNG to write (atomically)")
      ->type_name("PNG")
      ->required();
  plot_cmd->add_option("--csv", plot.csv_path, "raster CSV to write (default: PNG path with .csv)")
      ->type_name("FILE");
  plot_cmd->add_option("--slices", plot.slices, "phases 2 pi k / N, k < N")
      ->type_name("N")
      ->capture_default_str();
  plot_cmd->add_option("--resolution", plot.resolution, "raster points per axis of a slice")
      ->capture_default_str();
  plot_cmd->add_option("--gnuplot", plot.gnuplot, "gnuplot program")->capture_default_str();

  if (const int status = attractor::cli::Parse(app, argc, argv, kProgram); status >= 0)
    return status;

  return attractor::cli::RunMain(kProgram, [&] {
    if (attractors_cmd->parsed()) {
      attractors.system = Resolve(attractors_flags);
      attractor::RunAttractors(attractors, std::cout);
    } else if (label_cmd->parsed()) {
      label.system = Resolve(label_flags);
      attractor::RunLabel(label, std::cin, std::cout);
    } else if (episode_cmd->parsed()) {
      episode.system = Resolve(episode_flags);
      attractor::RunEpisode(episode, std::cout);
    } else if (build_cmd->parsed()) {
      build.system = Resolve(build_flags);
      build.progress = !no_progress;
      build.stop = &attractor::cli::StopFlag();
      attractor::cli::InstallStopHandlers();
      return attractor::BuildBasinModel(build, std::cout, std::cerr);
    } else if (check_cmd->parsed()) {
      check.system = Resolve(check_flags);
      attractor::RunBasinsCheck(check, std::cout);
    } else if (report_cmd->parsed()) {
      report.system = Resolve(report_flags);
      attractor::RunReport(report, std::cout);
    } else if (reproduction_cmd->parsed()) {
      reproduction.system = Resolve(reproduction_flags);
      attractor::RunReproduction(reproduction, std::cout);
    } else if (run_cmd->parsed()) {
      run.system = Resolve(run_flags);
      run.report = !run_no_report;
      run.participant.name = "attractor-evaluator";
      attractor::Validate(run);
      attractor::SystemPtr system = attractor::BuildSystem(run.system);
      attractor::RewardBasins basins = attractor::PrepareRewardBasins(run.system, run.basin_model);
      attractor::cli::InstallStopHandlers();
      const auto out =
          attractor::RunEvaluator(system, basins, run, &std::cerr, &attractor::cli::StopFlag());
      std::cout << attractor::SuccessTable(out.run, out.result);
      std::cout << "evaluated " << out.evaluated << " of " << out.received << " policies (skipped "
                << out.skipped_versions.size() << ", rejected " << out.rejected
                << ")\nrun directory: " << run.run_dir << "\n";
      if (!out.finished) {
        std::cerr << kProgram << ": interrupted; the run directory holds the evaluations done\n";
        return attractor::cli::kExitInterrupted;
      }
    } else if (plot_cmd->parsed()) {
      plot.system = Resolve(plot_flags);
      attractor::RunBasinsPlot(plot, std::cout);
    } else if (classify_cmd->parsed()) {
      classify.system = Resolve(classify_flags);
      attractor::RunBasinsClassify(classify, std::cin, std::cout);
    }
    return attractor::cli::kExitOk;
  });
}
