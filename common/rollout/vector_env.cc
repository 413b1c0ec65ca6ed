#include "common/rollout/vector_env.h"

#include <cmath>
#include <string>

#include "common/errors.h"
#include "common/rollout/rollout.h"

namespace attractor {

VectorEnv::VectorEnv(SystemPtr system, std::shared_ptr<BasinClassifier> basins,
                     EpisodeConfig config, int n, uint64_t seed, AutoReset autoreset,
                     IntegratorOptions integrator)
    : envs_(std::move(system), std::move(basins), std::move(config), n, integrator),
      autoreset_(autoreset),
      episode_seed_(n, 0),
      reward_(n, 0.0),
      terminated_(n, 0),
      truncated_(n, 0) {
  for (int i = 0; i < n; ++i) seed_streams_.emplace_back(EpisodeSeedStream(seed, i));
}

void VectorEnv::Start(std::span<const int> envs) {
  std::vector<uint64_t> seeds;
  for (int i : envs) {
    episode_seed_[i] = seed_streams_[i].NextU64();
    seeds.push_back(episode_seed_[i]);
    reward_[i] = 0.0;
    terminated_[i] = truncated_[i] = 0;
  }
  envs_.Reset(envs, seeds);
}

void VectorEnv::Reset(const uint64_t* seed) {
  const int n = size();
  if (seed != nullptr)
    for (int i = 0; i < n; ++i) seed_streams_[i] = Rng(EpisodeSeedStream(*seed, i));
  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[i] = i;
  Start(all);
  started_ = true;
}

void VectorEnv::Step(std::span<const double> actions) {
  const int n = size();
  if (!started_) throw InputError("step before reset: call reset() first");
  if (static_cast<int>(actions.size()) != n)
    throw InputError("expected " + std::to_string(n) + " actions, got " +
                     std::to_string(actions.size()));
  for (int i = 0; i < n; ++i)
    if (!envs_.done(i) && !std::isfinite(actions[i]))
      throw InputError("action of environment " + std::to_string(i) + " is not finite");
  // The environments whose episode ended at the previous step.
  std::vector<int> ended;
  for (int i = 0; i < n; ++i)
    if (envs_.done(i)) ended.push_back(i);
  envs_.Step(actions);  // skips the ended ones
  for (int i = 0; i < n; ++i) {
    reward_[i] = envs_.reward(i);
    terminated_[i] = envs_.done(i) && (envs_.reached(i) || envs_.limit_violated(i));
    truncated_[i] = envs_.done(i) && !terminated_[i];
  }
  for (int i : ended) {
    reward_[i] = 0.0;
    terminated_[i] = truncated_[i] = 0;
  }
  if (autoreset_ == AutoReset::kNextStep && !ended.empty()) Start(ended);
}

}  // namespace attractor
