// The DDPG critic Q(s, a) of the paper: the state enters the first hidden
// layer, the action joins at the second:
//   h1 = relu(W1 s + b1)                      state_dim -> hidden1
//   h2 = relu(W2 [h1; a] + b2)                hidden1 + action_dim -> hidden2
//   Q  = W3 h2 + b3                           hidden2 -> 1 (linear)
// The action input is the normalized action a / F in [-1, 1] (the actor's tanh
// output), so one critic serves every bound F.
//
// Parameters: one flat vector, layers in the order above (each W column-major,
// then b). Batches are one column per sample.
// Ownership: owns its parameters and workspace. Not thread-safe (Forward and
// Backward reuse internal buffers); const methods are safe concurrently.
#pragma once

#include <cstdint>

#include "common/policy/dense.h"
#include "common/policy/scalar.h"

namespace attractor::learner {

template <typename T>
class BasicCritic {
 public:
  // The paper's critic: 3 state inputs, 1 action, 128-128 hidden units.
  BasicCritic() : BasicCritic(3, 1, 128, 128) {}
  BasicCritic(int state_dim, int action_dim, int hidden1, int hidden2);

  // He-uniform hidden layers, Glorot-uniform output, zero biases (attractor::Rng).
  void Init(uint64_t seed);

  int state_dim() const { return l1_.in; }
  int action_dim() const { return l2_.in - l1_.out; }
  int hidden1() const { return l1_.out; }
  int hidden2() const { return l2_.out; }
  Eigen::Index num_params() const { return params_.size(); }
  Vector<T>& params() { return params_; }
  const Vector<T>& params() const { return params_; }

  // s: state_dim x n, a: action_dim x n (normalized). Returns Q, 1 x n, valid
  // until the next Forward; keeps activations for Backward.
  const Matrix<T>& Forward(const Eigen::Ref<const Matrix<T>>& s,
                           const Eigen::Ref<const Matrix<T>>& a);

  // dq: 1 x n, dL/dQ of the last Forward. Writes dL/dparams to *grad (resized;
  // null skips them) and returns dL/da (action_dim x n), valid until the next
  // Backward. The state gradient is not computed.
  const Matrix<T>& Backward(const Eigen::Ref<const Matrix<T>>& dq, Vector<T>* grad);

 private:
  detail::DenseLayer l1_, l2_, l3_;
  Vector<T> params_;
  Matrix<T> s_, h1a_, h2_, q_;         // forward: input, [h1; a], h2, Q
  Matrix<T> d3_, d2_, dx2_, d1_, da_;  // backward buffers
};

using Critic = BasicCritic<Scalar>;

}  // namespace attractor::learner
