#include "common/basins/fast_classifier.h"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "common/errors.h"

namespace attractor {

FastClassifier::FastClassifier(GridSpec grid, std::vector<int8_t> labels, AttractorSet attractors,
                               double sigma)
    : grid_(std::move(grid)),
      labels_(std::move(labels)),
      attractors_(std::move(attractors)),
      axes_(static_cast<int>(grid_.sizes.size())),
      k_(static_cast<int>(attractors_.attractors.size())),
      sigma_(sigma) {
  if (!(sigma_ > 0.0 && sigma_ <= kRadius)) throw InputError("fast classifier: bad sigma");
  if (axes_ < 1 || axes_ > kMaxAxes || grid_.domain.size() != grid_.sizes.size())
    throw InputError("fast classifier: grid must have 1.." + std::to_string(kMaxAxes) + " axes");
  for (int n : grid_.sizes)
    if (n < 2) throw InputError("fast classifier: grid sizes must be >= 2");
  const int k = static_cast<int>(attractors_.attractors.size());
  if (k < 1 || k > kMaxAttractors)
    throw InputError("fast classifier: needs 1.." + std::to_string(kMaxAttractors) +
                     " attractors, got " + std::to_string(k));
  if (labels_.size() != GridPoints(grid_))
    throw InputError("fast classifier: " + std::to_string(labels_.size()) + " labels for " +
                     std::to_string(GridPoints(grid_)) + " grid points");
  for (int8_t l : labels_)
    if (l < kUndecided || l >= k)
      throw InputError("fast classifier: grid label " + std::to_string(l) + " out of range");
  stride_.assign(axes_, 1);
  for (int a = axes_ - 2; a >= 0; --a) stride_[a] = stride_[a + 1] * grid_.sizes[a + 1];
  Smooth();
}

void FastClassifier::Smooth() {
  const int64_t points = static_cast<int64_t>(labels_.size());
  std::vector<double> field(static_cast<size_t>(points) * k_, 0.0);
  for (int64_t p = 0; p < points; ++p)
    if (labels_[p] >= 0) field[p * k_ + labels_[p]] = 1.0;
  double kernel[2 * kRadius + 1];
  for (int d = -kRadius; d <= kRadius; ++d)
    kernel[d + kRadius] = std::exp(-0.5 * d * d / (sigma_ * sigma_));
  std::vector<double> line, out;
  std::vector<int64_t> at;  // line index of i - kRadius (clamped or wrapped, as Offset)
  for (int a = 0; a < axes_; ++a) {
    const int64_t n = grid_.sizes[a], stride = stride_[a];
    line.resize(static_cast<size_t>(n) * k_);
    out.resize(line.size());
    at.resize(static_cast<size_t>(n) + 2 * kRadius);
    for (int64_t i = -kRadius; i < n + kRadius; ++i) at[i + kRadius] = Offset(a, i) / stride;
    // Every line along axis a: the points with index 0 on axis a, p = high *
    // n * stride + low (low < stride).
    for (int64_t high = 0; high < points / (n * stride); ++high)
      for (int64_t low = 0; low < stride; ++low) {
        const int64_t p = high * n * stride + low;
        for (int64_t i = 0; i < n; ++i)
          for (int l = 0; l < k_; ++l) line[i * k_ + l] = field[(p + i * stride) * k_ + l];
        for (int64_t i = 0; i < n; ++i)
          for (int l = 0; l < k_; ++l) {
            double s = 0.0;
            for (int d = 0; d <= 2 * kRadius; ++d) s += kernel[d] * line[at[i + d] * k_ + l];
            out[i * k_ + l] = s;
          }
        for (int64_t i = 0; i < n; ++i)
          for (int l = 0; l < k_; ++l) field[(p + i * stride) * k_ + l] = out[i * k_ + l];
      }
  }
  field_.assign(field.begin(), field.end());
}

void FastClassifier::Cell(const double* obs, int64_t* i, double* f) const {
  for (int a = 0; a < axes_; ++a) {
    const Interval& iv = grid_.domain[a];
    const int n = grid_.sizes[a];
    double u = (obs[a] - iv.lo) / (iv.hi - iv.lo);
    if (iv.periodic) {
      u = std::isfinite(u) ? (u - std::floor(u)) * n : 0.0;  // [0, n]
      i[a] = static_cast<int64_t>(u);
      if (i[a] >= n) i[a] = n - 1;  // u rounded up to n
    } else {
      u = std::isnan(u) ? 0.0 : std::fmin(std::fmax(u, 0.0), 1.0) * (n - 1);
      i[a] = static_cast<int64_t>(u);
      if (i[a] > n - 2) i[a] = n - 2;
    }
    f[a] = u - static_cast<double>(i[a]);
  }
}

int64_t FastClassifier::Offset(int a, int64_t i) const {
  const int64_t n = grid_.sizes[a];
  if (grid_.domain[a].periodic) {
    // Cells give i in [0, n]: one subtraction; the division only elsewhere.
    if (i == n) {
      i = 0;
    } else if (i < 0 || i > n) {
      i %= n;
      if (i < 0) i += n;
    }
  } else {
    i = i < 0 ? 0 : (i >= n ? n - 1 : i);
  }
  return i * stride_[a];
}

int FastClassifier::ClassifyOne(const double* obs) const {
  int64_t cell[kMaxAxes], lo[kMaxAxes], hi[kMaxAxes];
  double f[kMaxAxes];
  Cell(obs, cell, f);
  for (int a = 0; a < axes_; ++a) {
    lo[a] = Offset(a, cell[a]);
    hi[a] = Offset(a, cell[a] + 1);
  }
  std::array<double, kMaxAttractors> value{};
  for (int c = 0; c < (1 << axes_); ++c) {
    int64_t index = 0;
    double w = 1.0;
    for (int a = 0; a < axes_; ++a) {
      if (c >> a & 1) {
        index += hi[a];
        w *= f[a];
      } else {
        index += lo[a];
        w *= 1.0 - f[a];
      }
    }
    const float* v = &field_[index * k_];
    for (int l = 0; l < k_; ++l) value[l] += w * v[l];
  }
  int best = kUndecided;
  double best_value = 0.0;
  for (int l = 0; l < k_; ++l)
    if (value[l] > best_value) {
      best_value = value[l];
      best = l;
    }
  return best;
}

bool FastClassifier::OnBoundary(const double* obs) const {
  int64_t cell[kMaxAxes];
  double f[kMaxAxes];
  Cell(obs, cell, f);
  int first = 0;
  for (int c = 0; c < (1 << axes_); ++c) {
    int64_t index = 0;
    for (int a = 0; a < axes_; ++a) index += Offset(a, cell[a] + (c >> a & 1));
    if (c == 0) {
      first = labels_[index];
    } else if (labels_[index] != first) {
      return true;
    }
  }
  return false;
}

bool FastClassifier::OutsideDomain(const double* obs) const {
  for (int a = 0; a < axes_; ++a) {
    const Interval& iv = grid_.domain[a];
    if (!iv.periodic && !(obs[a] >= iv.lo && obs[a] <= iv.hi)) return true;
  }
  return false;
}

void FastClassifier::Classify(std::span<const double> obs, std::span<int> labels) {
  if (obs.size() != labels.size() * static_cast<size_t>(axes_))
    throw std::invalid_argument("FastClassifier::Classify: obs and labels sizes differ");
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = ClassifyOne(&obs[i * axes_]);
}

}  // namespace attractor
