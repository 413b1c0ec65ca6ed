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
#include "evaluator/dashboard_server.h"
#include "evaluator/eval_process.h"
#include "evaluator/reproduction_report.h"
#include "evaluator/robustness.h"
#include "evaluator/run_report.h"

namespace {

using attractor::SystemConfig;

constexpr char kProgram[] = "attractor-evaluator";

using attractor::cli::AddSystemFlags;
using attractor::cli::kNonNegative;
using attractor::cli::Resolve;
using attractor::cli::SystemFlags;

// A subcommand: its options, its system flags and its CLI::App (once added).
template <class Options>
struct Command {
  Options options;
  SystemFlags flags;
  CLI::App* app = nullptr;
};

// Every subcommand, filled in by parsing.
struct Commands {
  Command<attractor::AttractorsCommand> attractors;
  Command<attractor::LabelCommand> label;
  Command<attractor::EpisodeCommand> episode;
  Command<attractor::BasinBuildOptions> build;
  bool build_no_progress = false;
  Command<attractor::BasinsCheckCommand> check;
  Command<attractor::BasinsInfoCommand> info;
  Command<attractor::BasinsClassifyCommand> classify;
  Command<attractor::BasinsPlotCommand> plot;
  Command<attractor::ReportCommand> report;
  Command<attractor::ReproductionCommand> reproduction;
  Command<attractor::RobustnessCommand> robustness;
  Command<attractor::EvaluatorOptions> run;
  bool run_no_report = false;
  bool run_check_only = false;
  Command<attractor::ExportCommand> export_;
  Command<attractor::dashboard::ServeOptions> serve;
  double export_bound = 0.0;
  CLI::Option* export_bound_opt = nullptr;
};

// `attractors`: the attractors of the uncontrolled system.
void AddAttractorsCommand(CLI::App& app, Commands& c) {
  auto& o = c.attractors.options;
  CLI::App* cmd = c.attractors.app = app.add_subcommand(
      "attractors", "Find the attractors of the uncontrolled system and their basin fractions");
  AddSystemFlags(cmd, c.attractors.flags, /*with_domain=*/true);
  cmd->add_option("--samples", o.samples, "random initial states")->capture_default_str();
  cmd->add_option("--seed", o.seed, "random seed")->check(kNonNegative)->capture_default_str();
  cmd->add_flag("--json", o.json, "print one JSON object");
  CLI::Option* sweep =
      cmd->add_option("--sweep", o.sweep,
                      "attractors and basin fractions at N values of parameter NAME evenly "
                      "spaced from LO to HI (inclusive; N in [2, 1000]), matched across values "
                      "so that each keeps its name while it exists (README 'Bring your own "
                      "system'); progress on stderr")
          ->type_name("NAME=LO:HI:N");
  cmd->add_option("--match-tol", o.match_tol,
                  "sweep: attractors of consecutive values match within this many times their "
                  "scale max(1, |max_abs|)")
      ->needs(sweep)
      ->capture_default_str();
  cmd->add_option("--figure", o.figure,
                  "sweep: PNG to write (atomically): max|first variable| and basin fraction "
                  "(95% CI) per attractor against the parameter")
      ->type_name("PNG")
      ->needs(sweep);
  cmd->add_option("--gnuplot", o.gnuplot, "gnuplot program (--figure)")->capture_default_str();
}

// `label`: ground-truth labels of observations from stdin.
void AddLabelCommand(CLI::App& app, Commands& c) {
  auto& o = c.label.options;
  CLI::App* cmd = c.label.app = app.add_subcommand(
      "label",
      "Read observations 'x v phi' from stdin (one per line; blank and # lines skipped) and print "
      "'NAME TIME' per line: the attractor the free system settles on (or 'undecided') and the "
      "simulated time until the decision");
  AddSystemFlags(cmd, c.label.flags);
  cmd->add_option("--horizon", o.horizon, "max free-simulation time per observation")
      ->capture_default_str();
  cmd->add_flag("--json", o.json, "print one JSON object");
}

// `episode`: one episode with a constant action, as CSV.
void AddEpisodeCommand(CLI::App& app, Commands& c) {
  auto& o = c.episode.options;
  CLI::App* cmd = c.episode.app = app.add_subcommand(
      "episode",
      "Run one episode with a constant action and the ground-truth labeler as target-basin test; "
      "print CSV 'step,t,x,v,phi,action,reward': row 0 is the Phase-2 start (action and reward "
      "empty), then one row per control step, t = time since Phase 2 began; then the comment "
      "lines '# s0=x,v,phi phase1=T1' and '# reached=0|1 steps=N return=R'");
  AddSystemFlags(cmd, c.episode.flags, /*with_domain=*/true);
  cmd->add_option("--from", o.from, "initial attractor")->capture_default_str();
  cmd->add_option("--to", o.to, "target attractor")->capture_default_str();
  cmd->add_option("--bound", o.episode.bound, "action bound F (> 0)")->capture_default_str();
  cmd->add_option("--dt", o.episode.dt, "control step (> 0)")->capture_default_str();
  cmd->add_option("--t1", o.episode.t1, "Phase 1 base duration (>= 0)")->capture_default_str();
  cmd->add_option("--t2", o.episode.t2, "Phase 2 time limit (> 0)")->capture_default_str();
  cmd->add_option("--seed", o.seed, "episode seed (initial state, Phase 1 length)")
      ->check(kNonNegative)
      ->capture_default_str();
  cmd->add_option("--action", o.action, "constant action, clipped to [-F, F]")
      ->type_name("U")
      ->capture_default_str();
}

// The svm classifier's flags of `basins build`.
void AddSvmFlags(CLI::App* cmd, attractor::SvmFitOptions& svm) {
  cmd->add_option("--svm-train", svm.train_points,
                  "svm: random grid points the final model trains on")
      ->capture_default_str();
  cmd->add_option("--svm-search", svm.search_points,
                  "svm: the first of them, to train each (C, gamma) candidate on")
      ->capture_default_str();
  cmd->add_option("--svm-validation", svm.validation_points,
                  "svm: further held-out grid points to choose C and gamma on")
      ->capture_default_str();
  cmd->add_option("--svm-c", svm.c_values, "svm: candidate C values")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--svm-gamma", svm.gamma_values,
                  "svm: candidate RBF gamma values (features scaled to [-1, 1])")
      ->delimiter(',')
      ->capture_default_str();
}

