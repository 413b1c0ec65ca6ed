// The DDPG learner of the paper's DDPG table, as a plain library: transitions
// go into the replay buffer (Observe), and each Step() samples a minibatch and
// applies one DDPG update (learner/ddpg_update.h). The caller decides how many
// updates per environment step (the paper: one). Malformed transitions are
// rejected and counted. Not thread-safe.
#pragma once

#include <cstdint>

#include "common/policy/mlp_policy.h"
#include "common/rng.h"
#include "common/rollout/rollout.h"
#include "learner/ddpg_update.h"
#include "learner/replay_buffer.h"

namespace attractor::learner {

struct DdpgLearnerOptions {
  DdpgOptions ddpg;
  int64_t replay_capacity = 1000000;  // paper: 10^6
  int64_t min_replay = 64;            // updates start once the buffer holds this many
  uint64_t seed = 0;
};

void Validate(const DdpgLearnerOptions& options);

class DdpgLearner {
 public:
  DdpgLearner(const DdpgLearnerOptions& options, ObservationScaler scaler);

  // Returns false (and counts it) for a malformed transition.
  bool Observe(const Transition& t);
  // One update if the buffer is full enough; returns whether one was applied.
  bool Step();

  const Mlp& policy() const { return ddpg_.actor(); }
  Ddpg& ddpg() { return ddpg_; }
  ReplayBuffer& replay() { return replay_; }
  Rng& rng() { return rng_; }
  // Applied updates: the policy version.
  uint64_t version() const { return static_cast<uint64_t>(ddpg_.applied()); }
  int64_t refused_updates() const { return ddpg_.refused(); }
  int64_t rejected() const { return rejected_; }
  void SetRejected(int64_t rejected) { rejected_ = rejected; }  // checkpoint restore
  double last_critic_loss() const { return last_.critic_loss; }
  const DdpgUpdateResult& last_update() const { return last_; }

  // Diagnostics of the actor and critic on the last update's minibatch (empty
  // before the first update): the actor's pre-tanh output z (|z| > 9 is
  // saturated in float32: tanh(z) rounds to +-1 and its derivative to 0), and Q.
  struct Diagnostics {
    int n = 0;
    double mean_abs_z = 0.0, max_abs_z = 0.0;
    double frac_z_above_3 = 0.0, frac_z_above_9 = 0.0;
    double mean_q_pi = 0.0, max_q_pi = 0.0, mean_r = 0.0;
    double critic_loss = 0.0, actor_grad_norm = 0.0;
  };
  Diagnostics Diagnose();

 private:
  DdpgLearnerOptions options_;
  ObservationScaler scaler_;
  Ddpg ddpg_;
  ReplayBuffer replay_;
  Rng rng_;
  TransitionBatch batch_;
  DdpgUpdateResult last_;
  int64_t rejected_ = 0;
};

}  // namespace attractor::learner
