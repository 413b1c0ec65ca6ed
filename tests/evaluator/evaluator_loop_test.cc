// The evaluator process's loop on fakes (tests/fakes/fake_channels.h): which
// snapshot it evaluates when it falls behind, --every-episode, the rewind
// after a resumed learner, the idle timeout, and the files it writes. Real
// Duffing evaluations (2 rollouts), a fake reward classifier, no DDS.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <memory>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/policy/mlp.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
#include "common/systems.h"
#include "evaluator/eval_process.h"
#include "fakes/fake_channels.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

namespace fs = std::filesystem;
using testing::FakeClock;
using testing::FakeInbox;
using testing::FakeOutbox;

class EvaluatorLoop : public ::testing::Test {
 protected:
  EvaluatorLoop() : system_(MakeSystem("duffing")), snapshots_(&clock_) {
    const AttractorSet set = DiscoverAttractors(system_);
    basins_.system = system_;
    basins_.classifier = std::make_shared<testing::FunctionClassifier>(
        set, [](std::span<const double> o) { return o[0] < 1.5 ? 0 : 1; }, 3);
    basins_.truth = std::make_unique<GroundTruthLabeler>(system_, set);
    dir_ = fs::path(::testing::TempDir()) /
           ("evaluator_loop-" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    options_.run_dir = dir_.string();
    options_.participant.run_id = "test";
    options_.eval.rollouts = 2;
    options_.idle_timeout = 5.0;
    options_.report = false;
    net_.Init(1);
  }

  // The learner's snapshot at the end of an episode.
  pb::PolicySnapshot Snapshot(uint32_t stage, uint32_t episode, uint32_t incarnation = 0) const {
    pb::PolicySnapshot s;
    s.set_algorithm("ddpg");
    *s.mutable_system() = ToProto(*system_, system_->DefaultDomain());
    EpisodeConfig ep;
    ep.bound = stage == 0 ? 4.0 : 2.0;
    *s.mutable_episode() = ToProto(ep, basins_.classifier->attractors());
    *s.mutable_actor() = ToProto(net_);
    s.set_stage(stage);
    s.set_stage_episode(episode);
    s.set_global_episode(stage * 10 + episode);
    s.set_env_steps(100 * s.global_episode());
    s.set_incarnation(incarnation);
    s.set_version((uint64_t{incarnation} << 40) + s.global_episode());
    s.set_seed(1);
    s.set_stages(2);
    s.set_episodes_per_stage(10);
    return s;
  }
  static pb::PolicySnapshot Final(pb::PolicySnapshot s) {
    s.set_final(true);
    return s;
  }

  EvaluatorResult Run() {
    return RunEvaluatorLoop(system_, basins_, options_, snapshots_, reports_, clock_, nullptr);
  }
  std::vector<uint64_t> ReportedVersions() const {
    std::vector<uint64_t> v;
    for (const auto& r : reports_.sent) v.push_back(r.policy_version());
    return v;
  }
  nlohmann::json ReadJson(const char* name) const {
    return nlohmann::json::parse(ReadWholeFile((dir_ / name).string()));
  }

  SystemPtr system_;
  RewardBasins basins_;
  Mlp net_{{3, 8, 1}, Activation::kTanh};
  EvaluatorOptions options_;
  fs::path dir_;
  FakeClock clock_;
  FakeInbox<pb::PolicySnapshot> snapshots_;
  FakeOutbox<pb::EvalReport> reports_;
};

// Behind by a whole run: only each stage's last policy is evaluated, the
// others are recorded as skipped; the final snapshot repeats the last one
// and is not evaluated twice.
TEST_F(EvaluatorLoop, BehindEvaluatesEachStagesLastPolicy) {
  for (uint32_t e = 1; e <= 5; ++e) snapshots_.Push(Snapshot(0, e));
  for (uint32_t e = 1; e <= 2; ++e) snapshots_.Push(Snapshot(1, e));
  snapshots_.Push(Final(Snapshot(1, 2)));
  const EvaluatorResult r = Run();
  EXPECT_TRUE(r.finished);
  EXPECT_EQ(r.received, 8);
  EXPECT_EQ(r.evaluated, 2);
  EXPECT_EQ(ReportedVersions(), (std::vector<uint64_t>{5, 12}));
  EXPECT_EQ(r.skipped_versions, (std::vector<uint64_t>{1, 2, 3, 4, 11}));
  ASSERT_EQ(r.result.stages.size(), 2u);
  EXPECT_EQ(r.result.stages[0].episodes, 5);
  EXPECT_EQ(r.result.stages[1].env_steps, 1200 - 500);
  // The files say the same.
  EXPECT_EQ(ReadCurve((dir_ / "eval.csv").string()).size(), 2u);
  const auto ev = ReadJson("evaluator.json");
  EXPECT_EQ(ev["skipped"], 5);
  EXPECT_EQ(ev["evaluated"], 2);
  EXPECT_EQ(ev["finished"], true);
  const auto summary = ReadJson("summary.json");
  EXPECT_EQ(summary["stages"].size(), 2u);
  EXPECT_EQ(summary["stages"][1]["bound"], 2.0);
  EXPECT_TRUE(fs::exists(dir_ / PolicyFileName(4.0)));
}

// --every-episode: nothing is skipped, however far behind.
TEST_F(EvaluatorLoop, EveryEpisodeEvaluatesAll) {
  options_.every_episode = true;
  for (uint32_t e = 1; e <= 4; ++e) snapshots_.Push(Snapshot(0, e));
  snapshots_.Push(Final(Snapshot(0, 4)));
  const EvaluatorResult r = Run();
  EXPECT_EQ(r.evaluated, 4);
  EXPECT_TRUE(r.skipped_versions.empty());
  EXPECT_EQ(ReportedVersions(), (std::vector<uint64_t>{1, 2, 3, 4}));
}

// A learner resumed from its episode-2 checkpoint (incarnation 1) redoes
// episodes 3 and 4: their first evaluations move to eval-rewound.csv and the
// curve continues from the checkpoint.
TEST_F(EvaluatorLoop, ResumedLearnerRewindsTheCurve) {
  std::deque<pb::PolicySnapshot> script;
  for (uint32_t e = 1; e <= 4; ++e) script.push_back(Snapshot(0, e));
  for (uint32_t e = 3; e <= 5; ++e) script.push_back(Snapshot(0, e, /*incarnation=*/1));
  script.push_back(Final(Snapshot(0, 5, 1)));
  snapshots_.on_empty = [&] {  // one at a time: each is evaluated
    if (script.empty()) return;
    snapshots_.Push(script.front());
    script.pop_front();
  };
  const EvaluatorResult r = Run();
  EXPECT_EQ(r.rewinds, 1);
  EXPECT_EQ(r.rewound_rows, 2);
  EXPECT_EQ(r.evaluated, 7);
  const auto rows = ReadCurve((dir_ / "eval.csv").string());
  ASSERT_EQ(rows.size(), 5u);
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].global_episode, int(i) + 1);
  const auto rewound = ReadCurve((dir_ / "eval-rewound.csv").string());
  ASSERT_EQ(rewound.size(), 2u);
  EXPECT_EQ(rewound[0].global_episode, 3);
  EXPECT_EQ(rewound[1].global_episode, 4);
}

