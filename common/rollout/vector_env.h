// A Gymnasium-shaped vector environment over EnvBatch (the Python module's
// VectorEnv, deploy/python): step(actions) -> observations, rewards,
// terminated, truncated, for n environments integrated together.
//
// Actions are forces in [-F, F] (the environment projects them onto what the
// bound and every constraint allow, as in training). An episode terminates
// when the target basin is reached or a state limit is left, and is truncated
// when Phase 2's time limit runs out.
//
// Autoreset (Gymnasium's modes):
//   kNextStep - the step after an episode ended resets that environment: its
//               action is ignored, the observation is the new episode's first,
//               reward 0, terminated and truncated false;
//   kDisabled - an ended environment stays ended (action ignored, reward 0,
//               same observation) until Reset.
// Seeds: env i draws its episodes' seeds from Rng(seed * 1000003 + i), as the
// rollout workers and the evaluator do (common/rollout/rollout.h), so a
// VectorEnv with the evaluator's seed and kDisabled replays its rollouts.
// Thread safety: none; one VectorEnv per thread.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "common/episode.h"
#include "common/rng.h"

namespace attractor {

enum class AutoReset { kNextStep, kDisabled };

class VectorEnv {
 public:
  // REQUIRES: n >= 1; config validated (common/episode.h Validate).
  VectorEnv(SystemPtr system, std::shared_ptr<BasinClassifier> basins, EpisodeConfig config, int n,
            uint64_t seed, AutoReset autoreset = AutoReset::kNextStep,
            IntegratorOptions integrator = {});

  int size() const { return envs_.size(); }
  int obs_dim() const { return envs_.obs_dim(); }
  const EpisodeConfig& config() const { return envs_.config(); }

  // Starts an episode in every environment; with a seed the seed streams
  // restart from it, without one they go on.
  void Reset(const uint64_t* seed = nullptr);
  // One step (see the autoreset modes above). actions: size() values;
  // throws InputError naming the environment on a non-finite one, and
  // before the first Reset.
  void Step(std::span<const double> actions);

  std::span<const double> observations() const { return envs_.observations(); }
  std::span<const double> rewards() const { return reward_; }
  std::span<const uint8_t> terminated() const { return terminated_; }
  std::span<const uint8_t> truncated() const { return truncated_; }
  // Of each environment's current episode.
  std::span<const uint64_t> episode_seeds() const { return episode_seed_; }
  const EnvBatch& batch() const { return envs_; }

 private:
  void Start(std::span<const int> envs);

  EnvBatch envs_;
  AutoReset autoreset_;
  bool started_ = false;  // Reset was called
  std::vector<Rng> seed_streams_;
  std::vector<uint64_t> episode_seed_;
  std::vector<double> reward_;
  std::vector<uint8_t> terminated_, truncated_;
};

}  // namespace attractor
