// Multilayer perceptron: dense layers, ReLU hidden activations, a chosen output
// activation (tanh for policies, identity for regressors).
//
// Parameters are one flat contiguous vector (per layer: W out x in column-major,
// then b), so optimizers, soft target updates and serialization are plain loops
// or one copy. Batches are one column per sample (common/policy/scalar.h).
//
// Ownership: the network owns its parameters and its forward/backward
// workspace. Not thread-safe: Forward and Backward reuse internal buffers (one
// network per thread); const methods are safe to call concurrently.
#pragma once

#include <cstdint>
#include <vector>

#include "common/policy/dense.h"
#include "common/policy/scalar.h"

namespace attractor {

template <typename T>
class BasicMlp {
 public:
  // sizes = {input, hidden..., output}, at least two entries, all positive.
  // Parameters are zero until Init or params() assignment.
  BasicMlp(std::vector<int> sizes, Activation output);

  // He-uniform hidden layers, Glorot-uniform output layer, zero biases, drawn
  // from attractor::Rng(seed) in layer order.
  void Init(uint64_t seed);

  const std::vector<int>& sizes() const { return sizes_; }
  Activation output_activation() const { return output_; }
  int input_size() const { return sizes_.front(); }
  int output_size() const { return sizes_.back(); }
  Eigen::Index num_params() const { return params_.size(); }
  Vector<T>& params() { return params_; }
  const Vector<T>& params() const { return params_; }

  // x: input_size x n. Returns the output_size x n output, valid until the next
  // Forward. Keeps the activations for Backward.
  const Matrix<T>& Forward(const Eigen::Ref<const Matrix<T>>& x);

  // dy: output_size x n, dL/d(output) of the last Forward. Writes dL/dparams to
  // *grad (resized to num_params(); null skips it) and returns dL/dx
  // (input_size x n), valid until the next Backward.
  // dz (may be null): an extra gradient dL/dz with respect to the output
  // layer's pre-activation z (output = act(z)), added after the activation's
  // derivative, so it reaches the parameters even where tanh is saturated.
  const Matrix<T>& Backward(const Eigen::Ref<const Matrix<T>>& dy, Vector<T>* grad,
                            const Matrix<T>* dz = nullptr);

  // The output layer's pre-activation z of the last Forward (output_size x n).
  Matrix<T> OutputPreActivation() const;

 private:
  Activation LayerActivation(size_t l) const {
    return l + 1 == layers_.size() ? output_ : Activation::kRelu;
  }

  std::vector<int> sizes_;
  Activation output_;
  std::vector<detail::DenseLayer> layers_;
  Vector<T> params_;
  std::vector<Matrix<T>> acts_;  // acts_[0] = input, acts_[l + 1] = output of layer l
  Matrix<T> delta_, dx_;         // backward ping-pong buffers
};

using Mlp = BasicMlp<Scalar>;

}  // namespace attractor