// `basins build`: label a grid and write a basin model.
void AddBasinsBuildCommand(CLI::App& basins, Commands& c) {
  auto& o = c.build.options;
  CLI::App* cmd = c.build.app = basins.add_subcommand(
      "build",
      "Label a grid of observations with the ground truth (progress on stderr; Ctrl-C saves "
      "FILE.partial, rerunning continues it), measure the classifier's accuracy and write the "
      "model atomically. Labels use the labeler's integrator tolerances (rtol = atol = 1e-6) "
      "unless --rtol, --atol or --integrator are given");
  AddSystemFlags(cmd, c.build.flags, /*with_domain=*/false, "--integrator");
  cmd->add_option("--out", o.out_path, "model file to write")->type_name("FILE")->required();
  cmd->add_option("--grid", o.grid,
                  "points per axis: N, N1,N2,... per axis, or auto (50 up to 3 observation "
                  "dimensions, beyond that the largest N with N^d <= 200000)")
      ->type_name("N")
      ->capture_default_str();
  cmd->add_option("--domain", o.domain,
                  "grid range of a coordinate, repeatable (default: the system's domain)")
      ->type_name("NAME=LO:HI")
      ->allow_extra_args(false);
  cmd->add_option("--classifier", o.classifier,
                  "classifier kind: fast, truth or svm (--method grid)")
      ->capture_default_str();
  cmd->add_option("--method", o.method,
                  "grid: label a full grid (then refine or fit); adaptive: label a space-filling "
                  "sample, then batches where the nearest-neighbour classifier is least certain, "
                  "until --target-accuracy on held-out states or --max-labels (README 'Adaptive "
                  "basins')")
      ->check(CLI::IsMember({"grid", "adaptive"}))
      ->capture_default_str();
  cmd->add_option("--max-labels", o.adaptive.max_labels,
                  "adaptive: labeled simulations at most, held-out ones included (0: auto, 25000 "
                  "up to 3 observation dimensions, else 100000)")
      ->check(CLI::Range(0, attractor::kMaxAdaptiveLabels))
      ->capture_default_str();
  cmd->add_option("--target-accuracy", o.adaptive.target_accuracy,
                  "adaptive: stop once the lower end of the held-out accuracy's 95% interval "
                  "reaches this, in (0, 1)")
      ->capture_default_str();
  cmd->add_option("--initial-labels", o.adaptive.initial, "adaptive: the space-filling sample")
      ->check(CLI::Range(1, attractor::kMaxAdaptiveLabels))
      ->capture_default_str();
  cmd->add_option("--batch-labels", o.adaptive.batch, "adaptive: labels per batch")
      ->check(CLI::Range(1, attractor::kMaxAdaptiveLabels))
      ->capture_default_str();
  cmd->add_option("--held-out", o.adaptive.held_out,
                  "adaptive: uniform random labeled states kept back to estimate the accuracy")
      ->check(CLI::Range(1, attractor::kMaxAdaptiveLabels))
      ->capture_default_str();
  cmd->add_option("--path-samples", o.path_samples_per_period,
                  "adaptive: states kept per period from each labeled trajectory (0: none; "
                  "default 64 up to 3 observation dimensions, 4 beyond)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--path-periods", o.path_periods,
                  "adaptive: the periods of each labeled trajectory they are kept from")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  AddSvmFlags(cmd, o.svm);
  cmd->add_option("--threads", o.threads, "labeling threads")->capture_default_str();
  cmd->add_option("--check-samples", o.check_samples,
                  "ground-truth states for each accuracy figure (random, boundary)")
      ->capture_default_str();
  cmd->add_option("--seed", o.seed, "seed of the accuracy states")
      ->check(kNonNegative)
      ->capture_default_str();
  cmd->add_option("--chunk", o.chunk, "grid points per labeling chunk")->capture_default_str();
  cmd->add_option("--refine", o.refine,
                  "fast: refine boundary cells (mixed corner labels) this many times per axis, "
                  "labeling their new points with the ground truth; 1 = no refinement, 0 = auto "
                  "(2 up to 3 observation dimensions, else 1)")
      ->capture_default_str();
  cmd->add_flag("--no-progress", c.build_no_progress, "no progress line on stderr");
}

