// One DDPG update (Lillicrap et al. 2015, the paper's settings) from a
// minibatch of transitions (s, a, r, s', done):
//   y      = r + gamma (1 - done) Q'(s', pi'(s'))           (target networks)
//   critic: one Adam step on mean (Q(s, a) - y)^2
//   actor:  one Adam step on -mean Q(s, pi(s))              (maximizes Q)
//           + preact_penalty mean z(s)^2, z the pre-tanh output (variant; paper: 0)
//   targets: theta' <- tau theta + (1 - tau) theta'
// Both gradients are taken at the pre-update networks and then applied
// together, so an update is all-or-nothing: if the loss, the objective or
// either gradient is not finite (or its squared norm overflows), nothing
// changes and the refusal is returned and counted.
//
// Actions: the actor outputs pi(s) = tanh(...) in [-1, 1] and the critic's
// action input is the normalized action a / F in [-1, 1]; batches carry a / F,
// and the applied action is F pi(s) (clipped to [-F, F] by the environment).
// `done` is 1 only for a terminal s' (target basin reached), not for a time-out.
// States are used as given; callers should scale them to O(1) (e.g. by the
// system's sampling domain): with He initialization, raw Duffing states (|v| up
// to 15) saturate the tanh output at the start and the actor barely moves
// (measured in tests/tests/learner/ddpg_update_test.cc, ActorMovesTowardsTheBestAction).
//
// Ownership: owns the actor, critic, their targets and optimizers. Not
// thread-safe.
#pragma once

#include <cstdint>
#include <vector>

#include "common/policy/mlp.h"
#include "common/policy/scalar.h"
#include "learner/adam.h"
#include "learner/critic.h"

namespace attractor::learner {

struct DdpgOptions {
  int state_dim = 3;
  std::vector<int> actor_hidden = {128, 128};  // ReLU; output 1, tanh
  int critic_hidden1 = 128;                    // state -> hidden1
  int critic_hidden2 = 128;                    // [hidden1; action] -> hidden2
  double gamma = 0.9;
  double tau = 0.1;
  double actor_lr = 1e-4;
  double critic_lr = 1e-3;
  int minibatch = 64;  // the size callers sample (the update takes any n >= 1)
  uint64_t seed = 0;   // network initialization; targets start as copies
  // Variant (paper: 0): adds preact_penalty * mean z^2 to the actor's loss, z
  // the actor's pre-tanh output. Keeps tanh out of saturation, where its
  // derivative (exactly 0 in float32 for |z| > ~9) stops the actor learning.
  double preact_penalty = 0.0;
};

// A minibatch, one column per transition.
template <typename T>
struct BasicTransitionBatch {
  Matrix<T> s;     // state_dim x n
  Matrix<T> a;     // 1 x n, normalized action a / F in [-1, 1]
  Matrix<T> r;     // 1 x n, reward
  Matrix<T> s2;    // state_dim x n, next state
  Matrix<T> done;  // 1 x n, 1 if s2 is terminal else 0
};

enum class UpdateStatus { kApplied, kRefusedNonFinite };

struct DdpgUpdateResult {
  UpdateStatus status = UpdateStatus::kApplied;
  double critic_loss = 0.0;      // mean (Q - y)^2 before the step
  double actor_q = 0.0;          // mean Q(s, pi(s)) before the step
  double actor_grad_norm = 0.0;  // |d(actor loss)/d actor params|
  double actor_penalty = 0.0;    // preact_penalty * mean z^2 before the step
};

template <typename T>
class BasicDdpg {
 public:
  explicit BasicDdpg(const DdpgOptions& options = {});

  // Throws std::invalid_argument if the batch shapes are inconsistent.
  DdpgUpdateResult Update(const BasicTransitionBatch<T>& batch);

  const DdpgOptions& options() const { return options_; }
  // Mutable access is for checkpoint restore and warm starts.
  BasicMlp<T>& actor() { return actor_; }
  BasicCritic<T>& critic() { return critic_; }
  BasicMlp<T>& target_actor() { return target_actor_; }
  BasicCritic<T>& target_critic() { return target_critic_; }
  BasicAdam<T>& actor_optimizer() { return actor_adam_; }
  BasicAdam<T>& critic_optimizer() { return critic_adam_; }
  const BasicMlp<T>& actor() const { return actor_; }
  const BasicCritic<T>& critic() const { return critic_; }
  const BasicMlp<T>& target_actor() const { return target_actor_; }
  const BasicCritic<T>& target_critic() const { return target_critic_; }
  int64_t applied() const { return applied_; }
  int64_t refused() const { return refused_; }
  // Checkpoint restore.
  void SetCounters(int64_t applied, int64_t refused) { applied_ = applied, refused_ = refused; }

 private:
  DdpgOptions options_;
  BasicMlp<T> actor_, target_actor_;
  BasicCritic<T> critic_, target_critic_;
  BasicAdam<T> actor_adam_, critic_adam_;
  Vector<T> actor_grad_, critic_grad_;
  Matrix<T> y_, dq_, da_, dz_;
  int64_t applied_ = 0, refused_ = 0;
};

using Ddpg = BasicDdpg<Scalar>;
using TransitionBatch = BasicTransitionBatch<Scalar>;

}  // namespace attractor::learner
