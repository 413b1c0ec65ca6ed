#include "common/basins/svm_classifier.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "common/basins/basin_model.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/rng.h"
#include "common/systems.h"

#include <libsvm/svm.h>

namespace attractor {
namespace {

TEST(SvmClassifier, FeaturesScaledAndPhaseContinuous) {
  auto sys = MakeSystem("duffing");
  const GridSpec grid = MakeGrid(*sys, 8);
  ASSERT_EQ(SvmFeatures(grid), 4);
  const double lo[3] = {-10, -15, 0}, hi[3] = {10, 15, 2 * M_PI};
  double a[4], b[4];
  SvmFeaturesOf(grid, lo, a);
  SvmFeaturesOf(grid, hi, b);
  EXPECT_DOUBLE_EQ(a[0], -1);
  EXPECT_DOUBLE_EQ(a[1], -1);
  EXPECT_DOUBLE_EQ(b[0], 1);
  EXPECT_DOUBLE_EQ(b[1], 1);
  EXPECT_NEAR(a[2], b[2], 1e-12);  // phi = 0 and 2 pi: the same features
  EXPECT_NEAR(a[3], b[3], 1e-12);
}

TEST(SvmClassifier, BadOptionsRefused) {
  SvmFitOptions o;
  o.c_values = {};
  EXPECT_THROW(Validate(o), InputError);
  o = {};
  o.gamma_values = {0.0};
  EXPECT_THROW(Validate(o), InputError);
  o = {};
  o.train_points = 1;
  EXPECT_THROW(Validate(o), InputError);
}

// The real Duffing basins on a 16^3 grid: fit, write the model file, read it
// back and classify the training points.
TEST(SvmClassifier, SmallGridRoundTripsAndFitsTrainingPoints) {
  auto sys = MakeSystem("duffing");
  const AttractorSet set = DiscoverAttractors(sys);
  const GridSpec grid = MakeGrid(*sys, 16);
  std::vector<int8_t> labels(GridPoints(grid), kNotLabeled);
  LabelingOptions labeling;
  labeling.labeler.integrator = LabelerOptions{}.integrator;
  ASSERT_TRUE(LabelGrid(sys, set, grid, labeling, labels));

  SvmFitOptions options;
  options.train_points = 3000;
  options.validation_points = 1000;
  options.c_values = {10, 100};
  options.gamma_values = {3, 10};
  pb::BasinModel model;
  *model.mutable_system() = ToProto(*sys, sys->DefaultDomain());
  *model.mutable_grid() = ToProto(grid);
  *model.mutable_labeler() = ToProto(LabelerOptions{}, DiscoveryOptions{});
  for (auto& a : ToProto(set)) *model.add_attractors() = a;
  model.set_classifier_kind("svm");
  model.set_labels(std::string(labels.begin(), labels.end()));
  *model.mutable_svm() = FitSvm(grid, labels, options);
  EXPECT_EQ(model.svm().train_points(), 3000u);
  EXPECT_EQ(model.svm().validation_points(), 1000u);
  EXPECT_GT(model.svm().support_vectors(), 0u);
  EXPECT_GT(model.svm().validation_accuracy(), 0.8);

  const std::string path = (std::filesystem::temp_directory_path() /
                            ("svm_classifier_test." + std::to_string(getpid()) + ".pb"))
                               .string();
  SaveBasinModel(path, model);
  const pb::BasinModel back = LoadBasinModel(path, &model.system());
  std::filesystem::remove(path);
  auto classifier = MakeClassifier(back);
  auto* svm = dynamic_cast<SvmClassifier*>(classifier.get());
  ASSERT_NE(svm, nullptr);
  EXPECT_EQ(svm->support_vectors(), static_cast<int>(model.svm().support_vectors()));
  std::vector<double> obs(GridPoints(grid) * 3);
  for (uint64_t i = 0; i < GridPoints(grid); ++i)
    GridPoint(grid, i, std::span<double>(obs).subspan(3 * i, 3));
  std::vector<int> got(GridPoints(grid));
  classifier->Classify(obs, got);
  int correct = 0;
  for (size_t i = 0; i < got.size(); ++i) correct += got[i] == labels[i];
  EXPECT_GE(correct, 0.9 * static_cast<double>(got.size())) << correct << "/" << got.size();

  // A model without its SVM is refused.
  model.clear_svm();
  SaveBasinModel(path, model);
  EXPECT_THROW(LoadBasinModel(path, nullptr), InputError);
  std::filesystem::remove(path);
}

// SvmClassifier evaluates libsvm's decision function itself (classifying
// needs no libsvm): on a three-class model it must vote as svm_predict does.
TEST(SvmClassifier, ThreeClassesVoteAsLibsvmPredicts) {
  auto sys = MakeSystem("duffing");
  const GridSpec grid = MakeGrid(*sys, 10);
  std::vector<int8_t> labels(GridPoints(grid));
  const size_t axes = grid.sizes.size();
  std::vector<double> obs(axes);
  for (uint64_t i = 0; i < labels.size(); ++i) {
    GridPoint(grid, i, obs);
    // Three bands in x, bent by v, so the boundaries are curved.
    const double u = obs[0] + 0.2 * obs[1];
    labels[i] = static_cast<int8_t>(u < -3 ? 0 : (u < 3 ? 1 : 2));
  }
  SvmFitOptions options;
  options.train_points = 600;
  options.search_points = 300;
  options.validation_points = 200;
  options.c_values = {10};
  options.gamma_values = {3};
  const pb::SvmModel model = FitSvm(grid, labels, options);
  AttractorSet three;
  for (const char* name : {"A", "B", "C"}) {
    Attractor a;
    a.name = name;
    three.attractors.push_back(a);
  }
  const SvmClassifier ours(model, grid, three);

  char path[] = "/tmp/svm-test-XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(write(fd, model.libsvm_model().data(), model.libsvm_model().size()),
            static_cast<ssize_t>(model.libsvm_model().size()));
  close(fd);
  svm_model* theirs = svm_load_model(path);
  std::filesystem::remove(path);
  ASSERT_NE(theirs, nullptr);
  ASSERT_EQ(svm_get_nr_class(theirs), 3);
  EXPECT_EQ(ours.support_vectors(), svm_get_nr_sv(theirs));

