#include "learner/learner_cli.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "common/atomic_file.h"
#include "common/basins/build.h"
#include "common/basins/reward_basins.h"
#include "common/cli/noise_flags.h"
#include "common/cli/run_main.h"
#include "common/cli/system_flags.h"
#include "common/dds/cli_flags.h"
#include "common/errors.h"
#include "common/format.h"
#include "common/proto_convert.h"
#include "common/systems.h"
#include "learner/checkpoint.h"
#include "learner/dds_trainer.h"
#include "learner/trainer.h"

namespace {

constexpr char kProgram[] = "attractor-learner";

// "F1,F2,...": decimal numbers (no hex, no empty item, no trailing comma),
// each in [kMinBound, kMaxBound].
constexpr double kMinBound = 1e-6, kMaxBound = 1e6;
std::vector<double> ParseBounds(const std::string& text) {
  std::vector<double> out;
  if (text.empty()) return out;
  size_t pos = 0;
  while (true) {
    const size_t comma = text.find(',', pos);
    const std::string item = text.substr(pos, comma == std::string::npos ? comma : comma - pos);
    double v = 0.0;
    const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || ec != std::errc() || end != item.data() + item.size())
      throw attractor::InputError("--bounds: '" + item + "' is not a decimal number" +
                                  (item.empty() ? " (an empty item: a stray comma?)" : ""));
    if (std::isfinite(v) && v > 0.0 && (v < kMinBound || v > kMaxBound))
      throw attractor::InputError("--bounds: " + item + " is outside [" +
                                  attractor::ShortestNumber(kMinBound) + ", " +
                                  attractor::ShortestNumber(kMaxBound) + "]");
    out.push_back(v);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return out;
}

// The distributed learner's files in the run directory (common/run/run_dir.h):
// a fresh run refuses a directory that holds a learner's run and writes
// config.toml; --resume needs the run and the same configuration.
void PrepareDistributedRunDir(const std::string& dir, const std::string& config_toml, bool resume) {
  if (resume) return attractor::CheckResumable(dir, config_toml);
  attractor::CreateRunDirectory(dir, attractor::RunWriter::kLearner);
  attractor::WriteFileAtomically(attractor::RunFile(dir, "config.toml"), config_toml);
}

// What the command line asks for.
struct LearnerCommand {
  attractor::cli::SystemFlags flags;
  attractor::learner::TrainerConfig config;
  attractor::learner::DdsRunOptions dds;
  bool in_process = false, json = false, resume = false, prepare_basins = false,
       record_trajectories = false, save_checkpoint = false;
  std::string bounds = "4,2,1", run_dir, basin_model, check_run_dir;
  // The system as given (a built-in name or a system file's path), for config.toml.
  std::string system_source;
  // The constraints' text flags (common/constraints.h), parsed in Resolve.
  std::vector<std::string> state_limits;
  std::string bound_schedule;
  // --randomize items (common/randomization.h), parsed in Resolve.
  std::vector<std::string> randomize;
};

// The episode constraints (common/constraints.h): the actors and the
// evaluator get them with the episode config of every snapshot.
void AddConstraintFlags(CLI::App& app, LearnerCommand& command) {
  attractor::Constraints& c = command.config.episode.constraints;
  app.add_option_function<double>(
         "--impulse-budget", [&c](const double& v) { c.impulse_budget = v; },
         "I > 0: sum |a| dt over the control phase at most I; once spent the actuator gives 0 "
         "for the rest of the episode")
      ->type_name("I");
  app.add_option("--state-limit", command.state_limits,
                 "NAME=LO:HI (repeatable): leaving the box (checked after each control step) "
                 "ends the episode as a failure with reward -|a| dt - P")
      ->type_name("NAME=LO:HI")
      ->allow_extra_args(false);
  app.add_option("--limit-penalty", c.limit_penalty,
                 "P >= 0: the penalty of leaving a --state-limit box")
      ->capture_default_str();
  app.add_option_function<double>(
         "--slew-limit", [&c](const double& v) { c.slew_limit = v; },
         "R > 0: |a_t - a_{t-1}| <= R per control step, the first from 0")
      ->type_name("R");
  app.add_option("--bound-schedule", command.bound_schedule,
                 "T1:F1,T2:F2,...: the bound F1 from control time T1 = 0, F2 from T2, ...; the "
                 "effective bound is min(stage bound, schedule bound)")
      ->type_name("T:F,...");
  app.add_option(
         "--randomize", command.randomize,
         "NAME=LO:HI or NAME=*LO:HI (repeatable): domain randomization, each episode "
         "draws the system parameter NAME uniformly from [LO, HI] (absolute) or from LO..HI "
         "times its nominal value (*), from the episode's seed; reward and s0 by the drawn "
         "system's ground truth; evaluation stays on the nominal system")
      ->type_name("NAME=LO:HI")
      ->allow_extra_args(false);
  app.add_flag("--record-trajectories", command.record_trajectories,
               "write every training trajectory (the ones learned from) to "
               "<run dir>/trajectories.pb (length-delimited Trajectory records)");
  app.add_flag("--save-checkpoint", command.save_checkpoint,
               "in-process: write <run dir>/checkpoint.pb as the distributed learner does "
               "(every --checkpoint-every episodes and at each stage end; DDPG's is the file "
               "--init-critic reads)");
}

void AddFlags(CLI::App& app, LearnerCommand& command) {
  using namespace attractor;
  cli::SystemFlags& flags = command.flags;
  learner::TrainerConfig& config = command.config;
  learner::DdsRunOptions& dds = command.dds;
  bool &in_process = command.in_process, &json = command.json, &resume = command.resume,
       &prepare_basins = command.prepare_basins;
  std::string &bounds = command.bounds, &run_dir = command.run_dir,
              &basin_model = command.basin_model;
  cli::AddSystemFlags(&app, flags, /*with_domain=*/true);
  app.add_flag("--in-process", in_process,
               "run rollouts, learner and evaluation in this process (no DDS)");
  dds::AddParticipantFlags(&app, dds.participant,
                           "distributed run over DDS: the run id (DDS partition) actors join");
  app.add_option("--idle-timeout", dds.idle_timeout,
                 "distributed: fail after this many seconds without any trajectory")
      ->capture_default_str();
  app.add_option("--publish-every", dds.publish_every,
                 "distributed ddpg: updates between policy publications")
      ->capture_default_str();
  app.add_option("--max-staleness", dds.max_staleness,
                 "distributed ddpg: drop trajectories more than this many publications behind, "
                 "beyond what their actor's round trip takes (negative: never)")
      ->capture_default_str();
  app.add_option("--max-per-version", dds.max_trajectories_per_version,
                 "distributed ddpg: trajectories an actor publishes per policy version before "
                 "it waits for a newer one (0: no limit)")
      ->capture_default_str();
  app.add_option("--min-actors", dds.min_actors,
                 "distributed: publish the first policy only once this many actors have joined "
                 "(fails after --idle-timeout; 0: at once)")
      ->capture_default_str();
  app.add_flag("--resume", resume,
               "distributed: continue the run in --run-dir from its checkpoint.pb (same "
               "configuration required)");
  // Not given: at most 5% of the wall time on checkpoints (a full DDPG
  // replay buffer makes one ~0.2 s); given: exactly every N episodes.
  config.checkpoint_time_share = 0.05;
  app.add_option("--checkpoint-every", config.checkpoint_every,
                 "episodes between checkpoints (also at the end of every stage; distributed, and "
                 "in-process with --save-checkpoint); not given: a due checkpoint waits while "
                 "checkpoints would take more than 5% of the wall time")
      ->capture_default_str()
      ->each([&config](const std::string&) { config.checkpoint_time_share = 0.0; });
  app.add_option("--reward", config.episode.reward,
                 "reward classifier: model (the basin model's) or boundary-truth (the ground "
                 "truth in the grid's boundary cells and outside the model's domain; actors and "
                 "evaluator follow the learner)")
      ->default_str("model");
  app.add_option("--variant", config.variant,
                 "label of a variant of the paper's settings (config.toml; reproduction tables)");
  app.add_option("--algo", config.algo, "cem or ddpg")->capture_default_str();
  app.add_option("--from", config.from, "initial attractor")->capture_default_str();
  app.add_option("--to", config.to, "target attractor")->capture_default_str();
  app.add_option("--bounds", bounds, "the curriculum of action bounds F, comma separated")
      ->capture_default_str();
  app.add_option("--episodes", config.episodes, "episodes per bound")->capture_default_str();
  app.add_option("--t1", config.episode.t1,
                 "episode Phase 1 base duration (uncontrolled settling; finite >= 0)")
      ->capture_default_str();
  app.add_option("--t2", config.episode.t2, "episode Phase 2 (control) time limit (finite > 0)")
      ->capture_default_str();
  app.add_option("--success-reward", config.episode.success_reward,
                 "reward for reaching the target basin (finite > 0; the paper's 100); scale it "
                 "with the impulse a switch needs")
      ->capture_default_str();
  app.add_option("--seed", config.seed, "random seed (networks, episodes, noise)")
      ->check(cli::kNonNegative)
      ->capture_default_str();
  app.add_option("--run-dir", run_dir,
                 "where eval.csv, summary.json and config.toml go "
                 "(default runs/<algo>-<from>-<to>-seed<N>)");
  app.add_option("--eval-rollouts", config.eval.rollouts, "evaluation rollouts per episode")
      ->capture_default_str();
  AddNoiseFlags(&app, config.noise);
  app.add_option("--cem-trajectories", config.cem.trajectories,
                 "cem: trajectories per episode (N; distributed: from all actors together)")
      ->capture_default_str();
  app.add_option("--cem-elite-fraction", config.cem.elite_fraction,
                 "cem: fraction p of the successful trajectories' (s, a) pairs kept, by return")
      ->capture_default_str();
  app.add_option("--cem-epochs", config.cem.fit.epochs, "cem: passes over the elite per episode")
      ->capture_default_str();
  app.add_option("--cem-archive", config.cem.archive_episodes,
                 "cem variant: choose the elite from the last N episodes' successful pairs "
                 "(paper: 1)")
      ->capture_default_str();
  app.add_option("--cem-target", config.cem.target,
                 "cem: the fit's target for an elite (s, a) pair: unclipped (the actor's "
                 "F (pi(s) + noise) before clipping; the paper variant's default, README 'CEM "
                 "ablation') or clipped (the applied a / F; the earlier default; 'action' is "
                 "its old name)")
      ->capture_default_str();
  // The CEM ablation (README, "CEM ablation"): one switch per choice the
  // paper does not fix; each default is today's behaviour.
  app.add_option("--cem-elite", config.cem.elite,
                 "cem ablation: pairs (the p of the successful trajectories' (s, a) pairs with "
                 "the largest returns) or trajectories (the successful trajectories with return "
                 "> --cem-rho, the best p of them, all their pairs)")
      ->capture_default_str();
  app.add_option("--cem-rho", config.cem.rho,
                 "cem ablation: the return threshold of --cem-elite trajectories")
      ->capture_default_str();
  app.add_option("--cem-adam", config.cem.adam,
                 "cem ablation: carry (the policy's Adam state goes on across bound stages) or "
                 "restart (a fresh Adam at each stage)")
      ->capture_default_str();
  app.add_option("--cem-no-success", config.cem.no_success,
                 "cem ablation: when no trajectory of an episode qualifies: skip (no update, "
                 "the same policy again) or fit (fit the elite of all its trajectories by "
                 "return)")
      ->capture_default_str();
  app.add_option("--cem-start", config.cem.start,
                 "cem ablation, in-process only: basin (training episodes start uniform in the "
                 "initial attractor's basin) or attractor (from its stroboscopic point at phi = "
                 "0, one fixed state); evaluation always samples the basin")
      ->capture_default_str();
  app.add_option("--eval-start", config.eval_start,
                 "in-process evaluation episodes start in the initial attractor's basin (basin; "
                 "the paper) or from its stroboscopic point at phi = 0 (attractor; a diagnostic "
                 "of --cem-start attractor)")
      ->capture_default_str();
  app.add_option("--updates-per-step", config.updates_per_step,
                 "ddpg: learner updates per environment step")
      ->capture_default_str();
  app.add_option("--ddpg-preact-penalty", config.ddpg.ddpg.preact_penalty,
                 "ddpg variant: add this times the mean squared pre-tanh output of the actor to "
                 "its loss, keeping tanh out of saturation (paper: 0)")
      ->capture_default_str();
  app.add_option("--init-policy", config.init_policy,
                 "start training from this policy (a run's policy-F<bound>.pb): CEM's policy, "
                 "DDPG's actor and target actor; the optimizers start fresh (README 'Transfer')")
      ->type_name("FILE");
  app.add_option("--init-critic", config.init_critic,
                 "ddpg: start the critic and target critic from this DDPG checkpoint.pb's critic "
                 "(it may be of another system; the networks must fit)")
      ->type_name("FILE");
  app.add_option("--basin-model", basin_model,
                 "basin model for the reward (default: the cached model of this system, built "
                 "on first use)")
      ->type_name("FILE");
  AddConstraintFlags(app, command);
  app.add_flag("--json", json,
               "in-process: print summary.json instead of the success table (distributed: the "
               "evaluator writes summary.json)");
  app.add_flag("--prepare-basins", prepare_basins,
               "load (or build and cache) the basin model of this system, print its path and "
               "exit (deploy/train runs this before it starts actors)");
  app.add_option("--check-run-dir", command.check_run_dir,
                 "exit 2 (one line) if DIR already holds a run, 0 otherwise (deploy/train "
                 "runs this before it starts any process)")
      ->type_name("DIR");
}

// The training settings of the command line (checked before the basin model
// is loaded, which may mean building it); the run directory defaults to
// runs/<algo>-<from>-<to>-seed<N>.
void Resolve(LearnerCommand& c, const attractor::DynamicalSystem& system,
             const attractor::SystemConfig& system_config) {
  using namespace attractor;
  learner::Validate(c.dds);
  c.config.bounds = ParseBounds(c.bounds);
  if (!(std::isfinite(c.config.episode.t2) && c.config.episode.t2 > 0))
    throw InputError("--t2 must be a finite number > 0");
  if (!(std::isfinite(c.config.episode.success_reward) && c.config.episode.success_reward > 0))
    throw InputError("--success-reward must be a finite number > 0");
  if (!(std::isfinite(c.config.episode.t1) && c.config.episode.t1 >= 0))
    throw InputError("--t1 must be a finite number >= 0");
  c.config.integrator = system_config.integrator;
  c.config.episode.domain = ResolveDomain(system, system_config);
  Constraints& constraints = c.config.episode.constraints;
  for (const std::string& text : c.state_limits)
    constraints.state_limits.push_back(ParseStateLimit(text));
  if (!c.bound_schedule.empty()) constraints.bound_schedule = ParseBoundSchedule(c.bound_schedule);
  Validate(constraints, system);
  std::vector<ParamRange>& ranges = c.config.episode.randomization.ranges;
  for (const std::string& text : c.randomize) ranges.push_back(ParseParamRange(text, system));
  if (!ranges.empty() && !c.config.episode.reward.empty() && c.config.episode.reward != "model")
    throw InputError("--randomize: the reward is the drawn system's ground truth; --reward " +
                     c.config.episode.reward + " does not apply");
  if (!ranges.empty() && c.config.algo == "cem" && c.config.cem.start != "basin")
    throw InputError("--randomize needs --cem-start basin (s0 in the drawn system's basin)");
  for (size_t i = 0; i < ranges.size(); ++i) {
    for (size_t j = 0; j < i; ++j)
      if (ranges[j].name == ranges[i].name)
        throw InputError("--randomize '" + c.randomize[i] + "': '" + ranges[i].name +
                         "' given twice");
    for (double v : {ranges[i].lo, ranges[i].hi}) {
      try {
        WithParams(system, {{ranges[i].name, v, ""}});
      } catch (const InputError& e) {
        throw InputError("--randomize '" + c.randomize[i] + "': the system refuses " +
                         ranges[i].name + "=" + ShortestNumber(v) + ": " + e.what());
      }
    }
  }
  if (c.run_dir.empty())
    c.run_dir = "runs/" + c.config.algo + "-" + c.config.from + "-" + c.config.to + "-seed" +
                std::to_string(c.config.seed);
  if (c.record_trajectories) c.config.trajectories_path = RunFile(c.run_dir, "trajectories.pb");
}

// The run directory can take this run's files: checked before any work (the
// basin model's build, training), again when each mode prepares it.
void CheckOutputs(const LearnerCommand& c) {
  using namespace attractor;
  if (!c.resume) CheckNoRun(c.run_dir, c.in_process ? RunWriter::kInProcessLearner : RunWriter::kLearner);
  CheckRunDirectoryWritable(c.run_dir);
  if (!c.config.trajectories_path.empty() && !c.resume) CheckNoTrajectoryLog(c.config.trajectories_path);
}

// --in-process: rollouts, learner and evaluation here; the run directory at the end.
int RunInProcess(LearnerCommand& c, attractor::SystemPtr system, attractor::RewardBasins& basins) {
  using namespace attractor;
  if (c.resume) throw InputError("--resume is for the distributed learner (--run-id)");
  if (c.save_checkpoint) c.config.checkpoint_path = RunFile(c.run_dir, "checkpoint.pb");
  const RunConfig run = learner::RunConfigOf(c.config, c.system_source);
  learner::CheckWarmStart(c.config, c.config.episode.domain);  // before the run directory
  CreateRunDirectory(c.run_dir, RunWriter::kInProcessLearner);
  if (!c.config.trajectories_path.empty()) CheckNoTrajectoryLog(c.config.trajectories_path);
  const std::shared_ptr<BasinClassifier> reward = basins.For(c.config.episode.reward);
  cli::InstallStopHandlers();
  std::cerr << "reward basins: " << basins.path << "\n";
  const learner::TrainResult result =
      learner::Train(system, reward, *basins.truth, c.config, &std::cerr, &cli::StopFlag());
  learner::WriteRun(c.run_dir, c.config, c.system_source, result);
  if (c.json)
    std::cout << ReadWholeFile(RunFile(c.run_dir, "summary.json"));
  else
    std::cout << SuccessTable(run, result) << "run directory: " << c.run_dir << "\n";
  if (result.stopped) {
    std::cerr << kProgram << ": interrupted; the run directory holds the episodes done\n";
    return cli::kExitInterrupted;
  }
  return cli::kExitOk;
}

// --run-id: actors over DDS, the evaluator process evaluates; config.toml,
// checkpoint.pb and dds.json in the run directory.
int RunDistributed(LearnerCommand& c, attractor::SystemPtr system,
                   attractor::RewardBasins& basins) {
  using namespace attractor;
  learner::TrainerConfig& config = c.config;
  if (c.dds.participant.identity.empty()) c.dds.participant.identity = "learner";
  dds::CheckParticipantOptions(c.dds.participant);  // before the run directory is touched
  if (config.algo == "cem" && config.cem.start != "basin")
    throw InputError("--cem-start " + config.cem.start +
                     " is in-process only (actors sample the basin)");
  if (config.eval_start != "basin")
    throw InputError("--eval-start " + config.eval_start +
                     " is in-process only (the evaluator process samples the basin)");
  const std::shared_ptr<BasinClassifier> reward = basins.For(config.episode.reward);
  if (!config.trajectories_path.empty() && !c.resume)
    CheckNoTrajectoryLog(config.trajectories_path);
  learner::CheckWarmStart(config, config.episode.domain);  // before the run directory
  PrepareDistributedRunDir(c.run_dir, ConfigTomlText(learner::RunConfigOf(config, c.system_source)),
                           c.resume);
  config.evaluate = false;  // attractor-evaluator evaluates
  config.checkpoint_path = RunFile(c.run_dir, "checkpoint.pb");
  c.dds.stats_path = RunFile(c.run_dir, "dds.json");
  config.resume = c.resume;
  // A bad checkpoint is refused before any DDS entity exists.
  if (c.resume)
    learner::LoadCheckpoint(config.checkpoint_path, ToProto(*system, config.episode.domain),
                            config.algo);
  cli::InstallStopHandlers();
  std::cerr << "reward basins: " << basins.path << "\n";
  c.dds.participant.name = "attractor-learner";
  std::cerr << "distributed run '" << c.dds.participant.run_id << "' on DDS domain "
            << c.dds.participant.domain_id << "\n";
  auto out = learner::TrainOverDds(system, reward, *basins.truth, config, c.dds, &std::cerr,
                                   &cli::StopFlag());
  std::cout << learner::LearnerTable(config, out) << "run directory: " << c.run_dir << "\n";
  if (out.train.stopped) {
    std::cerr << kProgram << ": interrupted; checkpoint.pb holds the run so far (--resume)\n";
    return cli::kExitInterrupted;
  }
  return cli::kExitOk;
}

}  // namespace

