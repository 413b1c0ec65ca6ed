// attractor-learner: trains attractor-selection policies (CEM or DDPG) over
// the curriculum of action bounds. Today: --in-process (rollouts, learner and
// evaluation in this process); the distributed learner over DDS comes with the
// distributed runtime.
#include <atomic>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "common/atomic_file.h"
#include "common/cli_flags.h"
#include "common/errors.h"
#include "common/systems.h"
#include "learner/basin_source.h"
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
               "run rollouts, learner and evaluation in this process (required for now)");
  app.add_option("--algo", config.algo, "cem or ddpg")->capture_default_str();
  app.add_option("--from", config.from, "initial attractor")->capture_default_str();
  app.add_option("--to", config.to, "target attractor")->capture_default_str();
  app.add_option("--bounds", bounds, "the curriculum of action bounds F, comma separated")
      ->capture_default_str();
  app.add_option("--episodes", config.episodes, "episodes per bound")->capture_default_str();
  app.add_option("--seed", config.seed, "random seed (networks, episodes, noise)")
      ->check(cli::kNonNegative)
      ->capture_default_str();
  app.add_option("--run-dir", run_dir, "where eval.csv, summary.json and config.toml go "
                                       "(default runs/<algo>-<from>-<to>-seed<N>)");
  app.add_option("--eval-rollouts", config.eval.rollouts, "evaluation rollouts per episode")
      ->capture_default_str();
  app.add_option("--noise", config.noise.kind, "exploration noise: ou, gaussian or none")
      ->capture_default_str();
  app.add_option("--noise-sigma", config.noise.sigma, "noise standard deviation per step (a / F)")
      ->capture_default_str();
  app.add_option("--noise-theta", config.noise.theta, "OU mean reversion per step")
      ->capture_default_str();
  app.add_option("--updates-per-step", config.updates_per_step,
                 "ddpg: learner updates per environment step")
      ->capture_default_str();
  app.add_option("--basin-model", basin_model,
                 "basin model for the reward (default: the cached model of this system, built "
                 "on first use)")
      ->type_name("FILE");
  app.add_flag("--json", json, "print summary.json instead of the success table");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    return cli::Fail(kProgram, e.what());
  }
  try {
    if (!in_process)
      throw InputError("only --in-process training exists yet (the DDS learner comes with the "
                       "distributed runtime)");
    config.bounds = ParseBounds(bounds);
    const SystemConfig system_config = cli::Resolve(flags);
    SystemPtr system = BuildSystem(system_config);
    config.integrator = system_config.integrator;
    config.episode.domain = ResolveDomain(*system, system_config);
    if (run_dir.empty())
      run_dir = "runs/" + config.algo + "-" + config.from + "-" + config.to + "-seed" +
                std::to_string(config.seed);
    learner::CheckRunDirectoryFree(run_dir);
    RewardBasins basins = LoadRewardBasins(system_config, basin_model);
    learner::Validate(config, basins.classifier->attractors());
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    std::cerr << "reward basins: " << basins.path << "\n";
    const auto result = learner::Train(system, basins.classifier, *basins.truth, config, &std::cerr,
                                       &g_stop);
    learner::WriteRun(run_dir, config, system->Name(), result);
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