  Rng rng(5);
  const int f = SvmFeatures(grid);
  std::vector<double> feat(f);
  std::vector<svm_node> nodes(f + 1);
  int seen[3] = {0, 0, 0};
  for (int n = 0; n < 2000; ++n) {
    for (size_t a = 0; a < axes; ++a)
      obs[a] = grid.domain[a].lo + rng.Uniform() * (grid.domain[a].hi - grid.domain[a].lo);
    SvmFeaturesOf(grid, obs.data(), feat.data());
    for (int j = 0; j < f; ++j) nodes[j] = {j + 1, feat[j]};
    nodes[f] = {-1, 0.0};
    const int expected = static_cast<int>(svm_predict(theirs, nodes.data()));
    ASSERT_EQ(ours.ClassifyOne(obs.data()), expected) << "sample " << n;
    ++seen[expected];
  }
  svm_free_and_destroy_model(&theirs);
  for (int c = 0; c < 3; ++c) EXPECT_GT(seen[c], 100) << "class " << c;
}

TEST(SvmClassifier, MalformedModelTextRefused) {
  auto sys = MakeSystem("duffing");
  const GridSpec grid = MakeGrid(*sys, 4);
  AttractorSet two;
  two.attractors.resize(2);
  pb::SvmModel model;
  for (const char* text :
       {"svm_type c_svc\nkernel_type linear\nnr_class 2\n", "svm_type c_svc\nkernel_type rbf\n",
        "svm_type c_svc\nkernel_type rbf\ngamma 1\nnr_class 2\ntotal_sv 2\nrho 0.1\nlabel 0 1\n"
        "nr_sv 1 1\nSV\n1 1:0.5\n",  // truncated: one of two vectors
        "svm_type c_svc\nkernel_type rbf\ngamma 1\nnr_class 2\ntotal_sv 1\nrho 0.1\nlabel 0 5\n"
        "nr_sv 1 0\nSV\n1 1:0.5\n"}) {  // label 5 of two attractors
    model.set_libsvm_model(text);
    EXPECT_THROW(SvmClassifier(model, grid, two), InputError) << text;
  }
}

}  // namespace
}  // namespace attractor
