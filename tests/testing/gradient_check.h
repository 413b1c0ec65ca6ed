// Test helper: central finite differences of a scalar function of a vector,
// compared with an analytic gradient. Double precision; not thread-safe.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>

namespace attractor::learner::testing {

// Largest |analytic - numeric| / max(1, |numeric|) over the components of x;
// f is evaluated at x +- h e_i (x is restored).
inline double MaxGradientError(Eigen::VectorXd* x, const std::function<double()>& f,
                               const Eigen::VectorXd& analytic, double h = 1e-6) {
  double worst = 0.0;
  for (Eigen::Index i = 0; i < x->size(); ++i) {
    const double xi = (*x)(i);
    (*x)(i) = xi + h;
    const double fp = f();
    (*x)(i) = xi - h;
    const double fm = f();
    (*x)(i) = xi;
    const double numeric = (fp - fm) / (2 * h);
    worst = std::max(worst, std::abs(analytic(i) - numeric) / std::max(1.0, std::abs(numeric)));
  }
  return worst;
}

}  // namespace attractor::learner::testing
