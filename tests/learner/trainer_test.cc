#include "learner/trainer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/errors.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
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

// checkpoint_time_share: a due checkpoint waits while the time since the last
// one is below (1 / share - 1) times its duration. With a share of 1e-6 that
// is a million times a save, so after the first every due one waits; the
// stage end still writes one. With 0, every checkpoint_every episodes.
TEST_F(TrainerTest, CheckpointTimeShareDefersDueCheckpoints) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("trainer_share_" + std::to_string(::getpid()) + ".pb");
  for (const double share : {0.0, 1e-6}) {
    std::filesystem::remove(path);
    TrainerConfig c = Short("ddpg");
    c.bounds = {4.0};
    c.episodes = 5;
    c.checkpoint_path = path.string();
    c.checkpoint_every = 1;
    c.checkpoint_time_share = share;
    auto truth = Truth();
    GroundTruthLabeler verify(system_, *set_);
    const auto r = Train(system_, truth, verify, c, nullptr);
    if (share == 0.0) {
      EXPECT_EQ(r.checkpoints, 5);
      EXPECT_EQ(r.checkpoints_deferred, 0);
    } else {
      EXPECT_EQ(r.checkpoints, 2);  // episode 1 and the stage end (5)
      EXPECT_EQ(r.checkpoints_deferred, 3);
    }
    // The file holds the stage end either way.
    EXPECT_EQ(LoadCheckpoint(path.string(), ToProto(*system_, system_->DefaultDomain()), "ddpg")
                  .episode(),
              5u)
        << share;
  }
  std::filesystem::remove(path);
  TrainerConfig bad = Short("ddpg");
  bad.checkpoint_time_share = 1.0;
  auto truth = Truth();
  GroundTruthLabeler verify(system_, *set_);
  EXPECT_THROW(Train(system_, truth, verify, bad, nullptr), InputError);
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
  // The default target is unclipped (README, CEM ablation); clipped is the variant now.
  c.cem.target = "clipped";
  const std::string toml = ConfigTomlText(RunConfigOf(c, "duffing"));
  EXPECT_NE(toml.find("[cem]\nelite_fraction = 0.8\narchive_episodes = 1\ntarget = \"clipped\"\n"),
            std::string::npos)
      << toml;
  c.cem.target = "unclipped";
  c.cem.archive_episodes = 10;
  EXPECT_NE(ConfigTomlText(RunConfigOf(c, "duffing")).find("archive_episodes = 10"),
            std::string::npos);
  c.algo = "ddpg";
  EXPECT_EQ(ConfigTomlText(RunConfigOf(c, "duffing")).find("[cem]"), std::string::npos);
}

// The ablation switches (learner/cem.h): each one alone makes the [cem]
// table, and only the keys that are not the default are written.
TEST_F(TrainerTest, ConfigTomlCarriesTheCemAblationSwitches) {
  const std::vector<std::pair<void (*)(CemOptions&), std::string>> switches = {
      {[](CemOptions& o) { o.elite = "trajectories"; }, "elite = \"trajectories\"\n"},
      {[](CemOptions& o) { o.rho = 12.5; }, "rho = 12.5\n"},
      {[](CemOptions& o) { o.adam = "restart"; }, "adam = \"restart\"\n"},
      {[](CemOptions& o) { o.no_success = "fit"; }, "no_success = \"fit\"\n"},
      {[](CemOptions& o) { o.start = "attractor"; }, "start = \"attractor\"\n"}};
  for (const auto& [edit, line] : switches) {
    TrainerConfig c = Short("cem");
    edit(c.cem);
    const std::string toml = ConfigTomlText(RunConfigOf(c, "duffing"));
    EXPECT_NE(
        toml.find("[cem]\nelite_fraction = 0.8\narchive_episodes = 1\ntarget = \"unclipped\"\n" +
                  line),
        std::string::npos)
        << toml;
    for (const auto& [other_edit, other] : switches)
      if (other != line) {
        EXPECT_EQ(toml.find(other), std::string::npos) << toml;
      }
  }
  TrainerConfig e = Short("cem");
  e.eval_start = "attractor";
  const std::string toml = ConfigTomlText(RunConfigOf(e, "duffing"));
  EXPECT_NE(toml.find("\neval_start = \"attractor\"\n"), std::string::npos) << toml;
  EXPECT_EQ(toml.find("[cem]"), std::string::npos) << toml;
  // The clipped target's config.toml has the earlier variants' form.
  TrainerConfig c = Short("cem");
  c.cem.target = "clipped";
  EXPECT_NE(ConfigTomlText(RunConfigOf(c, "duffing")).find("target = \"clipped\"\n[system]"),
            std::string::npos);
}

// The start "attractor" state: SA's stroboscopic point with phi = 0.
TEST_F(TrainerTest, AttractorStartIsTheAttractorsPointAtPhaseZero) {
  const int sa = set_->Find("SA");
  const std::vector<double> s0 = AttractorStart(*system_, *set_, sa);
  ASSERT_EQ(s0.size(), 3u);
  EXPECT_EQ(s0[0], set_->attractors[sa].points[0][0]);
  EXPECT_EQ(s0[1], set_->attractors[sa].points[0][1]);
  EXPECT_EQ(s0[2], 0.0);
  EXPECT_THROW(AttractorStart(*system_, *set_, 7), InputError);
}

// The switches reach the run: restarting Adam leaves the first stage as it
// was (its optimizer is fresh anyway) and changes the second; starting from
// the attractor changes the first stage's training episodes. Every switch
// trains to the end.
TEST_F(TrainerTest, CemAblationSwitchesReachTheRun) {
  const auto truth = Truth();
  GroundTruthLabeler labeler(system_, *set_);
  const auto run = [&](void (*edit)(CemOptions&)) {
    TrainerConfig c = Short("cem");
    if (edit) edit(c.cem);
    const TrainResult r = Train(system_, truth, labeler, c, nullptr);
    EXPECT_EQ(r.stages.size(), 2u);
    std::vector<std::string> policies;
    for (const auto& s : r.stages) policies.push_back(s.policy.SerializeAsString());
    return policies;
  };
  const auto today = run(nullptr);
  const auto restart = run([](CemOptions& o) { o.adam = "restart"; });
  EXPECT_EQ(restart[0], today[0]);
  EXPECT_NE(restart[1], today[1]);
  EXPECT_NE(run([](CemOptions& o) { o.start = "attractor"; })[0], today[0]);
  {
    // Evaluation from the attractor: the same training, other evaluation states.
    TrainerConfig c = Short("cem");
    c.eval_start = "attractor";
    const TrainResult r = Train(system_, truth, labeler, c, nullptr);
    ASSERT_EQ(r.stages.size(), 2u);
    EXPECT_EQ(r.stages[0].policy.SerializeAsString(), today[0]);
  }
  run([](CemOptions& o) { o.elite = "trajectories"; });
  run([](CemOptions& o) { o.no_success = "fit"; });
}

}  // namespace
}  // namespace attractor::learner