// `basins check`: a model's accuracy and latency.
void AddBasinsCheckCommand(CLI::App& basins, Commands& c) {
  auto& o = c.check.options;
  CLI::App* cmd = c.check.app = basins.add_subcommand(
      "check",
      "Accuracy of a model's classifier against the ground truth on fresh uniform random states "
      "and near-boundary states, and its query latency");
  AddSystemFlags(cmd, c.check.flags);
  cmd->add_option("FILE", o.path, "model file")->required();
  cmd->add_option("--samples", o.samples, "states for each accuracy figure")->capture_default_str();
  cmd->add_option("--seed", o.seed, "random seed")->check(kNonNegative)->capture_default_str();
  cmd->add_option("--threads", o.threads, "ground-truth threads")->capture_default_str();
  cmd->add_flag("--json", o.json, "print one JSON object");
}

// `basins info`: what a model file holds.
void AddBasinsInfoCommand(CLI::App& basins, Commands& c) {
  auto& o = c.info.options;
  CLI::App* cmd = c.info.app = basins.add_subcommand(
      "info",
      "What a model file holds, without simulating: classifier, dimension, attractors, labels "
      "used and the accuracy the model estimates for itself with its 95% interval");
  cmd->add_option("FILE", o.path, "model file")->required();
  cmd->add_flag("--json", o.json, "print one JSON object");
}

// `basins classify`: a model's labels of observations from stdin.
void AddBasinsClassifyCommand(CLI::App& basins, Commands& c) {
  CLI::App* cmd = c.classify.app = basins.add_subcommand(
      "classify",
      "Read observations 'x v phi' from stdin (one per line; blank and # lines skipped) and print "
      "the name of the basin's attractor (or 'undecided') per line, by the model's classifier");
  AddSystemFlags(cmd, c.classify.flags);
  cmd->add_option("FILE", c.classify.options.path, "model file")->required();
}

