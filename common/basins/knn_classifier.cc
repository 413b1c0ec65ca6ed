#include "common/basins/knn_classifier.h"

#include <nanoflann.hpp>

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "common/errors.h"

namespace attractor {

void ToUnitBox(const Domain& domain, const double* obs, float* unit) {
  for (size_t a = 0; a < domain.size(); ++a) {
    const Interval& d = domain[a];
    double u = (obs[a] - d.lo) / (d.hi - d.lo);
    if (d.periodic) u -= std::floor(u);
    unit[a] = static_cast<float>(u);
  }
}

// Points per kd-tree leaf. Larger leaves build faster: a Duffing adaptive
// build (25,000 labels, 2.5 million trajectory states, rebuilt each batch)
// took 10.0 / 8.6 / 8.2 / 7.3 / 7.4 s with 8 / 16 / 32 / 64 / 128.
constexpr int kLeafSize = 64;

// The kd-tree over the stored points (nanoflann's dataset adaptor interface).
struct KnnClassifier::Index {
  struct Cloud {
    std::vector<float> points;
    size_t dim = 0;
    size_t kdtree_get_point_count() const { return points.size() / dim; }
    float kdtree_get_pt(size_t i, size_t a) const { return points[i * dim + a]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud>,
                                                   Cloud, -1, uint32_t>;
  Cloud cloud;
  std::unique_ptr<Tree> tree;
};

KnnClassifier::KnnClassifier(Domain domain, std::span<const Labeled> parts, AttractorSet attractors,
                             int k)
    : domain_(std::move(domain)),
      attractors_(std::move(attractors)),
      k_(k),
      index_(std::make_unique<Index>()) {
  const size_t dim = domain_.size();
  size_t n = 0;
  for (const Labeled& p : parts) {
    if (p.states.size() != p.labels.size() * dim)
      throw InputError("knn classifier: " + std::to_string(p.states.size()) + " values for " +
                       std::to_string(p.labels.size()) + " states of " + std::to_string(dim));
    n += p.labels.size();
  }
  std::vector<float> unit(n * dim);
  std::vector<int8_t> labels;
  labels.reserve(n);
  for (const Labeled& p : parts) {
    for (size_t i = 0; i < p.labels.size(); ++i)
      ToUnitBox(domain_, &p.states[i * dim], &unit[(labels.size() + i) * dim]);
    labels.insert(labels.end(), p.labels.begin(), p.labels.end());
  }
  Store(std::move(unit), labels);
}

KnnClassifier::KnnClassifier(Domain domain, std::span<const double> states,
                             std::span<const int8_t> labels, AttractorSet attractors, int k)
    : KnnClassifier(std::move(domain), std::array{Labeled{states, labels}}, std::move(attractors),
                    k) {}

KnnClassifier::KnnClassifier(Domain domain, AttractorSet attractors, int k)
    : domain_(std::move(domain)),
      attractors_(std::move(attractors)),
      k_(k),
      index_(std::make_unique<Index>()) {}

KnnClassifier KnnClassifier::FromUnitBox(Domain domain, std::span<const float> unit,
                                         std::span<const int8_t> labels, AttractorSet attractors,
                                         int k) {
  KnnClassifier c(std::move(domain), std::move(attractors), k);
  c.Store(std::vector<float>(unit.begin(), unit.end()), labels);
  return c;
}

void KnnClassifier::Store(std::vector<float> unit, std::span<const int8_t> labels) {
  const size_t dim = domain_.size();
  const int classes = static_cast<int>(attractors_.attractors.size());
  if (dim < 1) throw InputError("knn classifier: empty domain");
  for (const Interval& d : domain_)
    if (!(d.hi > d.lo) || !std::isfinite(d.lo) || !std::isfinite(d.hi))
      throw InputError("knn classifier: bad domain interval for '" + d.name + "'");
  if (k_ < 1 || k_ > kMaxNeighbors)
    throw InputError("knn classifier: k must be in [1, " + std::to_string(kMaxNeighbors) + "]");
  if (classes < 1) throw InputError("knn classifier: no attractors");

  // The decided states (moved to the front of unit, in order), then the
  // ghosts of periodic axes.
  if (unit.size() != labels.size() * dim)
    throw InputError("knn classifier: " + std::to_string(unit.size()) + " values for " +
                     std::to_string(labels.size()) + " states of " + std::to_string(dim));
  labels_.reserve(labels.size());
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] == kUndecided) continue;
    if (labels[i] < 0 || labels[i] >= classes)
      throw InputError("knn classifier: label " + std::to_string(labels[i]) + " out of range");
    const size_t to = labels_.size();
    for (size_t a = 0; a < dim; ++a) {
      const float u = unit[i * dim + a];
      if (!(u >= 0.0f && u <= 1.0f)) throw InputError("knn classifier: a state outside the domain");
      unit[to * dim + a] = u;
    }
    labels_.push_back(labels[i]);
  }
  Index::Cloud& cloud = index_->cloud;
  cloud.dim = dim;
  unit.resize(labels_.size() * dim);
  cloud.points = std::move(unit);
  if (labels_.empty()) throw InputError("knn classifier: no decided state");
  decided_ = labels_.size();
  std::vector<float> u(dim);
  for (size_t a = 0; a < dim; ++a) {
    if (!domain_[a].periodic) continue;
    const size_t n = labels_.size();
    for (size_t i = 0; i < n; ++i) {
      const float c = cloud.points[i * dim + a];
      float shift = 0.0f;
      if (c < kPeriodicMargin) shift = 1.0f;
      if (c > 1.0 - kPeriodicMargin) shift = -1.0f;
      if (shift == 0.0f) continue;
      for (size_t b = 0; b < dim; ++b) u[b] = cloud.points[i * dim + b];
      u[a] += shift;
      cloud.points.insert(cloud.points.end(), u.begin(), u.end());
      labels_.push_back(labels_[i]);
    }
  }
  index_->tree = std::make_unique<Index::Tree>(
      static_cast<int>(dim), cloud, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize));
}

