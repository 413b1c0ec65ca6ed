#include "learner/ddpg_update.h"

#include <cmath>
#include <stdexcept>

namespace attractor::learner {
namespace {

std::vector<int> ActorSizes(const DdpgOptions& o) {
  std::vector<int> sizes{o.state_dim};
  sizes.insert(sizes.end(), o.actor_hidden.begin(), o.actor_hidden.end());
  sizes.push_back(1);
  return sizes;
}

// Finite, and small enough that squaring cannot overflow (Adam squares it).
template <typename T>
bool Finite(const Vector<T>& g) {
  return std::isfinite(g.squaredNorm());
}

template <typename T>
void SoftUpdate(const Vector<T>& online, T tau, Vector<T>* target) {
  *target = tau * online + (T(1) - tau) * *target;
}

}  // namespace

template <typename T>
BasicDdpg<T>::BasicDdpg(const DdpgOptions& options)
    : options_(options),
      actor_(ActorSizes(options), Activation::kTanh),
      target_actor_(ActorSizes(options), Activation::kTanh),
      critic_(options.state_dim, 1, options.critic_hidden1, options.critic_hidden2),
      target_critic_(options.state_dim, 1, options.critic_hidden1, options.critic_hidden2),
      actor_adam_(actor_.num_params(), {.lr = options.actor_lr}),
      critic_adam_(critic_.num_params(), {.lr = options.critic_lr}) {
  // Distinct, seed-derived streams for the two networks.
  actor_.Init(2 * options.seed);
  critic_.Init(2 * options.seed + 1);
  target_actor_.params() = actor_.params();
  target_critic_.params() = critic_.params();
}

template <typename T>
DdpgUpdateResult BasicDdpg<T>::Update(const BasicTransitionBatch<T>& b) {
  const Eigen::Index n = b.s.cols();
  if (n < 1 || b.s.rows() != options_.state_dim || b.s2.rows() != options_.state_dim ||
      b.s2.cols() != n || b.a.rows() != 1 || b.a.cols() != n || b.r.rows() != 1 ||
      b.r.cols() != n || b.done.rows() != 1 || b.done.cols() != n)
    throw std::invalid_argument("Ddpg::Update: inconsistent minibatch shapes");
  const T inv_n = T(1) / static_cast<T>(n);

  // Critic: regression on the target-network estimate.
  const Matrix<T>& a2 = target_actor_.Forward(b.s2);
  const Matrix<T>& q2 = target_critic_.Forward(b.s2, a2);
  y_ = b.r.array() + static_cast<T>(options_.gamma) * (T(1) - b.done.array()) * q2.array();
  const Matrix<T>& q = critic_.Forward(b.s, b.a);
  dq_ = q - y_;
  DdpgUpdateResult result;
  result.critic_loss = static_cast<double>(dq_.squaredNorm() * inv_n);
  dq_ *= T(2) * inv_n;
  critic_.Backward(dq_, &critic_grad_);

  // Actor: ascend Q(s, pi(s)) through the (pre-update) critic.
  const Matrix<T>& pi = actor_.Forward(b.s);
  const Matrix<T>& qpi = critic_.Forward(b.s, pi);
  result.actor_q = static_cast<double>(qpi.sum() * inv_n);
  dq_.setConstant(1, n, -inv_n);
  da_ = critic_.Backward(dq_, nullptr);
  if (options_.preact_penalty > 0.0) {
    // d/dz of preact_penalty * mean z^2, past the tanh.
    dz_ = actor_.OutputPreActivation();
    const T lambda = static_cast<T>(options_.preact_penalty);
    result.actor_penalty = static_cast<double>(lambda * dz_.squaredNorm() * inv_n);
    dz_ *= T(2) * lambda * inv_n;
    actor_.Backward(da_, &actor_grad_, &dz_);
  } else {
    actor_.Backward(da_, &actor_grad_);
  }
  result.actor_grad_norm = static_cast<double>(actor_grad_.norm());

  if (!std::isfinite(result.critic_loss) || !std::isfinite(result.actor_q) ||
      !std::isfinite(result.actor_penalty) || !Finite(critic_grad_) || !Finite(actor_grad_)) {
    ++refused_;
    result.status = UpdateStatus::kRefusedNonFinite;
    return result;
  }
  critic_adam_.Step(&critic_.params(), critic_grad_);
  actor_adam_.Step(&actor_.params(), actor_grad_);
  const T tau = static_cast<T>(options_.tau);
  SoftUpdate(critic_.params(), tau, &target_critic_.params());
  SoftUpdate(actor_.params(), tau, &target_actor_.params());
  ++applied_;
  return result;
}

template class BasicDdpg<float>;
template class BasicDdpg<double>;

}  // namespace attractor::learner
