// attractor-learner: trains attractor-selection policies (CEM or DDPG) over
// the curriculum of action bounds. --in-process: rollouts, learner and
// evaluation in this process; otherwise (--run-id) the distributed learner:
// attractor-actor processes roll out over DDS (learner/dds_trainer.h) and
// evaluation runs here.
#include <atomic>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "actor/noise_flags.h"
#include "common/atomic_file.h"
#include "common/cli_flags.h"
#include "common/dds/cli_flags.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/systems.h"
#include "learner/basin_source.h"
#include "learner/checkpoint.h"
#include "learner/dds_trainer.h"
#include "learner/trainer.h"

namespace {

constexpr char kProgram[] = "attractor-learner";

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) {
  if (g_stop.exchange(true)) std::_Exit(130);
}

std::vector<double> ParseBounds(const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0')
      throw attractor::InputError("--bounds: '" + item + "' is not a number");
    out.push_back(v);
  }
  return out;
}

// The distributed learner's files in the run directory: config.toml (this
// run's configuration), checkpoint.pb, dds.json. A fresh run refuses a
// directory that holds them; --resume needs them and the same configuration.
void PrepareDistributedRunDir(const std::string& dir, const std::string& config_toml, bool resume) {
  namespace fs = std::filesystem;
  const fs::path p(dir);
  if (!resume) {
    for (const char* f : {"config.toml", "checkpoint.pb"})
      if (fs::exists(p / f))
        throw attractor::InputError("run directory '" + dir + "' already holds a run (" + f +
                                    "); choose another --run-dir or --resume it");
    std::error_code ec;
    fs::create_directories(p, ec);
    if (ec)
      throw attractor::InputError("cannot create run directory '" + dir + "': " + ec.message());
    attractor::WriteFileAtomically((p / "config.toml").string(), config_toml);
    return;
  }
  for (const char* f : {"config.toml", "checkpoint.pb"})
    if (!fs::exists(p / f))
      throw attractor::InputError("--resume: run directory '" + dir + "' has no " + f);
  if (attractor::ReadWholeFile((p / "config.toml").string()) != config_toml)
    throw attractor::InputError("--resume: run directory '" + dir +
                                "' holds a run with another configuration (config.toml differs "
                                "from this command's)");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace attractor;
  CLI::App app{"Train attractor-selection policies (CEM or DDPG) over a curriculum of bounds.",
               kProgram};
  cli::SystemFlags flags;
  cli::AddSystemFlags(&app, flags, /*with_domain=*/true);
  learner::TrainerConfig config;
  bool in_process = false, json = false;
  std::string bounds = "4,2,1", run_dir, basin_model;
  app.add_flag("--in-process", in_process,
               "run rollouts, learner and evaluation in this process (no DDS)");
  learner::DdsRunOptions dds;
  dds::AddParticipantFlags(&app, dds.participant,
                           "distributed run over DDS: the run id (DDS partition) actors join");
  app.add_option("--idle-timeout", dds.idle_timeout,
                 "distributed: fail after this many seconds without any trajectory")
      ->capture_default_str();
  app.add_option("--publish-every", dds.publish_every,
                 "distributed ddpg: updates between policy publications")
      ->capture_default_str();
  app.add_option("--max-staleness", dds.max_staleness,
                 "distributed ddpg: drop trajectories more than this many publications behind "
                 "(negative: never)")
      ->capture_default_str();
  app.add_option("--max-per-version", dds.max_trajectories_per_version,
                 "distributed ddpg: trajectories an actor publishes per policy version before "
                 "it waits for a newer one (0: no limit)")
      ->capture_default_str();
  bool resume = false;
  app.add_flag("--resume", resume,
               "distributed: continue the run in --run-dir from its checkpoint.pb (same "
               "configuration required)");
  app.add_option("--checkpoint-every", config.checkpoint_every,
                 "distributed: episodes between checkpoints (also at the end of every stage)")
      ->capture_default_str();
  app.add_option("--reward", config.episode.reward,
                 "reward classifier: model (the basin model's) or boundary-truth (the ground "
                 "truth in the grid's boundary cells; actors and evaluator follow the learner)")
      ->default_str("model");
  app.add_option("--variant", config.variant,
                 "label of a variant of the paper's settings (config.toml; reproduction tables)");
  app.add_option("--algo", config.algo, "cem or ddpg")->capture_default_str();
  app.add_option("--from", config.from, "initial attractor")->capture_default_str();
  app.add_option("--to", config.to, "target attractor")->capture_default_str();
  app.add_option("--bounds", bounds, "the curriculum of action bounds F, comma separated")
      ->capture_default_str();
  app.add_option("--episodes", config.episodes, "episodes per bound")->capture_default_str();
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
                 "cem variant: the fit's target for an elite (s, a) pair: action (a / F, "
                 "clipped; paper) or unclipped (the actor's F (pi(s) + noise) before clipping)")
      ->capture_default_str();
  app.add_option("--updates-per-step", config.updates_per_step,
                 "ddpg: learner updates per environment step")
      ->capture_default_str();
  app.add_option("--ddpg-preact-penalty", config.ddpg.ddpg.preact_penalty,
                 "ddpg variant: add this times the mean squared pre-tanh output of the actor to "
                 "its loss, keeping tanh out of saturation (paper: 0)")
      ->capture_default_str();
  app.add_option("--basin-model", basin_model,
                 "basin model for the reward (default: the cached model of this system, built "
                 "on first use)")
      ->type_name("FILE");
  app.add_flag("--json", json,
               "in-process: print summary.json instead of the success table (distributed: the "
               "evaluator writes summary.json)");
  bool prepare_basins = false;
  app.add_flag("--prepare-basins", prepare_basins,
               "load (or build and cache) the basin model of this system, print its path and "
               "exit (deploy/train runs this before it starts actors)");
  if (const int status = attractor::cli::Parse(app, argc, argv, kProgram); status >= 0)
    return status;
  try {
    if (prepare_basins) {
      const SystemConfig system_config = cli::Resolve(flags);
      std::cout << LoadRewardBasins(system_config, basin_model).path << "\n";
      return 0;
    }
    if (in_process == !dds.participant.run_id.empty())
      throw InputError("give either --in-process or --run-id ID (distributed learner over DDS)");
    learner::Validate(dds);
    config.bounds = ParseBounds(bounds);
    const SystemConfig system_config = cli::Resolve(flags);
    SystemPtr system = BuildSystem(system_config);
    config.integrator = system_config.integrator;
    config.episode.domain = ResolveDomain(*system, system_config);
    if (run_dir.empty())
      run_dir = "runs/" + config.algo + "-" + config.from + "-" + config.to + "-seed" +
                std::to_string(config.seed);
    RewardBasins basins = LoadRewardBasins(system_config, basin_model);
    learner::Validate(config, basins.classifier->attractors());
    if (config.episode.reward == "model") config.episode.reward.clear();
    const std::shared_ptr<BasinClassifier> reward = basins.For(config.episode.reward);
    if (in_process) {
      if (resume) throw InputError("--resume is for the distributed learner (--run-id)");
      learner::CheckRunDirectoryFree(run_dir);
    } else {
      PrepareDistributedRunDir(run_dir, learner::ConfigToml(config, system->Name()), resume);
      config.evaluate = false;  // attractor-evaluator evaluates
      config.checkpoint_path = (std::filesystem::path(run_dir) / "checkpoint.pb").string();
      config.resume = resume;
      // A bad checkpoint is refused before any DDS entity exists.
      if (resume)
        learner::LoadCheckpoint(config.checkpoint_path, ToProto(*system, config.episode.domain),
                                config.algo);
    }
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    std::cerr << "reward basins: " << basins.path << "\n";
    learner::TrainResult result;
    if (in_process) {
      result = learner::Train(system, reward, *basins.truth, config, &std::cerr, &g_stop);
      learner::WriteRun(run_dir, config, system->Name(), result);
    } else {
      dds.participant.name = "attractor-learner";
      std::cerr << "distributed run '" << dds.participant.run_id << "' on DDS domain "
                << dds.participant.domain_id << "\n";
      auto out =
          learner::TrainOverDds(system, reward, *basins.truth, config, dds, &std::cerr, &g_stop);
      WriteFileAtomically((std::filesystem::path(run_dir) / "dds.json").string(),
                          learner::StatsJson(out.stats));
      std::cout << learner::LearnerTable(config, out) << "run directory: " << run_dir << "\n";
      if (out.train.stopped) {
        std::cerr << kProgram << ": interrupted; checkpoint.pb holds the run so far (--resume)\n";
        return 130;
      }
      return 0;
    }
    if (json) {
      std::cout << ReadWholeFile((std::filesystem::path(run_dir) / "summary.json").string());
    } else {
      std::cout << learner::SuccessTable(config, result) << "run directory: " << run_dir << "\n";
    }
    if (result.stopped) {
      std::cerr << kProgram << ": interrupted; the run directory holds the episodes done\n";
      return 130;
    }
  } catch (const InputError& e) {
    return cli::Fail(kProgram, e.what());
  } catch (const std::exception& e) {
    std::cerr << kProgram << ": error: " << cli::OneLine(e.what()) << std::endl;
    return 1;
  }
  return 0;
}