// A stopped evaluator (every episode) that rejoins with --resume: the
// learner's history sends episodes 1..5 again; 1 and 2 were evaluated and are
// not repeated, 3 and 4 (received before the stop, pending-policies.pb) and 5
// are: eval.csv holds 1..5 once each, in order.
TEST_F(EvaluatorLoop, ResumedEvaluatorContinuesWithoutRepeats) {
  options_.every_episode = true;
  std::atomic<bool> stop{false};
  snapshots_.Push(Snapshot(0, 1));
  snapshots_.Push(Snapshot(0, 2));
  // 1 and 2 evaluated, then 3 and 4 arrive together with the stop.
  snapshots_.on_empty = [&] {
    if (stop) return;
    snapshots_.Push(Snapshot(0, 3));
    snapshots_.Push(Snapshot(0, 4));
    stop = true;
  };
  snapshots_.peers = 0;  // no learner to wait for at the stop
  RunEvaluatorLoop(system_, basins_, options_, snapshots_, reports_, clock_, nullptr, &stop);
  snapshots_.on_empty = nullptr;
  ASSERT_EQ(ReadCurve((dir_ / "eval.csv").string()).size(), 2u);
  ASSERT_TRUE(fs::exists(dir_ / "pending-policies.pb"));
  EXPECT_EQ(ReadPendingPolicies((dir_ / "pending-policies.pb").string()).size(), 2u);

  options_.resume = true;
  snapshots_.peers = 1;
  for (uint32_t e = 1; e <= 5; ++e) snapshots_.Push(Snapshot(0, e));
  snapshots_.Push(Final(Snapshot(0, 5)));
  const EvaluatorResult r = Run();
  EXPECT_TRUE(r.finished);
  const auto rows = ReadCurve((dir_ / "eval.csv").string());
  ASSERT_EQ(rows.size(), 5u);
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].global_episode, int(i) + 1);
  // Episodes 3..5 evaluated now (reports), 1..4 received again (dropped).
  ASSERT_GE(ReportedVersions().size(), 3u);
  EXPECT_EQ(ReportedVersions().back(), 5u);
  const auto ev = ReadJson("evaluator.json");
  EXPECT_EQ(ev["resumes"], 1);
  EXPECT_EQ(ev["already_evaluated"], 4);
  EXPECT_EQ(ev["evaluated"], 5);
  EXPECT_EQ(ev["missed_episodes"], 0);
  EXPECT_FALSE(fs::exists(dir_ / "pending-policies.pb"));  // nothing pending at the end
  EXPECT_EQ(ReadJson("summary.json")["status"], "completed");
}

