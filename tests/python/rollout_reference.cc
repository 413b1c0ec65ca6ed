// The C++ side of the Python rollout test (tests/python/test_vector_env.py):
// the rollout worker's episodes (the path training, actors and the evaluator
// take), printed exactly.
//   attractor-rollout-reference BASINS.pb SEED ENVS BOUND ACTION|POLICY.pb
// ACTION: a constant force (clipped to [-F, F]); POLICY.pb: a policy file.
// The built-in duffing, SA -> LA, no exploration noise. Prints per step
// "env,step,obs...,applied_action,reward" and per episode
// "env,-1,final_obs...,reached,return", every number with 17 significant
// digits (exact).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/basins/reward_basins.h"
#include "common/errors.h"
#include "common/policy/policy.h"
#include "common/rollout/rollout.h"
#include "common/run/run_dir.h"
#include "common/systems.h"

int main(int argc, char** argv) {
  using namespace attractor;
  if (argc != 6) {
    std::fprintf(stderr, "usage: %s BASINS.pb SEED ENVS BOUND ACTION|POLICY.pb\n", argv[0]);
    return 2;
  }
  try {
    const SystemConfig sc;
    RewardBasins basins = LoadRewardBasins(sc, argv[1]);
    SystemPtr system = BuildSystem(sc);
    EpisodeConfig ep;
    ep.bound = std::stod(argv[4]);
    ep.domain = system->DefaultDomain();
    ep.from = basins.classifier->attractors().Find("SA");
    ep.to = basins.classifier->attractors().Find("LA");
    RolloutConfig rc;
    rc.envs = std::stoi(argv[3]);
    rc.noise.kind = "none";
    rc.seed = std::stoull(argv[2]);
    RolloutWorker worker(system, basins.classifier, ep, rc);
    const std::string what = argv[5];
    std::unique_ptr<Policy> policy;
    if (std::filesystem::exists(what))
      policy = std::make_unique<MlpPolicy>(LoadPolicyFor(what, *system, ep.domain));
    else
      policy = std::make_unique<ConstantPolicy>(std::stod(what) / ep.bound);
    const auto trajectories = worker.RunEpisodes(*policy, 0);
    for (size_t e = 0; e < trajectories.size(); ++e) {
      const pb::Trajectory& t = trajectories[e];
      for (int k = 0; k < t.steps_size(); ++k) {
        std::printf("%zu,%d", e, k);
        for (double v : t.steps(k).observation()) std::printf(",%.17g", v);
        std::printf(",%.17g,%.17g\n", t.steps(k).action(), t.steps(k).reward());
      }
      std::printf("%zu,-1", e);
      for (double v : t.final_observation()) std::printf(",%.17g", v);
      std::printf(",%d,%.17g\n", t.reached_target() ? 1 : 0, t.total_reward());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 2;
  }
  return 0;
}
