// Adam (Kingma & Ba 2014) over a flat parameter vector:
//   m = b1 m + (1 - b1) g,  v = b2 v + (1 - b2) g^2,  t += 1
//   p -= lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)
// Its state (m, v, step count) is exposed so checkpoints can save and restore it.
// Ownership: owns m and v; the parameters and gradient are the caller's.
// Not thread-safe.
#pragma once

#include <cstdint>

#include "common/policy/scalar.h"

namespace attractor::learner {

struct AdamOptions {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};

template <typename T>
class BasicAdam {
 public:
  BasicAdam(Eigen::Index num_params, AdamOptions options);

  // One descent step: params -= update(grad). Sizes must equal num_params.
  void Step(Vector<T>* params, const Vector<T>& grad);

  const AdamOptions& options() const { return options_; }
  const Vector<T>& m() const { return m_; }
  const Vector<T>& v() const { return v_; }
  int64_t step() const { return step_; }
  // Restores a saved state; throws std::invalid_argument on a size mismatch or
  // a negative step.
  void SetState(const Vector<T>& m, const Vector<T>& v, int64_t step);

 private:
  AdamOptions options_;
  Vector<T> m_, v_;
  int64_t step_ = 0;
};

using Adam = BasicAdam<Scalar>;

}  // namespace attractor::learner
