#include "learner/critic.h"

#include <stdexcept>

#include "common/rng.h"

namespace attractor::learner {

template <typename T>
BasicCritic<T>::BasicCritic(int state_dim, int action_dim, int hidden1, int hidden2) {
  if (state_dim <= 0 || action_dim <= 0 || hidden1 <= 0 || hidden2 <= 0)
    throw std::invalid_argument("Critic sizes must be positive");
  l1_ = {state_dim, hidden1, 0};
  l2_ = {hidden1 + action_dim, hidden2, l1_.size()};
  l3_ = {hidden2, 1, l1_.size() + l2_.size()};
  params_ = Vector<T>::Zero(l1_.size() + l2_.size() + l3_.size());
}

template <typename T>
void BasicCritic<T>::Init(uint64_t seed) {
  Rng rng(seed);
  detail::InitDense(params_.data(), l1_, Activation::kRelu, rng);
  detail::InitDense(params_.data(), l2_, Activation::kRelu, rng);
  detail::InitDense(params_.data(), l3_, Activation::kIdentity, rng);
}

template <typename T>
const Matrix<T>& BasicCritic<T>::Forward(const Eigen::Ref<const Matrix<T>>& s,
                                         const Eigen::Ref<const Matrix<T>>& a) {
  if (s.rows() != state_dim() || a.rows() != action_dim() || a.cols() != s.cols())
    throw std::invalid_argument("Critic::Forward: wrong input shapes");
  s_ = s;
  h1a_.resize(l2_.in, s.cols());
  // h1 is computed straight into the top rows of [h1; a].
  auto h1 = h1a_.topRows(l1_.out);
  h1.noalias() = detail::Weights(params_.data(), l1_) * s_;
  h1.colwise() += detail::Bias(params_.data(), l1_);
  h1 = h1.cwiseMax(T(0));
  h1a_.bottomRows(action_dim()) = a;
  detail::DenseForward(params_.data(), l2_, h1a_, Activation::kRelu, &h2_);
  detail::DenseForward(params_.data(), l3_, h2_, Activation::kIdentity, &q_);
  return q_;
}

template <typename T>
const Matrix<T>& BasicCritic<T>::Backward(const Eigen::Ref<const Matrix<T>>& dq, Vector<T>* grad) {
  if (dq.rows() != 1 || dq.cols() != q_.cols())
    throw std::invalid_argument("Critic::Backward: gradient shape does not match the last Forward");
  if (grad != nullptr) grad->resize(num_params());
  T* g = grad != nullptr ? grad->data() : nullptr;
  d3_ = dq;
  detail::DenseBackward(params_.data(), l3_, h2_, q_, Activation::kIdentity, &d3_, g, &d2_);
  detail::DenseBackward(params_.data(), l2_, h1a_, h2_, Activation::kRelu, &d2_, g, &dx2_);
  da_ = dx2_.bottomRows(action_dim());
  if (g != nullptr) {
    // Layer 1 parameter gradients: through relu(h1) from the top rows of dx2.
    auto h1 = h1a_.topRows(l1_.out);
    d1_ = (h1.array() > T(0)).select(dx2_.topRows(l1_.out), T(0));
    Eigen::Map<Matrix<T>> dw(g + l1_.offset, l1_.out, l1_.in);
    Eigen::Map<Vector<T>> db(g + l1_.offset + Eigen::Index{l1_.out} * l1_.in, l1_.out);
    dw.noalias() = d1_ * s_.transpose();
    db.noalias() = d1_.rowwise().sum();
  }
  return da_;
}

template class BasicCritic<float>;
template class BasicCritic<double>;

}  // namespace attractor::learner