// `basins plot`: slices of a model's basins as PNG and CSV.
void AddBasinsPlotCommand(CLI::App& basins, Commands& c) {
  auto& o = c.plot.options;
  CLI::App* cmd = c.plot.app = basins.add_subcommand(
      "plot",
      "Plot x-x' slices of a model's basins at several phases (the model's classifier on a "
      "raster, the attractors' orbits on top) with gnuplot to a PNG, and the raster as CSV "
      "'phi,x,v,label,name'");
  AddSystemFlags(cmd, c.plot.flags);
  cmd->add_option("FILE", o.path, "model file")->required();
  cmd->add_option("--out", o.out_path, "PNG to write (atomically)")->type_name("PNG")->required();
  cmd->add_option("--csv", o.csv_path, "raster CSV to write (default: PNG path with .csv)")
      ->type_name("FILE");
  cmd->add_option("--slices", o.slices, "phases 2 pi k / N, k < N")
      ->type_name("N")
      ->capture_default_str();
  cmd->add_option("--resolution", o.resolution, "raster points per axis of a slice")
      ->capture_default_str();
  cmd->add_option("--gnuplot", o.gnuplot, "gnuplot program")->capture_default_str();
}

// `basins` and its subcommands.
void AddBasinsCommand(CLI::App& app, Commands& c) {
  CLI::App* basins =
      app.add_subcommand("basins", "Build, check and use basin models (labeled grids)");
  basins->require_subcommand(1);
  AddBasinsBuildCommand(*basins, c);
  AddBasinsCheckCommand(*basins, c);
  AddBasinsInfoCommand(*basins, c);
  AddBasinsClassifyCommand(*basins, c);
  AddBasinsPlotCommand(*basins, c);
}

// `report`: figures and report of a run directory.
void AddReportCommand(CLI::App& app, Commands& c) {
  auto& o = c.report.options;
  CLI::App* cmd = c.report.app = app.add_subcommand(
      "report",
      "Figures and report of a training run directory: learning_curve.png, switch.png (+ csv, "
      "one controlled switch per stage policy, replayed) and report.md");
  AddSystemFlags(cmd, c.report.flags, /*with_domain=*/true);
  cmd->add_option("RUN_DIR", o.run_dir,
                  "run directory (eval.csv, config.toml, "
                  "policy-F*.pb)")
      ->required();
  cmd->add_option("--basin-model", o.basin_model,
                  "basin model of the run (default: the cached model of the system)")
      ->type_name("FILE");
  cmd->add_option("--seed", o.seed, "initial state of the replayed switches")
      ->check(kNonNegative)
      ->capture_default_str();
  cmd->add_option("--gnuplot", o.gnuplot, "gnuplot program")->capture_default_str();
}

