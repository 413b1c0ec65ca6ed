// attractor-actor: one actor process of the distributed runtime. Rolls out
// the learner's newest policy (topic Policy) and publishes trajectories
// (topic Trajectory) on local DDS, or per --dds-profile. See
// actor/actor_process.h.
#include <iostream>

#include <CLI/CLI.hpp>

#include "actor/actor_process.h"
#include "common/basins/reward_basins.h"
#include "common/cli/noise_flags.h"
#include "common/cli/run_main.h"
#include "common/cli/system_flags.h"
#include "common/dds/cli_flags.h"
#include "common/dds/participant.h"
#include "common/errors.h"
#include "common/systems.h"

namespace {

constexpr char kProgram[] = "attractor-actor";

}  // namespace

int main(int argc, char** argv) {
  using namespace attractor;
  CLI::App app{"Roll out the learner's newest policy and publish trajectories over DDS.", kProgram};
  cli::SystemFlags flags;
  cli::AddSystemFlags(&app, flags);
  ActorOptions options;
  std::string basin_model;
  dds::AddParticipantFlags(&app, options.participant, "run id (DDS partition)")->required();
  app.add_option("--actor-id", options.actor_id, "this actor's id (trajectories, seeds)")
      ->check(cli::kNonNegative)
      ->capture_default_str();
  app.add_option("--envs", options.envs, "environments stepped together in this process")
      ->check(CLI::Range(1, attractor::kMaxEnvs))
      ->capture_default_str();
  app.add_option("--seed", options.seed, "base seed; episode seeds use seed + actor id")
      ->check(cli::kNonNegative)
      ->capture_default_str();
  AddNoiseFlags(&app, options.noise);
  app.add_option("--idle-timeout", options.idle_timeout,
                 "exit after this many seconds without a new policy version")
      ->capture_default_str();
  app.add_flag("--log-published", options.log_published,
               "log a line after each trajectory published (its sequence number; for "
               "accounting when the actor may be killed)");
  app.add_option("--basin-model", basin_model,
                 "basin model for the reward (default: the cached model of this system)")
      ->type_name("FILE");
  if (const int status = attractor::cli::Parse(app, argc, argv, kProgram); status >= 0)
    return status;
  return cli::RunMain(kProgram, [&] {
    options.participant.name = dds::ActorParticipantName(options.actor_id);
    if (options.participant.identity.empty())
      options.participant.identity = "actor-" + std::to_string(options.actor_id);
    dds::CheckParticipantOptions(options.participant);  // before the basin model loads
    const SystemConfig system_config = cli::Resolve(flags);
    SystemPtr system = BuildSystem(system_config);
    options.integrator = system_config.integrator;
    RewardBasins basins = LoadRewardBasins(system_config, basin_model);
    cli::InstallStopHandlers();
    ActorStats stats;
    const ActorExit how = RunActor(system, basins, options, &std::cerr, &stats, &cli::StopFlag());
    std::cerr << "[actor " << options.actor_id << "] done: " << stats.trajectories
              << " trajectories, " << stats.env_steps << " env steps, versions "
              << stats.first_version << ".." << stats.last_version << " (" << stats.versions
              << " received), " << stats.publish_failures << " publish failures\n";
    if (how == ActorExit::kStopped) return cli::kExitInterrupted;
    if (how == ActorExit::kNoLearner) {
      std::cerr << kProgram << ": error: no policy from a learner within --idle-timeout\n";
      return cli::kExitFailure;
    }
    return cli::kExitOk;
  });
}
