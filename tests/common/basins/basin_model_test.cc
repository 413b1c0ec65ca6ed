#include "common/basins/basin_model.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/systems.h"
#include "testing/error_of.h"

namespace attractor {
namespace {

using testing::ErrorOf;

class ModelFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("basin_model_test." + std::to_string(getpid()) + "." +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "m.pb").string();
    sys_ = MakeSystem("duffing");
    const AttractorSet set = DiscoverAttractors(sys_);
    const GridSpec grid = MakeGrid(*sys_, 6);
    *model_.mutable_system() = ToProto(*sys_, sys_->DefaultDomain());
    *model_.mutable_grid() = ToProto(grid);
    *model_.mutable_labeler() = ToProto(LabelerOptions{}, DiscoveryOptions{});
    for (auto& a : ToProto(set)) *model_.add_attractors() = a;
    model_.set_classifier_kind("fast");
    std::string labels(GridPoints(grid), '\0');
    for (size_t i = 0; i < labels.size(); ++i) labels[i] = static_cast<char>(i % 3 == 0);
    model_.set_labels(labels);
    model_.set_accuracy_random(0.99);
    model_.set_samples_random(100);
    model_.set_latency_ns(42);
    expected_ = model_.system();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path dir_;
  std::string path_;
  SystemPtr sys_;
  pb::BasinModel model_;
  pb::SystemSpec expected_;
};

TEST_F(ModelFile, RoundTrips) {
  SaveBasinModel(path_, model_);
  const pb::BasinModel back = LoadBasinModel(path_, &expected_);
  EXPECT_EQ(back.labels(), model_.labels());
  EXPECT_EQ(back.classifier_kind(), "fast");
  EXPECT_EQ(back.accuracy_random(), 0.99);
  EXPECT_EQ(back.schema_version(), kBasinModelSchema);
  EXPECT_EQ(back.content_hash().size(), 8u);
  ASSERT_EQ(back.attractors_size(), 2);
  EXPECT_EQ(back.attractors(0).name(), "SA");
  const AttractorSet set = AttractorsFromProto(back.attractors(), 2);
  EXPECT_EQ(set.attractors[1].name, "LA");
  EXPECT_EQ(set.attractors[1].points.size(), 1u);
  // Nothing but the model is left in the directory.
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 1);
  auto classifier = MakeClassifier(back);
  EXPECT_EQ(classifier->attractors().attractors.size(), 2u);
}

TEST_F(ModelFile, RefusesOtherParameters) {
  SaveBasinModel(path_, model_);
  pb::SystemSpec other = ToProto(*MakeSystem("duffing", {{"gamma", 0.5}}), sys_->DefaultDomain());
  const std::string e = ErrorOf([&] { LoadBasinModel(path_, &other); });
  EXPECT_NE(e.find("gamma"), std::string::npos) << e;
}

TEST_F(ModelFile, RefusesTruncated) {
  SaveBasinModel(path_, model_);
  const std::string bytes = ReadWholeFile(path_);
  for (size_t keep : {bytes.size() - 1, bytes.size() / 2, size_t{3}, size_t{0}}) {
    WriteFileAtomically(path_, bytes.substr(0, keep));
    const std::string e = ErrorOf([&] { LoadBasinModel(path_, &expected_); });
    EXPECT_NE(e.find("truncated or corrupted"), std::string::npos) << keep << ": " << e;
  }
}

TEST_F(ModelFile, RefusesEveryFlippedByte) {
  SaveBasinModel(path_, model_);
  const std::string bytes = ReadWholeFile(path_);
  for (size_t i = 0; i < bytes.size(); i += 7) {
    std::string bad = bytes;
    bad[i] ^= 0x10;
    WriteFileAtomically(path_, bad);
    EXPECT_NE(ErrorOf([&] { LoadBasinModel(path_, &expected_); }), "") << "byte " << i;
  }
}

TEST_F(ModelFile, RefusesOtherSchemaVersion) {
  SaveBasinModel(path_, model_);
  pb::BasinModel m = LoadBasinModel(path_, nullptr);
  m.set_schema_version(kBasinModelSchema + 1);
  m.clear_content_hash();
  // Rehash by hand, as SaveBasinModel would set the current version.
  m.set_content_hash(Fnv1a64Bytes(m.SerializeAsString()));
  WriteFileAtomically(path_, m.SerializeAsString());
  const std::string e = ErrorOf([&] { LoadBasinModel(path_, &expected_); });
  EXPECT_NE(e.find("schema version 2"), std::string::npos) << e;
}

TEST_F(ModelFile, RefusesInconsistentLabels) {
  model_.set_labels("xyz");
  SaveBasinModel(path_, model_);
  const std::string e = ErrorOf([&] { LoadBasinModel(path_, &expected_); });
  EXPECT_NE(e.find("labels"), std::string::npos) << e;
}

TEST_F(ModelFile, RefusesMissingFile) {
  const std::string e = ErrorOf([&] { LoadBasinModel(path_ + ".none", &expected_); });
  EXPECT_NE(e.find("cannot read"), std::string::npos) << e;
}

TEST_F(ModelFile, UnknownClassifierKindNamesTheKnownOnes) {
  const std::string e = ErrorOf([] { ParseClassifierKind("svm2"); });
  EXPECT_NE(e.find("fast, truth"), std::string::npos) << e;
}

TEST_F(ModelFile, PartialRoundTripAndMismatch) {
  pb::PartialGrid p;
  *p.mutable_system() = model_.system();
  *p.mutable_grid() = model_.grid();
  *p.mutable_labeler() = model_.labeler();
  p.set_chunk(64);
  p.set_labels(std::string(216, static_cast<char>(-2)));
  const std::string partial = (dir_ / "m.pb.partial").string();
  SavePartialGrid(partial, p);
  EXPECT_EQ(LoadPartialGrid(partial, p).labels(), p.labels());

  pb::PartialGrid other = p;
  *other.mutable_system() =
      ToProto(*MakeSystem("duffing", {{"delta", 0.2}}), sys_->DefaultDomain());
  std::string e = ErrorOf([&] { LoadPartialGrid(partial, other); });
  EXPECT_NE(e.find("delta"), std::string::npos) << e;
  other = p;
  other.mutable_grid()->set_sizes(0, 7);
  e = ErrorOf([&] { LoadPartialGrid(partial, other); });
  EXPECT_NE(e.find("another grid"), std::string::npos) << e;
  other = p;
  other.set_chunk(128);
  e = ErrorOf([&] { LoadPartialGrid(partial, other); });
  EXPECT_NE(e.find("chunk"), std::string::npos) << e;
  other = p;
  other.mutable_labeler()->set_rtol(1e-9);
  e = ErrorOf([&] { LoadPartialGrid(partial, other); });
  EXPECT_NE(e.find("labeler"), std::string::npos) << e;
}

TEST(AtomicFile, Fnv1a64KnownValues) {
  EXPECT_EQ(Fnv1a64(""), 14695981039346656037ULL);
  EXPECT_EQ(Fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(Fnv1a64("foobar"), 0x85944171f73967e8ULL);
}

TEST(AtomicFile, UnwritableDirectoryIsAnInputError) {
  EXPECT_THROW(WriteFileAtomically("/nonexistent-dir/x.pb", "x"), InputError);
  EXPECT_THROW(CheckWritableDirectory("/nonexistent-dir/x.pb"), InputError);
}

}  // namespace
}  // namespace attractor
