#include "learner/trainer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/errors.h"
#include "common/policy/network_proto.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor::learner {
namespace {

class TrainerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    system_ = MakeSystem("duffing");
    set_ = new AttractorSet(DiscoverAttractors(system_));
  }
  static void TearDownTestSuite() { delete set_; }
  // Reward basins from the ground truth itself (slow but exact).
  std::shared_ptr<GroundTruthLabeler> Truth() {
    return std::make_shared<GroundTruthLabeler>(system_, *set_);
  }
  static SystemPtr system_;
  static AttractorSet* set_;
};
SystemPtr TrainerTest::system_;
AttractorSet* TrainerTest::set_ = nullptr;

TrainerConfig Short(const std::string& algo) {
  TrainerConfig c;
  c.algo = algo;
  c.bounds = {4.0, 2.0};
  c.episodes = 2;
  c.eval.rollouts = 6;
  c.cem.trajectories = 6;
  return c;
}

TEST_F(TrainerTest, SameSeedSameLearningCurveBitForBit) {
  for (const char* algo : {"ddpg", "cem"}) {
    auto run = [&](uint64_t seed) {
      TrainerConfig c = Short(algo);
      c.seed = seed;
      auto truth = Truth();
      GroundTruthLabeler verify(system_, *set_);
      return Train(system_, truth, verify, c, nullptr);
    };
    const auto a = run(3), b = run(3), other = run(4);
    ASSERT_EQ(a.curve.size(), 4u) << algo;
    bool differs = false;
    for (size_t i = 0; i < a.curve.size(); ++i) {
      const auto &x = a.curve[i], &y = b.curve[i];
      EXPECT_EQ(x.env_steps, y.env_steps) << algo;
      EXPECT_EQ(x.policy_version, y.policy_version) << algo;
      EXPECT_EQ(x.eval.mean_return, y.eval.mean_return) << algo;  // exact
      EXPECT_EQ(x.eval.verified_success, y.eval.verified_success) << algo;
      differs |= x.env_steps != other.curve[i].env_steps ||
                 x.eval.mean_return != other.curve[i].eval.mean_return;
    }
    EXPECT_TRUE(differs) << algo << ": another seed gave the same curve";
    ASSERT_EQ(a.stages.size(), 2u);
    EXPECT_EQ(a.stages[1].bound, 2.0);
  }
}

// A run checkpoints at the end of its stage; a run resumed from that file
// continues with the next stage, the restored policy and incarnation 1.
TEST_F(TrainerTest, ResumeContinuesFromTheCheckpoint) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("trainer_resume_" + std::to_string(::getpid()) + ".pb");
  std::filesystem::remove(path);
  for (const char* algo : {"ddpg", "cem"}) {
    TrainerConfig c = Short(algo);
    c.bounds = {4.0};
    c.episodes = 3;
    c.checkpoint_path = path.string();
    c.checkpoint_every = 2;
    auto truth = Truth();
    GroundTruthLabeler verify(system_, *set_);
    const auto first = Train(system_, truth, verify, c, nullptr);
    EXPECT_EQ(first.checkpoints, 2) << algo;  // after episode 2 and at the stage end (3)
    ASSERT_TRUE(std::filesystem::exists(path));

    TrainerConfig more = c;
    more.bounds = {4.0, 2.0};
    more.resume = true;
    const auto second = Train(system_, truth, verify, more, nullptr);
    EXPECT_EQ(second.start.stage, 0u) << algo;
    EXPECT_EQ(second.start.episode, 3u) << algo;
    EXPECT_EQ(second.start.env_steps, static_cast<uint64_t>(first.curve.back().env_steps));
    EXPECT_EQ(second.start.incarnation, 1u) << algo;
    ASSERT_EQ(second.curve.size(), 3u) << algo;  // stage F = 2 only
    EXPECT_EQ(second.curve.front().stage, 1) << algo;
    EXPECT_EQ(second.curve.front().global_episode, 4) << algo;
    EXPECT_GT(second.curve.front().env_steps, first.curve.back().env_steps) << algo;
    EXPECT_GE(second.curve.front().policy_version, first.curve.back().policy_version) << algo;
    // The resumed run warm-starts from the checkpointed policy: F = 2 starts
    // where F = 4 ended, not from a fresh network.
    ASSERT_EQ(second.stages.size(), 1u);
    EXPECT_NE(second.stages[0].policy.SerializeAsString(),
              first.stages[0].policy.SerializeAsString());

    // A checkpoint of the other algorithm is refused by name.
    TrainerConfig other = more;
    other.algo = std::string(algo) == "ddpg" ? "cem" : "ddpg";
    EXPECT_THROW(Train(system_, truth, verify, other, nullptr), InputError) << algo;
    std::filesystem::remove(path);
  }
  TrainerConfig none = Short("ddpg");
  none.resume = true;  // no checkpoint path
  auto truth = Truth();
  GroundTruthLabeler verify(system_, *set_);
  EXPECT_THROW(Train(system_, truth, verify, none, nullptr), InputError);
}

