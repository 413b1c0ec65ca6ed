#include "learner/adam.h"

#include <cmath>
#include <stdexcept>

namespace attractor::learner {

template <typename T>
BasicAdam<T>::BasicAdam(Eigen::Index num_params, AdamOptions options)
    : options_(options), m_(Vector<T>::Zero(num_params)), v_(Vector<T>::Zero(num_params)) {}

template <typename T>
void BasicAdam<T>::Step(Vector<T>* params, const Vector<T>& grad) {
  if (params->size() != m_.size() || grad.size() != m_.size())
    throw std::invalid_argument("Adam::Step: size mismatch");
  ++step_;
  const double c1 = 1.0 - std::pow(options_.beta1, static_cast<double>(step_));
  const double c2 = 1.0 - std::pow(options_.beta2, static_cast<double>(step_));
  const T b1 = static_cast<T>(options_.beta1), b2 = static_cast<T>(options_.beta2);
  const T step_size = static_cast<T>(options_.lr / c1);
  const T inv_sqrt_c2 = static_cast<T>(1.0 / std::sqrt(c2));
  const T eps = static_cast<T>(options_.eps);
  m_ = b1 * m_ + (T(1) - b1) * grad;
  v_ = b2 * v_ + (T(1) - b2) * grad.cwiseAbs2();
  params->array() -= step_size * m_.array() / (v_.array().sqrt() * inv_sqrt_c2 + eps);
}

template <typename T>
void BasicAdam<T>::SetState(const Vector<T>& m, const Vector<T>& v, int64_t step) {
  if (m.size() != m_.size() || v.size() != v_.size() || step < 0)
    throw std::invalid_argument("Adam::SetState: state does not match the optimizer");
  m_ = m;
  v_ = v;
  step_ = step;
}

template class BasicAdam<float>;
template class BasicAdam<double>;

}  // namespace attractor::learner
