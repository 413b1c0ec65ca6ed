#include "evaluator/svm_classifier.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/systems.h"
#include "evaluator/basin_model.h"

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

}  // namespace
}  // namespace attractor