// The whole run restarted: the evaluator had evaluated episode 2 and
// received 3..4; the learner resumed from its episode-4 checkpoint
// (incarnation 1). The pending old-incarnation episodes come first (they are
// before the checkpoint, not dead), then 5, 6: no gap, no repeat.
TEST_F(EvaluatorLoop, ResumedRunFillsTheEpisodesBeforeTheCheckpoint) {
  options_.every_episode = true;
  std::atomic<bool> stop{false};
  snapshots_.Push(Snapshot(0, 1));
  snapshots_.Push(Snapshot(0, 2));
  snapshots_.on_empty = [&] { stop = true; };
  snapshots_.peers = 0;
  // Stopped while 3 and 4 are still pending: pushed after the first evaluation.
  RunEvaluatorLoop(system_, basins_, options_, snapshots_, reports_, clock_, nullptr, &stop);
  ASSERT_EQ(ReadCurve((dir_ / "eval.csv").string()).size(), 2u);
  {  // what a stop left pending
    WritePendingPolicies((dir_ / "pending-policies.pb").string(),
                         {Snapshot(0, 3), Snapshot(0, 4), Final(Snapshot(0, 4))});
  }
  options_.resume = true;
  snapshots_.on_empty = nullptr;
  snapshots_.peers = 1;
  for (uint32_t e = 5; e <= 6; ++e) snapshots_.Push(Snapshot(0, e, /*incarnation=*/1));
  snapshots_.Push(Final(Snapshot(0, 6, 1)));
  const EvaluatorResult r = Run();
  EXPECT_TRUE(r.finished);
  EXPECT_EQ(r.rewinds, 0);
  const auto rows = ReadCurve((dir_ / "eval.csv").string());
  ASSERT_EQ(rows.size(), 6u);
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].global_episode, int(i) + 1);
  EXPECT_EQ(rows[3].policy_version, 4u);
  EXPECT_EQ(rows[4].policy_version, (uint64_t{1} << 40) + 5);
}