KnnClassifier::~KnnClassifier() = default;
KnnClassifier::KnnClassifier(KnnClassifier&&) noexcept = default;

const float* KnnClassifier::UnitPoint(size_t i) const {
  return &index_->cloud.points[i * domain_.size()];
}

size_t KnnClassifier::Nearest(const float* unit, int k, uint32_t* index, float* d2) const {
  nanoflann::KNNResultSet<float, uint32_t> result(static_cast<size_t>(k));
  result.init(index, d2);
  index_->tree->findNeighbors(result, unit, nanoflann::SearchParams());
  return result.size();
}

KnnClassifier::Vote KnnClassifier::VoteOf(const double* obs) const {
  const size_t dim = domain_.size();
  std::array<float, 16> u{};
  std::vector<float> big;
  float* q = u.data();
  if (dim > u.size()) {
    big.resize(dim);
    q = big.data();
  }
  ToUnitBox(domain_, obs, q);
  std::array<uint32_t, kMaxNeighbors> idx;
  std::array<float, kMaxNeighbors> d2;
  const size_t found = Nearest(q, k_, idx.data(), d2.data());
  std::array<double, 64> weight{};
  const int classes = static_cast<int>(attractors_.attractors.size());
  std::vector<double> many;
  double* w = weight.data();
  if (classes > static_cast<int>(weight.size())) {
    many.assign(classes, 0.0);
    w = many.data();
  }
  double total = 0.0;
  for (size_t j = 0; j < found; ++j) {
    const double wj = 1.0 / (std::sqrt(static_cast<double>(d2[j])) + 1e-9);
    w[labels_[idx[j]]] += wj;
    total += wj;
  }
  Vote v;
  v.nearest = found > 0 ? std::sqrt(static_cast<double>(d2[0])) : INFINITY;
  double best = 0.0;
  for (int c = 0; c < classes; ++c)
    if (w[c] > best) {
      best = w[c];
      v.label = c;
    }
  v.agreement = total > 0.0 ? best / total : 0.0;
  return v;
}

void KnnClassifier::Classify(std::span<const double> obs, std::span<int> labels) {
  const size_t dim = domain_.size();
  if (obs.size() != labels.size() * dim)
    throw std::invalid_argument("KnnClassifier::Classify: obs and labels sizes differ");
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = VoteOf(&obs[i * dim]).label;
}

}  // namespace attractor