TEST_F(TrainerTest, RunDirectoryIsWrittenOnceAndNeverOverwritten) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("trainer_test_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  TrainerConfig c = Short("ddpg");
  c.bounds = {4.0};
  c.episodes = 1;
  auto truth = Truth();
  GroundTruthLabeler verify(system_, *set_);
  const auto r = Train(system_, truth, verify, c, nullptr);
  WriteRun(dir.string(), c, "duffing", r);
  std::ifstream csv(dir / "eval.csv");
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  EXPECT_EQ(header.rfind("stage,bound,episode", 0), 0u);
  EXPECT_FALSE(row.empty());
  std::ifstream js(dir / "summary.json");
  const std::string summary((std::istreambuf_iterator<char>(js)), {});
  for (const char* key : {"\"wall_seconds\"", "\"stages\"", "\"bound\"", "\"success\"",
                          "\"verified_success\"", "\"episodes\"", "\"env_steps\""})
    EXPECT_NE(summary.find(key), std::string::npos) << key;
  pb::NetworkParams saved;
  std::ifstream pf(dir / "policy-F4.pb", std::ios::binary);
  ASSERT_TRUE(saved.ParseFromIstream(&pf));
  Mlp loaded({3, 128, 128, 1}, Activation::kTanh);
  FromProto(saved, &loaded);
  ASSERT_EQ(saved.values_size(), loaded.num_params());
  EXPECT_EQ(saved.SerializeAsString(), r.stages[0].policy.SerializeAsString());
  EXPECT_THROW(WriteRun(dir.string(), c, "duffing", r), InputError);
  EXPECT_THROW(CreateRunDirectory(dir.string(), RunWriter::kInProcessLearner), InputError);
  std::filesystem::remove_all(dir);
}

// config.toml carries CEM's variant settings, and only for a variant: the
// paper's runs keep the config.toml they always had (--resume compares it).
TEST_F(TrainerTest, ConfigTomlCarriesTheCemVariantSettings) {
  TrainerConfig c = Short("cem");
  EXPECT_EQ(ConfigTomlText(RunConfigOf(c, "duffing")).find("[cem]"), std::string::npos);
  c.cem.target = "unclipped";
  const std::string toml = ConfigTomlText(RunConfigOf(c, "duffing"));
  EXPECT_NE(
      toml.find("[cem]\nelite_fraction = 0.8\narchive_episodes = 1\ntarget = \"unclipped\"\n"),
      std::string::npos)
      << toml;
  c.cem.target = "action";
  c.cem.archive_episodes = 10;
  EXPECT_NE(ConfigTomlText(RunConfigOf(c, "duffing")).find("archive_episodes = 10"),
            std::string::npos);
  c.algo = "ddpg";
  EXPECT_EQ(ConfigTomlText(RunConfigOf(c, "duffing")).find("[cem]"), std::string::npos);
}

TEST_F(TrainerTest, BadConfigsAreRefusedByName) {
  auto refused = [&](auto edit, const char* what) {
    TrainerConfig c;
    edit(c);
    try {
      Validate(c, *set_);
      ADD_FAILURE() << what << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  refused([](TrainerConfig& c) { c.bounds.clear(); }, "empty");
  refused([](TrainerConfig& c) { c.bounds = {4.0, 0.0}; }, "bound");
  refused([](TrainerConfig& c) { c.bounds = {-1.0}; }, "bound");
  refused([](TrainerConfig& c) { c.algo = "ppo"; }, "ppo");
  refused([](TrainerConfig& c) { c.to = "XX"; }, "XX");
  refused([](TrainerConfig& c) { c.to = "SA"; }, "same");
  refused([](TrainerConfig& c) { c.episodes = 0; }, "episodes");
}

}  // namespace
}  // namespace attractor::learner