int attractor::learner::RunLearnerCommandLine(int argc, const char* const* argv) {
  using namespace attractor;
  CLI::App app{"Train attractor-selection policies (CEM or DDPG) over a curriculum of bounds.",
               kProgram};
  LearnerCommand command;
  AddFlags(app, command);
  if (const int status = cli::Parse(app, argc, argv, kProgram); status >= 0) return status;
  return cli::RunMain(kProgram, [&] {
    const SystemConfig system_config = cli::Resolve(command.flags);
    if (!command.check_run_dir.empty()) {
      CheckNoRun(command.check_run_dir, RunWriter::kInProcessLearner);  // every writer's files
      CheckRunDirectoryWritable(command.check_run_dir);
      return cli::kExitOk;
    }
    if (command.prepare_basins) {
      std::cout << PrepareRewardBasins(system_config, command.basin_model).path << "\n";
      return cli::kExitOk;
    }
    if (command.in_process == !command.dds.participant.run_id.empty())
      throw InputError("give either --in-process or --run-id ID (distributed learner over DDS)");
    SystemPtr system = BuildSystem(system_config);
    command.system_source = system_config.name;
    Resolve(command, *system, system_config);
    CheckOutputs(command);
    RewardBasins basins = PrepareRewardBasins(system_config, command.basin_model);
    learner::Validate(command.config, basins.classifier->attractors());
    if (command.config.episode.reward == "model") command.config.episode.reward.clear();
    Randomization& randomization = command.config.episode.randomization;
    randomization.labeler = basins.labeler;
    if (randomization.Any())  // the attractors persist at every corner of the ranges
      Validate(randomization.ranges, system, basins.classifier->attractors(), basins.labeler);
    return command.in_process ? RunInProcess(command, system, basins)
                              : RunDistributed(command, system, basins);
  });
}
