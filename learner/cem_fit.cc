#include "learner/cem_fit.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace attractor::learner {

template <typename T>
CemFitResult FitCemPolicy(const Matrix<T>& states, const Matrix<T>& targets,
                          const CemFitOptions& options, BasicMlp<T>* policy, BasicAdam<T>* adam,
                          Rng* rng) {
  const Eigen::Index n = states.cols();
  if (n < 1 || states.rows() != policy->input_size() || targets.rows() != 1 ||
      targets.cols() != n || policy->output_size() != 1 || options.minibatch < 1)
    throw std::invalid_argument("FitCemPolicy: inconsistent shapes or options");
  std::vector<Eigen::Index> order(n);
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  Matrix<T> x(states.rows(), options.minibatch), t(1, options.minibatch), dy;
  Vector<T> grad;
  CemFitResult result;
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    for (Eigen::Index i = n - 1; i > 0; --i)  // Fisher-Yates
      std::swap(order[i], order[rng->NextU64() % static_cast<uint64_t>(i + 1)]);
    double sum = 0.0;
    for (Eigen::Index start = 0; start < n; start += options.minibatch) {
      const Eigen::Index m = std::min<Eigen::Index>(options.minibatch, n - start);
      x.resize(states.rows(), m);
      t.resize(1, m);
      for (Eigen::Index j = 0; j < m; ++j) {
        x.col(j) = states.col(order[start + j]);
        t(0, j) = targets(0, order[start + j]);
      }
      dy = policy->Forward(x) - t;
      const double loss = static_cast<double>(dy.squaredNorm());
      dy *= T(2) / static_cast<T>(m);
      policy->Backward(dy, &grad);
      if (!std::isfinite(loss) || !std::isfinite(grad.squaredNorm())) {
        ++result.refused;
        continue;
      }
      sum += loss;
      adam->Step(&policy->params(), grad);
      ++result.steps;
    }
    const double mse = sum / static_cast<double>(n);
    if (epoch == 0) result.first_epoch_mse = mse;
    result.last_epoch_mse = mse;
  }
  return result;
}

template CemFitResult FitCemPolicy<float>(const Matrix<float>&, const Matrix<float>&,
                                          const CemFitOptions&, BasicMlp<float>*, BasicAdam<float>*,
                                          Rng*);
template CemFitResult FitCemPolicy<double>(const Matrix<double>&, const Matrix<double>&,
                                           const CemFitOptions&, BasicMlp<double>*,
                                           BasicAdam<double>*, Rng*);

}  // namespace attractor::learner
