#include "common/policy/mlp.h"

#include <stdexcept>
#include <utility>

#include "common/errors.h"
#include "common/rng.h"

namespace attractor {

std::string ActivationName(Activation a) {
  switch (a) {
    case Activation::kIdentity:
      return "identity";
    case Activation::kTanh:
      return "tanh";
    case Activation::kRelu:
      return "relu";
  }
  return "unknown";
}

Activation ParseActivation(const std::string& name) {
  if (name == "identity") return Activation::kIdentity;
  if (name == "tanh") return Activation::kTanh;
  if (name == "relu") return Activation::kRelu;
  throw InputError("unknown activation '" + name + "' (expected identity, tanh or relu)");
}

template <typename T>
BasicMlp<T>::BasicMlp(std::vector<int> sizes, Activation output)
    : sizes_(std::move(sizes)), output_(output) {
  if (sizes_.size() < 2) throw std::invalid_argument("Mlp needs at least two layer sizes");
  Eigen::Index offset = 0;
  for (size_t l = 0; l + 1 < sizes_.size(); ++l) {
    if (sizes_[l] <= 0 || sizes_[l + 1] <= 0)
      throw std::invalid_argument("Mlp layer sizes must be positive");
    layers_.push_back({sizes_[l], sizes_[l + 1], offset});
    offset += layers_.back().size();
  }
  params_ = Vector<T>::Zero(offset);
  acts_.resize(sizes_.size());
}

template <typename T>
void BasicMlp<T>::Init(uint64_t seed) {
  Rng rng(seed);
  for (size_t l = 0; l < layers_.size(); ++l)
    detail::InitDense(params_.data(), layers_[l], LayerActivation(l), rng);
}

template <typename T>
const Matrix<T>& BasicMlp<T>::Forward(const Eigen::Ref<const Matrix<T>>& x) {
  if (x.rows() != input_size()) throw std::invalid_argument("Mlp::Forward: wrong input rows");
  acts_[0] = x;
  for (size_t l = 0; l < layers_.size(); ++l)
    detail::DenseForward(params_.data(), layers_[l], acts_[l], LayerActivation(l), &acts_[l + 1]);
  return acts_.back();
}

template <typename T>
const Matrix<T>& BasicMlp<T>::Backward(const Eigen::Ref<const Matrix<T>>& dy, Vector<T>* grad,
                                       const Matrix<T>* dz) {
  if (dy.rows() != output_size() || dy.cols() != acts_.back().cols())
    throw std::invalid_argument("Mlp::Backward: gradient shape does not match the last Forward");
  if (dz != nullptr && (dz->rows() != dy.rows() || dz->cols() != dy.cols()))
    throw std::invalid_argument("Mlp::Backward: pre-activation gradient shape mismatch");
  if (grad != nullptr) grad->resize(num_params());
  T* g = grad != nullptr ? grad->data() : nullptr;
  delta_ = dy;
  for (size_t l = layers_.size(); l-- > 0;) {
    Activation act = LayerActivation(l);
    if (dz != nullptr && l + 1 == layers_.size()) {
      detail::ActivationBackward(act, acts_[l + 1], &delta_);
      delta_ += *dz;
      act = Activation::kIdentity;
    }
    detail::DenseBackward(params_.data(), layers_[l], acts_[l], acts_[l + 1], act, &delta_, g,
                          &dx_);
    std::swap(delta_, dx_);
  }
  return delta_;
}

template <typename T>
Matrix<T> BasicMlp<T>::OutputPreActivation() const {
  const detail::DenseLayer& l = layers_.back();
  const Matrix<T>& x = acts_[layers_.size() - 1];
  Matrix<T> z = detail::Weights(params_.data(), l) * x;
  z.colwise() += detail::Bias(params_.data(), l);
  return z;
}

template class BasicMlp<float>;
template class BasicMlp<double>;

}  // namespace attractor