// --resume refuses, one line, and changes no file: no eval.csv, a completed
// run, a cut last line, another run's evaluator.json.
TEST_F(EvaluatorLoop, ResumeRefusesBadRunDirectories) {
  options_.resume = true;
  auto refused = [&](const std::string& expected) {
    std::map<std::string, std::string> before;
    if (fs::exists(dir_))
      for (const auto& f : fs::directory_iterator(dir_))
        before[f.path().filename().string()] = ReadWholeFile(f.path().string());
    try {
      Run();
      ADD_FAILURE() << "no error, expected " << expected;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    }
    std::map<std::string, std::string> after;
    if (fs::exists(dir_))
      for (const auto& f : fs::directory_iterator(dir_))
        after[f.path().filename().string()] = ReadWholeFile(f.path().string());
    EXPECT_EQ(before, after);
  };
  fs::create_directories(dir_);
  refused("has no eval.csv");
  const std::string header = EvalCsvHeader();
  WriteFileAtomically((dir_ / "eval.csv").string(),
                      header + "0,4,1,1,100,1,1,1,1,0,1,1,0.5,0,0\n0,4,2,2,200,2,1,1,1,0,1,1,0.6,0");
  refused("line 3: truncated");
  WriteFileAtomically((dir_ / "eval.csv").string(),
                      header + "0,4,2,2,200,2,1,1,1,0,1,1,0.6,0,0\n0,4,1,1,100,1,1,1,1,0,1,1,0.5,0,0\n");
  refused("line 3: episode out of order");
  WriteFileAtomically((dir_ / "eval.csv").string(), header + "0,4,1,1,100,1,1,1,1,0,1,1,0.5,0,0\n");
  EvaluatorCounts other;
  other.run_id = "another-run";
  WriteFileAtomically((dir_ / "evaluator.json").string(), EvaluatorJson(other));
  refused("is of run 'another-run'");
  other.run_id = "test";
  other.eval_rollouts = 7;
  WriteFileAtomically((dir_ / "evaluator.json").string(), EvaluatorJson(other));
  refused("evaluated with 7 rollouts");
  fs::remove(dir_ / "evaluator.json");
  RunConfig cem;
  cem.algo = "cem";
  cem.bounds = {2.0};
  WriteFileAtomically((dir_ / "config.toml").string(), ConfigTomlText(cem));
  refused("is not of config.toml's run");
  fs::remove(dir_ / "config.toml");
  RunResult done;
  done.status = RunResult::kCompleted;
  WriteFileAtomically((dir_ / "summary.json").string(), SummaryJson(RunConfig{}, done));
  refused("holds a completed run");
}

// A resumed evaluator whose learner is of another run (algo): one line, and
// nothing written, not even the received policy.
TEST_F(EvaluatorLoop, ResumedEvaluatorRefusesALearnerOfAnotherAlgo) {
  snapshots_.Push(Snapshot(0, 1));
  snapshots_.Push(Final(Snapshot(0, 1)));
  Run();  // a finished ddpg run ...
  fs::remove(dir_ / "summary.json");  // ... as if stopped before its summary
  std::map<std::string, std::string> before;
  for (const auto& f : fs::directory_iterator(dir_))
    before[f.path().filename().string()] = ReadWholeFile(f.path().string());
  options_.resume = true;
  pb::PolicySnapshot cem = Snapshot(0, 2);
  cem.set_algorithm("cem");
  snapshots_.Push(cem);
  try {
    Run();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the learner's run (algo cem) is not the one in"),
              std::string::npos)
        << e.what();
  }
  std::map<std::string, std::string> after;
  for (const auto& f : fs::directory_iterator(dir_))
    after[f.path().filename().string()] = ReadWholeFile(f.path().string());
  EXPECT_EQ(before, after);
}

// No learner: after idle_timeout (fake time) it fails, naming the cause, and
// still leaves its files.
TEST_F(EvaluatorLoop, NoLearnerTimesOut) {
  try {
    Run();
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no policy from the learner for 5 s"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(fs::exists(dir_ / "eval.csv"));
  EXPECT_EQ(ReadJson("evaluator.json")["finished"], false);
  EXPECT_GE(snapshots_.waits, 50);
}

// A directory that holds evaluations is refused before anything is read.
TEST_F(EvaluatorLoop, RefusesADirectoryWithEvaluations) {
  fs::create_directories(dir_);
  WriteFileAtomically((dir_ / "eval.csv").string(), "old");
  snapshots_.Push(Snapshot(0, 1));
  EXPECT_THROW(Run(), InputError);
  EXPECT_EQ(ReadWholeFile((dir_ / "eval.csv").string()), "old");
  EXPECT_EQ(snapshots_.Queued(), 1u);
}

}  // namespace
}  // namespace attractor
