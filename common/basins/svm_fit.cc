// FitSvm: the only code that calls libsvm (basin model building).
#include "common/basins/svm_classifier.h"

#include <libsvm/svm.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <stdexcept>
#include <string>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/rng.h"

namespace attractor {
namespace {

void Quiet(const char*) {}

// A temporary file name, removed by the destructor.
class TempFile {
 public:
  TempFile() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "attractor-svm-XXXXXX").string();
    const int fd = mkstemp(pattern.data());
    if (fd < 0) throw std::runtime_error("cannot create a temporary file for the SVM model");
    close(fd);
    path_ = pattern;
  }
  ~TempFile() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Dense rows as libsvm sparse nodes: features + 1 (terminator) per row.
struct Problem {
  std::vector<svm_node> nodes;
  std::vector<svm_node*> rows;
  std::vector<double> y;
  svm_problem prob{};
};

void Fill(const GridSpec& grid, std::span<const int8_t> labels, std::span<const uint64_t> points,
          Problem& p) {
  const int f = SvmFeatures(grid);
  const int axes = static_cast<int>(grid.sizes.size());
  p.nodes.resize(points.size() * (f + 1));
  p.rows.resize(points.size());
  p.y.resize(points.size());
  std::vector<double> obs(axes), feat(f);
  for (size_t i = 0; i < points.size(); ++i) {
    GridPoint(grid, points[i], obs);
    SvmFeaturesOf(grid, obs.data(), feat.data());
    svm_node* row = &p.nodes[i * (f + 1)];
    for (int j = 0; j < f; ++j) row[j] = {j + 1, feat[j]};
    row[f] = {-1, 0.0};
    p.rows[i] = row;
    p.y[i] = labels[points[i]];
  }
  p.prob.l = static_cast<int>(points.size());
  p.prob.y = p.y.data();
  p.prob.x = p.rows.data();
}

svm_parameter Parameters(double c, double gamma, double cache_mb) {
  svm_parameter param{};
  param.svm_type = C_SVC;
  param.kernel_type = RBF;
  param.gamma = gamma;
  param.C = c;
  param.cache_size = cache_mb;
  param.eps = 1e-3;
  param.shrinking = 1;
  param.probability = 0;
  param.nr_weight = 0;
  return param;
}

std::string SaveToString(const svm_model* model) {
  TempFile tmp;
  if (svm_save_model(tmp.path().c_str(), model) != 0)
    throw std::runtime_error("cannot write the SVM model to '" + tmp.path() + "'");
  return ReadWholeFile(tmp.path());
}

}  // namespace

void Validate(const SvmFitOptions& options) {
  if (options.train_points < 2 || options.search_points < 2 || options.validation_points < 0)
    throw InputError("svm: train and search points must be >= 2, validation points >= 0");
  if (options.c_values.empty() || options.gamma_values.empty())
    throw InputError("svm: needs at least one C and one gamma value");
  for (double v : options.c_values)
    if (!(v > 0)) throw InputError("svm: C values must be > 0");
  for (double v : options.gamma_values)
    if (!(v > 0)) throw InputError("svm: gamma values must be > 0");
  if (!(options.cache_mb >= 1)) throw InputError("svm: cache must be >= 1 MB");
}

pb::SvmModel FitSvm(const GridSpec& grid, std::span<const int8_t> labels,
                    const SvmFitOptions& options) {
  Validate(options);
  if (labels.size() != GridPoints(grid)) throw InputError("svm: labels do not match the grid");
  svm_set_print_string_function(Quiet);
  const auto start = std::chrono::steady_clock::now();

  // Labeled points in random order: training first, then validation.
  std::vector<uint64_t> points;
  for (uint64_t i = 0; i < labels.size(); ++i)
    if (labels[i] >= 0) points.push_back(i);
  if (points.size() < 2) throw InputError("svm: fewer than 2 labeled grid points");
  Rng rng(options.seed);
  for (size_t i = points.size() - 1; i > 0; --i)
    std::swap(points[i], points[rng.NextU64() % (i + 1)]);
  const size_t validation = std::min<size_t>(points.size() / 2, options.validation_points);
  const size_t train = std::min<size_t>(points.size() - validation, options.train_points);
  // Held-out points first, then the training ones (the search set a prefix).
  const size_t search = std::min(train, static_cast<size_t>(options.search_points));
  Problem tr, se, va;
  Fill(grid, labels, std::span<const uint64_t>(points).subspan(0, validation), va);
  Fill(grid, labels, std::span<const uint64_t>(points).subspan(validation, train), tr);
  Fill(grid, labels, std::span<const uint64_t>(points).subspan(validation, search), se);

  double best_c = options.c_values[0], best_gamma = options.gamma_values[0], best_acc = -1;
  const bool searching =
      validation > 0 && options.c_values.size() * options.gamma_values.size() > 1;
  if (searching) {
    for (double c : options.c_values) {
      for (double gamma : options.gamma_values) {
        const svm_parameter param = Parameters(c, gamma, options.cache_mb);
        svm_model* m = svm_train(&se.prob, &param);
        int correct = 0;
        for (size_t i = 0; i < validation; ++i) correct += svm_predict(m, va.rows[i]) == va.y[i];
        svm_free_and_destroy_model(&m);
        const double acc = static_cast<double>(correct) / static_cast<double>(validation);
        if (acc > best_acc) {
          best_acc = acc;
          best_c = c;
          best_gamma = gamma;
        }
      }
    }
  }
  const svm_parameter param = Parameters(best_c, best_gamma, options.cache_mb);
  if (const char* error = svm_check_parameter(&tr.prob, &param))
    throw InputError(std::string("svm: ") + error);
  svm_model* m = svm_train(&tr.prob, &param);
  if (!searching && validation > 0) {
    int correct = 0;
    for (size_t i = 0; i < validation; ++i) correct += svm_predict(m, va.rows[i]) == va.y[i];
    best_acc = static_cast<double>(correct) / static_cast<double>(validation);
  }
  pb::SvmModel out;
  try {
    out.set_libsvm_model(SaveToString(m));
  } catch (...) {
    svm_free_and_destroy_model(&m);
    throw;
  }
  out.set_support_vectors(static_cast<uint32_t>(svm_get_nr_sv(m)));
  svm_free_and_destroy_model(&m);
  out.set_c(best_c);
  out.set_gamma(best_gamma);
  out.set_train_points(static_cast<uint32_t>(train));
  out.set_validation_points(static_cast<uint32_t>(validation));
  out.set_search_points(static_cast<uint32_t>(searching ? search : 0));
  out.set_validation_accuracy(validation > 0 ? best_acc : 0.0);
  out.set_fit_seconds(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return out;
}

}  // namespace attractor