// `robustness`: a run's policies under model mismatch.
void AddRobustnessCommand(CLI::App& app, Commands& c) {
  auto& o = c.robustness.options;
  CLI::App* cmd = c.robustness.app = app.add_subcommand(
      "robustness",
      "Replay each stage's final policy of a run directory (verified success) under each system "
      "parameter scaled by 0.8, 0.9, 1.1, 1.2 (the plant; the policy and its reward classifier "
      "keep the model), sensor noise of 1%, 5%, 10% of each variable's domain width, a one-step "
      "action delay and an actuator gain of 0.8 and 1.2; writes robustness.csv, robustness.json "
      "and robustness.png into it and prints the table");
  AddSystemFlags(cmd, c.robustness.flags, /*with_domain=*/true);
  cmd->add_option("RUN_DIR", o.run_dir, "run directory (config.toml, policy-F*.pb)")->required();
  cmd->add_option("--basin-model", o.basin_model,
                  "basin model of the run (default: the cached model of the system)")
      ->type_name("FILE");
  cmd->add_option("--rollouts", o.rollouts, "rollouts per stage and perturbation (>= 1)")
      ->check(CLI::Range(1, attractor::kMaxEvalRollouts))
      ->capture_default_str();
  cmd->add_option("--seed", o.seed,
                  "base seed of the initial states (default: the runs' evaluation seed, so the "
                  "nominal row repeats the run's final evaluation)")
      ->check(kNonNegative)
      ->capture_default_str();
  cmd->add_option("--param-scales", o.param_scales,
                  "the factors each system parameter is scaled by, one at a time (comma "
                  "separated; 1 replays the model through the plant's own discovery and "
                  "labeler)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_flag("--json", o.json, "print robustness.json instead of the table");
  cmd->add_option("--gnuplot", o.gnuplot, "gnuplot program")->capture_default_str();
}

// `reproduction`: report of a directory of run directories.
void AddReproductionCommand(CLI::App& app, Commands& c) {
  auto& o = c.reproduction.options;
  CLI::App* cmd = c.reproduction.app = app.add_subcommand(
      "reproduction",
      "Report of a reproduction of the paper: REPRO_DIR holds one run directory per (algorithm, "
      "direction, seed[, variant]); writes table.csv, report.md, learning_curves.png, "
      "learning_curves_samples.png, switch_cem.png, switch_ddpg.png (+ csv) and basins.png "
      "into it; every variant V but the first gets its own figures, named *-V.png");
  AddSystemFlags(cmd, c.reproduction.flags, /*with_domain=*/true);
  cmd->add_option("REPRO_DIR", o.repro_dir,
                  "directory of run directories (each with eval.csv, config.toml, policy-F*.pb)")
      ->required();
  cmd->add_option("--basin-model", o.basin_model,
                  "basin model of the runs (default: the cached model of the system)")
      ->type_name("FILE");
  cmd->add_option("--gnuplot", o.gnuplot, "gnuplot program")->capture_default_str();
}

// `run`: the evaluator process of a distributed run.
void AddRunCommand(CLI::App& app, Commands& c) {
  auto& o = c.run.options;
  CLI::App* cmd = c.run.app = app.add_subcommand(
      "run",
      "The evaluator process of a distributed run: evaluates the learner's policy after every "
      "episode (over DDS), publishes EvalReport, appends to eval.csv and at the end writes "
      "summary.json and the report");
  AddSystemFlags(cmd, c.run.flags, /*with_domain=*/true);
  attractor::dds::AddParticipantFlags(cmd, o.participant, "run id (DDS partition)")->required();
  cmd->add_option("--run-dir", o.run_dir, "where eval.csv, summary.json and the report go")
      ->required();
  cmd->add_option("--eval-rollouts", o.eval.rollouts, "evaluation rollouts per policy")
      ->check(CLI::Range(1, attractor::kMaxEvalRollouts))
      ->capture_default_str();
  cmd->add_option("--idle-timeout", o.idle_timeout,
                  "fail after this many seconds without a policy from the learner")
      ->capture_default_str();
  cmd->add_option("--basin-model", o.basin_model,
                  "basin model for the reward (default: the cached model of the system)")
      ->type_name("FILE");
  cmd->add_flag("--no-report", c.run_no_report, "no figures and report.md at the end");
  cmd->add_flag("--every-episode", o.every_episode,
                "evaluate every episode's policy, never skip when behind (complete learning "
                "curves; the evaluator may finish well after the learner)");
  cmd->add_option("--gnuplot", o.gnuplot, "gnuplot program")->capture_default_str();
  cmd->add_flag("--check-only", c.run_check_only,
                "only check the flags and --run-dir (no evaluations in it; with --resume: one "
                "to continue), then exit 0 (deploy/train, before it starts any process)");
  cmd->add_flag("--resume", o.resume,
                "rejoin the run of --run-dir after this evaluator stopped or was killed: "
                "continue its eval.csv (episodes already evaluated are not repeated), the "
                "policies it had received first (README 'Distributed runtime')");
}

// `export`: a policy file as an ONNX model or a C header.
void AddExportCommand(CLI::App& app, Commands& c) {
  auto& o = c.export_.options;
  CLI::App* cmd = c.export_.app = app.add_subcommand(
      "export",
      "Write a policy file (policy-F<b>.pb) as an ONNX model or a C99 header computing the "
      "deployed map: observation scaling by the system's domain, the network, tanh, times F, "
      "clipped to [-F, F] (README 'Export a policy')");
  AddSystemFlags(cmd, c.export_.flags, /*with_domain=*/true);
  cmd->add_option("POLICY", o.path, "policy file (pb::NetworkParams)")->required();
  cmd->add_option("--format", o.format,
                  "onnx (input obs [N, obs_dim], output action [N, 1], opset 10) or c-header "
                  "(void attractor_policy(const float obs[], float* action))")
      ->check(CLI::IsMember({"onnx", "c-header"}))
      ->required();
  cmd->add_option("--out", o.out_path, "file to write (atomically)")->type_name("FILE")->required();
  c.export_bound_opt =
      cmd->add_option("--bound", c.export_bound,
                      "action bound F (> 0; default: the one in the file name policy-F<b>.pb)");
  cmd->add_flag("--force", o.force, "overwrite an existing --out file");
}

// `serve`: the web dashboard of runs.
void AddServeCommand(CLI::App& app, Commands& c) {
  auto& o = c.serve.options;
  CLI::App* cmd = c.serve.app = app.add_subcommand(
      "serve",
      "Serve a live web dashboard of runs (README 'Watch a run live'): learning curves, DDS "
      "counters, actors and faults, status, success table and switch figure, from run "
      "directories as they grow and, with --run-id, from the run's DDS domain");
  cmd->add_option("RUN_DIR", o.run_dirs, "run directories to show side by side");
  attractor::dds::AddParticipantFlags(
      cmd, o.participant,
      "also join this run on DDS (loopback only): evaluation reports, which processes are "
      "alive, lost or restarted");
  cmd->add_option("--listen", o.listen,
                  "ADDR:PORT to serve on (port 0: any free port); anything but 127.x.x.x is "
                  "served without authentication, with a warning")
      ->capture_default_str();
  cmd->add_option("--stale-after", o.stale_after,
                  "a run without summary.json whose files have not changed for this many "
                  "seconds is shown as stopped")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

// Runs the dashboard (`serve`) until SIGINT or SIGTERM.
int RunServeCommand(Commands& c) {
  auto& o = c.serve.options;
  if (o.participant.run_id.empty() && c.serve.app->count("--dds-domain"))
    throw attractor::InputError("--dds-domain needs --run-id");
  // A secured run is read as its third-party "client" identity (deploy/security),
  // which may read EvalReport.
  if (o.participant.run_id.empty() && !o.participant.security_dir.empty())
    throw attractor::InputError("--dds-security needs --run-id");
  if (!o.participant.run_id.empty()) {
    if (o.participant.identity.empty()) o.participant.identity = "client";
    attractor::dds::CheckParticipantOptions(o.participant);
  }
  attractor::cli::InstallStopHandlers();
  return attractor::dashboard::RunServe(o, std::cout, std::cerr, &attractor::cli::StopFlag());
}

// Runs `basins build`; its exit status.
int RunBasinsBuild(Commands& c) {
  auto& o = c.build.options;
  o.system = Resolve(c.build.flags);
  o.progress = !c.build_no_progress;
  o.stop = &attractor::cli::StopFlag();
  attractor::cli::InstallStopHandlers();
  return attractor::BuildBasinModel(o, std::cout, std::cerr);
}

// Runs the evaluator process (`run`); its exit status.
int RunEvaluatorProcess(Commands& c) {
  auto& o = c.run.options;
  o.system = Resolve(c.run.flags);
  o.report = !c.run_no_report;
  o.participant.name = "attractor-evaluator";
  if (o.participant.identity.empty()) o.participant.identity = "evaluator";
  if (!c.run_check_only) attractor::dds::CheckParticipantOptions(o.participant);
  attractor::Validate(o);
  if (c.run_check_only) {
    if (o.resume)
      attractor::CheckResumableEvaluations(o);
    else
      attractor::CheckNoRun(o.run_dir, attractor::RunWriter::kEvaluator);
    return attractor::cli::kExitOk;
  }
  // A --resume that cannot continue is refused before the basin model loads.
  if (o.resume) attractor::CheckResumableEvaluations(o);
  attractor::SystemPtr system = attractor::BuildSystem(o.system);
  attractor::RewardBasins basins = attractor::PrepareRewardBasins(o.system, o.basin_model);
  attractor::cli::InstallStopHandlers();
  const auto out =
      attractor::RunEvaluator(system, basins, o, &std::cerr, &attractor::cli::StopFlag());
  std::cout << attractor::SuccessTable(out.run, out.result);
  std::cout << "evaluated " << out.evaluated << " of " << out.received << " policies (skipped "
            << out.skipped_versions.size() << ", rejected " << out.rejected << ")\nrun "
            << out.result.status << (out.result.reason.empty() ? "" : ": " + out.result.reason)
            << "\nrun directory: " << o.run_dir << "\n";
  if (!out.finished) {
    std::cerr << kProgram << ": interrupted; the run directory holds the evaluations done\n";
    return attractor::cli::kExitInterrupted;
  }
  return attractor::cli::kExitOk;
}

// Runs the parsed subcommand; its exit status.
int RunParsed(Commands& c) {
  if (c.attractors.app->parsed()) {
    c.attractors.options.system = Resolve(c.attractors.flags);
    attractor::RunAttractors(c.attractors.options, std::cout, &std::cerr);
  } else if (c.label.app->parsed()) {
    c.label.options.system = Resolve(c.label.flags);
    attractor::RunLabel(c.label.options, std::cin, std::cout);
  } else if (c.episode.app->parsed()) {
    c.episode.options.system = Resolve(c.episode.flags);
    attractor::RunEpisode(c.episode.options, std::cout);
  } else if (c.build.app->parsed()) {
    return RunBasinsBuild(c);
  } else if (c.info.app->parsed()) {
    attractor::RunBasinsInfo(c.info.options, std::cout);
  } else if (c.check.app->parsed()) {
    c.check.options.system = Resolve(c.check.flags);
    attractor::RunBasinsCheck(c.check.options, std::cout);
  } else if (c.report.app->parsed()) {
    c.report.options.system = Resolve(c.report.flags);
    attractor::RunReport(c.report.options, std::cout);
  } else if (c.robustness.app->parsed()) {
    c.robustness.options.system = Resolve(c.robustness.flags);
    attractor::RunRobustness(c.robustness.options, std::cout, &std::cerr);
  } else if (c.reproduction.app->parsed()) {
    c.reproduction.options.system = Resolve(c.reproduction.flags);
    attractor::RunReproduction(c.reproduction.options, std::cout);
  } else if (c.run.app->parsed()) {
    return RunEvaluatorProcess(c);
  } else if (c.plot.app->parsed()) {
    c.plot.options.system = Resolve(c.plot.flags);
    attractor::RunBasinsPlot(c.plot.options, std::cout);
  } else if (c.export_.app->parsed()) {
    c.export_.options.system = Resolve(c.export_.flags);
    if (c.export_bound_opt->count()) c.export_.options.bound = c.export_bound;
    attractor::RunExport(c.export_.options, std::cout);
  } else if (c.serve.app->parsed()) {
    return RunServeCommand(c);
  } else if (c.classify.app->parsed()) {
    c.classify.options.system = Resolve(c.classify.flags);
    attractor::RunBasinsClassify(c.classify.options, std::cin, std::cout);
  }
  return attractor::cli::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Attractors, ground-truth basin labels, single episodes and basin models of a forced "
      "system.",
      kProgram};
  app.require_subcommand(1);
  Commands commands;
  AddAttractorsCommand(app, commands);
  AddLabelCommand(app, commands);
  AddEpisodeCommand(app, commands);
  AddBasinsCommand(app, commands);
  AddReportCommand(app, commands);
  AddReproductionCommand(app, commands);
  AddRobustnessCommand(app, commands);
  AddRunCommand(app, commands);
  AddExportCommand(app, commands);
  AddServeCommand(app, commands);

  if (const int status = attractor::cli::Parse(app, argc, argv, kProgram); status >= 0)
    return status;
  return attractor::cli::RunMain(kProgram, [&] { return RunParsed(commands); });
}
