#include "learner/ddpg.h"

#include <algorithm>
#include <cmath>

#include "common/errors.h"

namespace attractor::learner {

void Validate(const DdpgLearnerOptions& o) {
  const auto& d = o.ddpg;
  if (!(d.gamma >= 0.0 && d.gamma <= 1.0)) throw InputError("ddpg gamma must be in [0, 1]");
  if (!(d.tau > 0.0 && d.tau <= 1.0)) throw InputError("ddpg tau must be in (0, 1]");
  if (!(d.actor_lr > 0.0) || !(d.critic_lr > 0.0))
    throw InputError("ddpg learning rates must be > 0");
  if (!(d.preact_penalty >= 0.0 && std::isfinite(d.preact_penalty)))
    throw InputError("ddpg pre-activation penalty must be a finite number >= 0");
  if (d.minibatch < 1) throw InputError("ddpg minibatch must be >= 1");
  if (o.replay_capacity < 1) throw InputError("ddpg replay capacity must be >= 1");
  if (o.min_replay < 1) throw InputError("ddpg min_replay must be >= 1");
}

DdpgLearner::DdpgLearner(const DdpgLearnerOptions& options, ObservationScaler scaler)
    : options_(options),
      scaler_(std::move(scaler)),
      ddpg_([&] {
        Validate(options);
        DdpgOptions d = options.ddpg;
        d.state_dim = scaler_.dim();
        d.seed = options.seed;
        return d;
      }()),
      replay_(scaler_.dim(), options.replay_capacity),
      rng_(options.seed ^ 0x64647067ULL) {}

bool DdpgLearner::Observe(const Transition& t) {
  const int d = scaler_.dim();
  bool ok = static_cast<int>(t.obs.size()) == d && static_cast<int>(t.next_obs.size()) == d &&
            std::isfinite(t.action) && std::abs(t.action) <= 1.0 + 1e-12 && std::isfinite(t.reward);
  for (double v : t.obs) ok = ok && std::isfinite(v);
  for (double v : t.next_obs) ok = ok && std::isfinite(v);
  if (!ok) {
    ++rejected_;
    return false;
  }
  Scalar s[16], s2[16];
  if (d > 16) throw std::invalid_argument("DdpgLearner: state dimension above 16");
  scaler_.Scale(t.obs, s);
  scaler_.Scale(t.next_obs, s2);
  replay_.Add(s, static_cast<Scalar>(t.action), static_cast<Scalar>(t.reward), s2, t.terminal);
  return true;
}

bool DdpgLearner::Step() {
  if (replay_.size() < options_.min_replay) return false;
  replay_.Sample(options_.ddpg.minibatch, &rng_, &batch_);
  last_ = ddpg_.Update(batch_);
  return last_.status == UpdateStatus::kApplied;
}

DdpgLearner::Diagnostics DdpgLearner::Diagnose() {
  Diagnostics d;
  const Eigen::Index n = batch_.s.cols();
  if (n == 0) return d;
  Mlp linear(ddpg_.actor().sizes(), Activation::kIdentity);
  linear.params() = ddpg_.actor().params();
  const Matrix<Scalar> z = linear.Forward(batch_.s);
  const Matrix<Scalar> pi = ddpg_.actor().Forward(batch_.s);
  const Matrix<Scalar> q = ddpg_.critic().Forward(batch_.s, pi);
  d.n = static_cast<int>(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double az = std::abs(static_cast<double>(z(0, i)));
    d.mean_abs_z += az / n;
    d.max_abs_z = std::max(d.max_abs_z, az);
    d.frac_z_above_3 += (az > 3.0 ? 1.0 : 0.0) / n;
    d.frac_z_above_9 += (az > 9.0 ? 1.0 : 0.0) / n;
    d.mean_q_pi += q(0, i) / n;
    d.mean_r += batch_.r(0, i) / n;
  }
  d.max_q_pi = q.maxCoeff();
  d.critic_loss = last_.critic_loss;
  d.actor_grad_norm = last_.actor_grad_norm;
  return d;
}

}  // namespace attractor::learner
