// The rollout worker (an Acme-style actor): a batch of environments that a
// policy plus exploration noise drives through the paper's episodes. The same
// class serves the in-process trainer and the attractor-actor process; only
// where its trajectories go differs.
//
// Seeds: env i of a worker with base seed b draws its episodes' seeds from
// Rng(b * 1000003 + i), one per episode, so a run is repeatable and workers
// with different base seeds (base seed + actor id) never share episodes.
// Thread safety: none; one worker per thread.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "attractor.pb.h"
#include "common/basins/basin_classifier.h"
#include "common/episode.h"
#include "common/policy/policy.h"
#include "common/proto_convert.h"
#include "common/rng.h"
#include "common/rollout/noise.h"

namespace attractor {

// One control step for replay: s, the applied action normalized by the bound
// (a / F, in [-1, 1]), r, s' and whether s' ended the episode in the target
// basin or outside a state limit (terminal; running out of time is not).
struct Transition {
  std::vector<double> obs;
  double action = 0.0;
  double reward = 0.0;
  std::vector<double> next_obs;
  bool terminal = false;
};

// The transitions of a recorded trajectory, in step order (what Step() would
// have appended): s' of the last step is the final observation, and it is
// terminal iff the trajectory reached the target or left a state limit. Sizes are not checked here
// (learner/cem.h CheckTrajectory does).
std::vector<Transition> ToTransitions(const pb::Trajectory& t);

// The generator of env i's episode seeds under base seed b: Rng(b * 1000003 + i).
inline uint64_t EpisodeSeedStream(uint64_t base, int env) {
  return base * 1000003ULL + static_cast<uint64_t>(env);
}

struct RolloutConfig {
  int envs = 1;       // environments stepped together
  NoiseConfig noise;  // exploration (none for evaluation)
  uint64_t seed = 0;  // base seed of the episode seed streams
  // > 0: env i draws its episodes from stream i % seed_streams, so that
  // blocks of seed_streams envs start from the same states (several policies
  // evaluated together); 0: a stream per env.
  int seed_streams = 0;
  uint32_t actor_id = 0;  // written into trajectories
};

class RolloutWorker {
 public:
  RolloutWorker(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                EpisodeConfig episode, RolloutConfig config, IntegratorOptions integrator = {});

  // Runs one full episode in every environment (the CEM batch) from the next
  // seed of each env's stream and returns the trajectories, env order.
  std::vector<pb::Trajectory> RunEpisodes(const Policy& policy, uint64_t policy_version);
  // The same with several policies: the envs in policies.size() equal
  // blocks, block p acting with policies[p] (on its own envs only, so each
  // block's trajectories are those of its policy alone on as many envs).
  // REQUIRES: envs a multiple of policies.size() (std::invalid_argument).
  std::vector<pb::Trajectory> RunEpisodes(std::span<const Policy* const> policies,
                                          uint64_t policy_version);

  // Continuous mode (DDPG): one control step in every environment; an
  // environment whose episode ended first starts its next one. Appends each
  // step's transition to transitions (if not null) and returns the
  // trajectories that ended in this step.
  std::vector<pb::Trajectory> Step(const Policy& policy, uint64_t policy_version,
                                   std::vector<Transition>* transitions);

  // Optional: trajectories the caller is done with (published, learned
  // from); the next episodes reuse their memory, so that a steady run does
  // not allocate one step's record after another. Keeps at most one per
  // environment; the contents are discarded.
  void Recycle(std::vector<pb::Trajectory>&& spent);

  long env_steps() const { return env_steps_; }
  const EpisodeConfig& episode() const { return envs_.config(); }

 private:
  void StartEpisodes(std::span<const int> envs);
  // Chooses noisy actions for the active envs and steps them; records.
  // Returns (env, trajectory) for the episodes that ended.
  // Block p of the envs (of policies.size() equal blocks) acts with policies[p].
  std::vector<std::pair<int, pb::Trajectory>> StepActive(std::span<const Policy* const> policies,
                                                         uint64_t policy_version,
                                                         std::vector<Transition>* transitions);

  RolloutConfig config_;
  EnvBatch envs_;
  TrajectoryRecorder recorder_template_;
  std::vector<TrajectoryRecorder> recorders_;
  std::vector<Rng> seed_streams_;
  std::vector<ExplorationNoise> noise_;
  std::vector<uint64_t> episode_seed_;
  std::vector<uint8_t> started_;
  long env_steps_ = 0;
  std::vector<pb::Trajectory> spent_;  // Recycle's, for the next Begins
  // StepActive's buffers, kept so that a step does not allocate them.
  std::vector<double> actions_, unclipped_, before_, pi_;
  std::vector<int> active_;
};

}  // namespace attractor
