#include "common/basins/svm_classifier.h"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

#include "common/errors.h"

namespace attractor {
namespace {

// libsvm's model file text (svm_save_model): a header of "key values" lines
// up to "SV", then one line per support vector, "coef_1 .. coef_{k-1}
// index:value ...", the vectors grouped by class in the order of "label".
struct LibsvmModel {
  std::string kernel;
  double gamma = 0.0;
  int classes = 0;
  int total = 0;
  std::vector<double> rho;
  std::vector<int> labels, per_class;
  std::vector<std::vector<double>> coef;  // classes - 1 rows of total
  std::vector<double> sv;                 // total x features, dense
};

[[noreturn]] void Bad(const std::string& what) { throw InputError("svm model: " + what); }

LibsvmModel ParseLibsvmModel(const std::string& text, int features) {
  LibsvmModel m;
  std::istringstream in(text);
  std::string line;
  bool body = false;
  while (!body && std::getline(in, line)) {
    std::istringstream f(line);
    std::string key;
    f >> key;
    if (key == "SV") {
      body = true;
    } else if (key == "svm_type") {
      std::string t;
      f >> t;
      if (t != "c_svc") Bad("svm_type '" + t + "', expected c_svc");
    } else if (key == "kernel_type") {
      f >> m.kernel;
    } else if (key == "gamma") {
      f >> m.gamma;
    } else if (key == "nr_class") {
      f >> m.classes;
    } else if (key == "total_sv") {
      f >> m.total;
    } else if (key == "rho") {
      for (double v; f >> v;) m.rho.push_back(v);
    } else if (key == "label") {
      for (int v; f >> v;) m.labels.push_back(v);
    } else if (key == "nr_sv") {
      for (int v; f >> v;) m.per_class.push_back(v);
    }  // probA, probB, degree, coef0: unused by an RBF C-SVC without probabilities
  }
  if (!body) Bad("no SV section");
  if (m.kernel != "rbf") Bad("kernel '" + m.kernel + "', expected rbf");
  if (!(m.gamma > 0) || !std::isfinite(m.gamma)) Bad("gamma must be > 0");
  if (m.classes < 1 || m.classes > 64) Bad("nr_class " + std::to_string(m.classes));
  if (m.total < 0 || m.total > 10000000) Bad("total_sv " + std::to_string(m.total));
  const size_t pairs = static_cast<size_t>(m.classes) * (m.classes - 1) / 2;
  if (m.rho.size() != pairs || m.labels.size() != static_cast<size_t>(m.classes))
    Bad("rho or label count does not match nr_class");
  if (m.classes > 1) {
    if (m.per_class.size() != static_cast<size_t>(m.classes)) Bad("nr_sv count");
    long sum = 0;
    for (int n : m.per_class) {
      if (n < 0) Bad("negative nr_sv");
      sum += n;
    }
    if (sum != m.total) Bad("nr_sv does not add up to total_sv");
  }
  m.coef.assign(m.classes > 1 ? m.classes - 1 : 0, std::vector<double>(m.total));
  m.sv.assign(static_cast<size_t>(m.total) * features, 0.0);
  for (int i = 0; i < m.total; ++i) {
    if (!std::getline(in, line))
      Bad("truncated: " + std::to_string(i) + " of " + std::to_string(m.total) +
          " support vectors");
    const char* p = line.c_str();
    char* end = nullptr;
    for (auto& row : m.coef) {
      row[i] = std::strtod(p, &end);
      if (end == p || !std::isfinite(row[i])) Bad("support vector " + std::to_string(i));
      p = end;
    }
    while (true) {
      const long index = std::strtol(p, &end, 10);
      if (end == p) break;
      if (*end != ':' || index < 1 || index > features)
        Bad("support vector " + std::to_string(i) + ": feature index");
      p = end + 1;
      const double v = std::strtod(p, &end);
      if (end == p || !std::isfinite(v)) Bad("support vector " + std::to_string(i) + ": value");
      m.sv[static_cast<size_t>(i) * features + index - 1] = v;
      p = end;
    }
  }
  return m;
}

}  // namespace

int SvmFeatures(const GridSpec& grid) {
  int f = 0;
  for (const Interval& iv : grid.domain) f += iv.periodic ? 2 : 1;
  return f;
}

void SvmFeaturesOf(const GridSpec& grid, const double* obs, double* out) {
  int j = 0;
  for (size_t a = 0; a < grid.domain.size(); ++a) {
    const Interval& iv = grid.domain[a];
    if (iv.periodic) {
      const double angle = 2.0 * M_PI * (obs[a] - iv.lo) / (iv.hi - iv.lo);
      out[j++] = std::cos(angle);
      out[j++] = std::sin(angle);
    } else {
      out[j++] = 2.0 * (obs[a] - iv.lo) / (iv.hi - iv.lo) - 1.0;
    }
  }
}

SvmClassifier::SvmClassifier(const pb::SvmModel& model, GridSpec grid, AttractorSet attractors)
    : grid_(std::move(grid)), attractors_(std::move(attractors)), features_(SvmFeatures(grid_)) {
  if (model.libsvm_model().empty()) throw InputError("svm model: no libsvm model text");
  if (features_ > kMaxFeatures) throw InputError("svm model: too many features");
  LibsvmModel m = ParseLibsvmModel(model.libsvm_model(), features_);
  const int k = static_cast<int>(attractors_.attractors.size());
  for (int l : m.labels)
    if (l < 0 || l >= k)
      throw InputError("svm model: class label " + std::to_string(l) + " out of range");
  labels_ = std::move(m.labels);
  per_class_ = std::move(m.per_class);
  rho_ = std::move(m.rho);
  coef_ = std::move(m.coef);
  sv_ = std::move(m.sv);
  gamma_ = m.gamma;
  for (int c = 0, at = 0; c < static_cast<int>(per_class_.size()); at += per_class_[c++])
    start_.push_back(at);
}

int SvmClassifier::support_vectors() const {
  return static_cast<int>(sv_.size() / static_cast<size_t>(features_));
}

int SvmClassifier::ClassifyOne(const double* obs) const {
  double feat[kMaxFeatures];
  SvmFeaturesOf(grid_, obs, feat);
  for (int j = 0; j < features_; ++j)
    if (!std::isfinite(feat[j])) return kUndecided;
  const int classes = static_cast<int>(labels_.size());
  if (classes == 1) return labels_[0];
  // exp(-gamma |sv_s - feat|^2)
  auto kernel = [&](int s) {
    const double* sv = &sv_[static_cast<size_t>(s) * features_];
    double d2 = 0.0;
    for (int j = 0; j < features_; ++j) {
      const double d = sv[j] - feat[j];
      d2 += d * d;
    }
    return std::exp(-gamma_ * d2);
  };
  const int n = support_vectors();
  if (classes == 2) {  // one decision function: > 0 is the first label
    double sum = -rho_[0];
    for (int s = 0; s < n; ++s) sum += coef_[0][s] * kernel(s);
    return sum > 0 ? labels_[0] : labels_[1];
  }
  // libsvm's one-vs-one vote (svm_predict): pair (i, j) votes i when its
  // decision value is > 0.
  std::vector<double> kv(n);
  for (int s = 0; s < n; ++s) kv[s] = kernel(s);
  int votes[64] = {0};
  for (int i = 0, p = 0; i < classes; ++i)
    for (int j = i + 1; j < classes; ++j, ++p) {
      double sum = -rho_[p];
      for (int s = start_[i]; s < start_[i] + per_class_[i]; ++s) sum += coef_[j - 1][s] * kv[s];
      for (int s = start_[j]; s < start_[j] + per_class_[j]; ++s) sum += coef_[i][s] * kv[s];
      ++votes[sum > 0 ? i : j];
    }
  int best = 0;
  for (int i = 1; i < classes; ++i)
    if (votes[i] > votes[best]) best = i;
  return labels_[best];
}

void SvmClassifier::Classify(std::span<const double> obs, std::span<int> labels) {
  const size_t axes = grid_.sizes.size();
  if (obs.size() != labels.size() * axes)
    throw std::invalid_argument("SvmClassifier::Classify: obs and labels sizes differ");
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = ClassifyOne(&obs[i * axes]);
}

}  // namespace attractor
