// Internal: forward and backward of one dense layer over a flat parameter
// vector. A layer's parameters are W (out x in, column-major) followed by b
// (out), starting at `offset`. Stateless functions; callers own all buffers.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "common/policy/scalar.h"

namespace attractor::detail {

struct DenseLayer {
  int in = 0;
  int out = 0;
  Eigen::Index offset = 0;  // index of W(0, 0) in the flat parameter vector
  Eigen::Index size() const { return static_cast<Eigen::Index>(out) * (in + 1); }
};

template <typename T>
Eigen::Map<const Matrix<T>> Weights(const T* params, const DenseLayer& l) {
  return Eigen::Map<const Matrix<T>>(params + l.offset, l.out, l.in);
}
template <typename T>
Eigen::Map<const Vector<T>> Bias(const T* params, const DenseLayer& l) {
  return Eigen::Map<const Vector<T>>(params + l.offset + Eigen::Index{l.out} * l.in, l.out);
}

// y = act(W x + b); x is in x n, y becomes out x n.
template <typename T>
void DenseForward(const T* params, const DenseLayer& l, const Matrix<T>& x, Activation act,
                  Matrix<T>* y) {
  y->resize(l.out, x.cols());
  y->noalias() = Weights(params, l) * x;
  y->colwise() += Bias(params, l);
  switch (act) {
    case Activation::kIdentity:
      break;
    case Activation::kTanh:
      *y = y->array().tanh();
      break;
    case Activation::kRelu:
      *y = y->cwiseMax(T(0));
      break;
  }
}

// dL/dy -> dL/dz in place, z the pre-activation of y = act(z).
template <typename T>
void ActivationBackward(Activation act, const Matrix<T>& y, Matrix<T>* dy) {
  // Plain loops, vectorized at -O3 (the network sources' level, see
  // common/policy/CMakeLists.txt): 2% faster than Eigen's select there.
  const Eigen::Index n = dy->size();
  T* d = dy->data();
  const T* v = y.data();
  switch (act) {
    case Activation::kIdentity:
      break;
    case Activation::kTanh:
      for (Eigen::Index i = 0; i < n; ++i) d[i] *= T(1) - v[i] * v[i];
      break;
    case Activation::kRelu:
      for (Eigen::Index i = 0; i < n; ++i) d[i] = v[i] > T(0) ? d[i] : T(0);
      break;
  }
}

// Backward of DenseForward. On entry *dy = dL/dy; on exit it holds dL/dz
// (pre-activation). Writes dL/dW, dL/db into grad (the same flat layout; grad
// may be null to skip them) and dL/dx into *dx (if not null).
template <typename T>
void DenseBackward(const T* params, const DenseLayer& l, const Matrix<T>& x, const Matrix<T>& y,
                   Activation act, Matrix<T>* dy, T* grad, Matrix<T>* dx) {
  ActivationBackward(act, y, dy);
  if (grad != nullptr) {
    Eigen::Map<Matrix<T>> dw(grad + l.offset, l.out, l.in);
    Eigen::Map<Vector<T>> db(grad + l.offset + Eigen::Index{l.out} * l.in, l.out);
    dw.noalias() = *dy * x.transpose();
    db.noalias() = dy->rowwise().sum();
  }
  if (dx != nullptr) {
    dx->resize(l.in, dy->cols());
    dx->noalias() = Weights(params, l).transpose() * *dy;
  }
}

// Fills W with U(-limit, limit), limit = sqrt(6 / fan_in) for a ReLU layer (He)
// and sqrt(6 / (fan_in + fan_out)) otherwise (Glorot); b = 0.
template <typename T, typename RngT>
void InitDense(T* params, const DenseLayer& l, Activation act, RngT& rng) {
  const double fan = act == Activation::kRelu ? l.in : l.in + l.out;
  const double limit = std::sqrt(6.0 / fan);
  const Eigen::Index nw = Eigen::Index{l.out} * l.in;
  for (Eigen::Index i = 0; i < nw; ++i)
    params[l.offset + i] = static_cast<T>(rng.Uniform(-limit, limit));
  for (Eigen::Index i = 0; i < l.out; ++i) params[l.offset + nw + i] = T(0);
}

}  // namespace attractor::detail
