#include "common/run/run_dir.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/policy/network_proto.h"
#include "common/systems.h"
#include "testing/error_of.h"

namespace attractor {
namespace {

namespace fs = std::filesystem;

// A fresh directory under the test's temporary directory.
std::string TempDir(const std::string& name) {
  const fs::path p = fs::path(::testing::TempDir()) / ("run_dir_test-" + name);
  fs::remove_all(p);
  return p.string();
}

RunResult OneStage(double success) {
  RunResult r;
  StageSummary s;
  s.bound = 4;
  s.episodes = 3;
  s.success = success;
  s.verified_success = 0.1 + 0.2;  // not exactly 0.3: must round-trip
  s.final_eval.mean_return = -std::numeric_limits<double>::infinity();
  r.stages.push_back(s);
  r.wall_seconds = 1.0 / 3.0;
  return r;
}

TEST(RunDir, SummaryJsonIsValidWhateverTheValues) {
  RunConfig c;
  c.algo = "cem";
  c.from = "S\"A\\\n";  // a name that needs escaping
  const std::string text = SummaryJson(c, OneStage(std::numeric_limits<double>::quiet_NaN()));
  const auto js = nlohmann::json::parse(text);  // throws if invalid
  EXPECT_EQ(js["from"], "S\"A\\\n");
  EXPECT_TRUE(js["stages"][0]["success"].is_null());
  EXPECT_TRUE(js["stages"][0]["mean_return"].is_null());
  EXPECT_EQ(js["stages"][0]["verified_success"].get<double>(), 0.1 + 0.2);
  EXPECT_EQ(js["wall_seconds"].get<double>(), 1.0 / 3.0);
  EXPECT_EQ(js["stages"][0]["episodes_to_90"], -1);
}

TEST(RunDir, DdsAndEvaluatorJsonParse) {
  DdsRunStats s;
  s.used = 7;
  s.used_env_steps = 0;  // updates per env step 0, not NaN
  s.mean_staleness = std::numeric_limits<double>::quiet_NaN();
  s.used_per_actor = {{0, 3}, {12, 4}};
  const auto dds = nlohmann::json::parse(DdsJson(s));
  EXPECT_EQ(dds["used"], 7);
  EXPECT_TRUE(dds["mean_staleness"].is_null());
  EXPECT_EQ(dds["used_per_actor"]["12"], 4);
  EXPECT_TRUE(dds["foreign_writers"].is_object());  // {} when there is none
  EXPECT_TRUE(dds["foreign_writers"].empty());
  EXPECT_EQ(dds["lost"], 0);
  EXPECT_EQ(dds["queued"], 0);
  EXPECT_FALSE(dds.contains("writers"));  // none taken
  s.queued = 2;
  s.writers.push_back({"01.0f", "attractor-actor-12", 12, 4, 3, 9});
  const auto w = nlohmann::json::parse(DdsJson(s));
  EXPECT_EQ(w["queued"], 2);
  EXPECT_EQ(w["writers"][0]["sender_id"], 12);
  EXPECT_EQ(w["writers"][0]["received"], 4);
  EXPECT_EQ(w["writers"][0]["first_sequence"], 3);
  EXPECT_EQ(w["writers"][0]["last_sequence"], 9);
  EvaluatorCounts e;
  e.skipped_versions = {5, 1ull << 41};
  e.finished = true;
  const auto ev = nlohmann::json::parse(EvaluatorJson(e));
  EXPECT_EQ(ev["skipped"], 2);
  EXPECT_EQ(ev["skipped_versions"][1].get<uint64_t>(), 1ull << 41);
  EXPECT_EQ(ev["finished"], true);
}

TEST(RunDir, DdsEvaluatorAndSummaryJsonReadBack) {
  const std::string dir = TempDir("read_back");
  fs::create_directories(dir);
  DdsRunStats s;
  s.used = 7;
  s.stale = 2;
  s.stale_other_stage = 1;
  s.used_env_steps = 40;
  s.updates = 30;
  s.mean_staleness = 1.5;
  s.used_per_actor = {{0, 3}, {12, 4}};
  s.running = true;
  s.rejected = 2;
  s.last_rejection = "from 'rogue': wrong schema version 9 of attractor/Trajectory (ours 1)";
  s.rejected_by_reason = {{"wrong schema version", 1}, {"rejected by validator", 1}};
  s.max_actors = 2;
  s.max_foreign_writers = 1;
  s.foreign_writers = {{"third-party-client", 5}, {"silent-monitor", 0}};
  s.lost = 3;
  WriteFileAtomically(RunFile(dir, "dds.json"), DdsJson(s));
  const DdsRunStats d = ReadDdsJson(RunFile(dir, "dds.json"));
  EXPECT_EQ(d.max_actors, 2);
  EXPECT_EQ(d.max_foreign_writers, 1);
  EXPECT_EQ(d.foreign_writers, s.foreign_writers);
  EXPECT_EQ(d.lost, 3);
  EXPECT_EQ(d.rejected_by_reason, s.rejected_by_reason);
  EXPECT_EQ(d.used, 7);
  EXPECT_EQ(d.stale, 2);
  EXPECT_EQ(d.stale_other_stage, 1);
  EXPECT_EQ(d.used_per_actor, s.used_per_actor);
  EXPECT_DOUBLE_EQ(d.UpdatesPerEnvStep(), 0.75);
  EXPECT_TRUE(d.running);
  EXPECT_EQ(d.last_rejection, s.last_rejection);
  s.running = false;  // the end-of-run file has no "running"
  WriteFileAtomically(RunFile(dir, "dds.json"), DdsJson(s));
  EXPECT_EQ(nlohmann::json::parse(ReadWholeFile(RunFile(dir, "dds.json"))).count("running"), 0u);
  EXPECT_FALSE(ReadDdsJson(RunFile(dir, "dds.json")).running);

  EvaluatorCounts e;
  e.evaluated = 5;
  e.skipped_versions = {5, 1ull << 41};
  WriteFileAtomically(RunFile(dir, "evaluator.json"), EvaluatorJson(e));
  const EvaluatorCounts ev = ReadEvaluatorJson(RunFile(dir, "evaluator.json"));
  EXPECT_EQ(ev.evaluated, 5);
  EXPECT_EQ(ev.skipped_versions, e.skipped_versions);
  EXPECT_FALSE(ev.finished);

  RunConfig c;
  c.algo = "cem";
  WriteFileAtomically(RunFile(dir, "summary.json"), SummaryJson(c, OneStage(0.25)));
  const RunSummary sum = ReadSummary(RunFile(dir, "summary.json"));
  EXPECT_EQ(sum.algo, "cem");
  ASSERT_EQ(sum.stages.size(), 1u);
  EXPECT_EQ(sum.stages[0].success, 0.25);
  EXPECT_EQ(sum.stages[0].verified_success, 0.1 + 0.2);
  EXPECT_TRUE(std::isnan(sum.stages[0].mean_return));  // written as null
  EXPECT_EQ(sum.stages[0].episodes_to_90, -1);
  EXPECT_TRUE(sum.status.empty());
}

TEST(RunDir, JsonReadersNameTheFileAndKey) {
  const std::string dir = TempDir("read_bad");
  fs::create_directories(dir);
  WriteFileAtomically(RunFile(dir, "dds.json"), "{\"used\": 1}\n");
  EXPECT_NE(testing::ErrorOf([&] {
              ReadDdsJson(RunFile(dir, "dds.json"));
            }).find("trajectories is missing"),
            std::string::npos);
  WriteFileAtomically(RunFile(dir, "summary.json"), "{\"algo\": 3");
  EXPECT_NE(
      testing::ErrorOf([&] { ReadSummary(RunFile(dir, "summary.json")); }).find("does not parse"),
      std::string::npos);
  EXPECT_NE(
      testing::ErrorOf([&] { ReadEvaluatorJson(RunFile(dir, "none.json")); }).find("cannot read"),
      std::string::npos);
}

TEST(RunDir, ConfigTomlReadsBack) {
  RunConfig c;
  c.algo = "cem";
  c.from = "LA";
  c.to = "SA";
  c.seed = 7;
  c.episodes = 12;
  c.bounds = {4, 0.5};
  c.reward = "boundary-truth";
  c.variant = "x\"y";
  c.cem = RunConfig::Cem{0.2, 3, "unclipped"};
  c.t2 = 40;
  c.success_reward = 2500;
  const std::string dir = TempDir("toml");
  fs::create_directories(dir);
  WriteFileAtomically(RunFile(dir, "config.toml"), ConfigTomlText(c));
  const RunConfig r = ReadRunConfig(RunFile(dir, "config.toml"));
  EXPECT_EQ(r.algo, "cem");
  EXPECT_EQ(r.from, "LA");
  EXPECT_EQ(r.to, "SA");
  EXPECT_EQ(r.seed, 7u);
  EXPECT_EQ(r.episodes, 12);
  EXPECT_EQ(r.bounds, (std::vector<double>{4, 0.5}));
  EXPECT_EQ(r.reward, "boundary-truth");
  EXPECT_EQ(r.variant, "x\"y");
  EXPECT_EQ(r.t2, 40);
  EXPECT_EQ(r.success_reward, 2500);
  EXPECT_EQ(r.VariantName(), "x\"y");
  EXPECT_EQ(RunConfig{}.VariantName(), "paper");
}

// The paper's settings keep the config.toml text they always had (--resume
// of a run made before compares it).
TEST(RunDir, PaperConfigTomlTextIsUnchanged) {
  EXPECT_EQ(ConfigTomlText(RunConfig{}),
            "# effective configuration of this run\n[run]\nalgo = \"ddpg\"\nfrom = \"SA\"\n"
            "to = \"LA\"\nseed = 1\nepisodes = 100\nbounds = [4, 2, 1]\neval_rollouts = 100\n"
            "updates_per_step = 1\nreward = \"\"\n[noise]\nkind = \"ou\"\ntheta = 0.15\n"
            "sigma = 0.3\n[system]\nname = \"duffing\"\n");
}

TEST(RunDir, ReadRunConfigNamesTheBadKey) {
  const std::string dir = TempDir("badtoml");
  fs::create_directories(dir);
  WriteFileAtomically(RunFile(dir, "config.toml"), "[run]\nalgo = \"cem\"\nfrom = \"SA\"\n");
  try {
    ReadRunConfig(RunFile(dir, "config.toml"));
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("[run] to missing"), std::string::npos) << e.what();
  }
}

TEST(RunDir, PolicyFileBoundIsTheInverseOfPolicyFileName) {
  for (double b : {4.0, 2.0, 0.5, 0.3, 1e-3})
    EXPECT_EQ(PolicyFileBound("run/" + PolicyFileName(b)), b) << b;
  for (const char* name : {"policy.pb", "policy-F.pb", "policy-Fx.pb", "policy-F4.pb.bak",
                           "policy-F4x.pb", "policy-Finf.pb", "xpolicy-F4.pb"})
    EXPECT_FALSE(PolicyFileBound(name)) << name;
}

// A policy file of a random sizes-shaped network in dir.
std::string WritePolicy(const std::string& dir, const std::vector<int>& sizes) {
  Mlp net(sizes, Activation::kTanh);
  net.Init(1);
  fs::create_directories(dir);
  const std::string path = RunFile(dir, PolicyFileName(4));
  WriteFileAtomically(path, ToProto(net).SerializeAsString());
  return path;
}

using testing::ErrorOf;

TEST(RunDir, LoadPolicyForChecksWidthAndTheRunsSystem) {
  const SystemPtr duffing = MakeSystem("duffing");
  const Domain domain = duffing->DefaultDomain();
  const std::string dir = TempDir("policy-for");
  const std::string path = WritePolicy(dir, {3, 8, 1});
  EXPECT_EQ(LoadPolicyFor(path, *duffing, domain).network().input_size(), 3);

  // A config.toml of the same system is fine, another system's is refused.
  const std::string run =
      "[run]\nalgo = \"cem\"\nfrom = \"SA\"\nto = \"LA\"\nseed = 1\n"
      "episodes = 1\nbounds = [4.0]\n";
  WriteFileAtomically(RunFile(dir, "config.toml"), run + "[system]\nname = \"duffing\"\n");
  EXPECT_EQ(ErrorOf([&] { LoadPolicyFor(path, *duffing, domain); }), "");
  WriteFileAtomically(RunFile(dir, "config.toml"),
                      run + "[system]\nname = \"systems/double-well.toml\"\n");
  EXPECT_EQ(ErrorOf([&] { LoadPolicyFor(path, *duffing, domain); }),
            "policy file '" + path +
                "' was trained on system 'systems/double-well.toml' (its run's config.toml), "
                "not 'duffing'");

  // A network of another input width.
  const std::string narrow = WritePolicy(TempDir("policy-for-narrow"), {2, 8, 1});
  EXPECT_EQ(ErrorOf([&] { LoadPolicyFor(narrow, *duffing, domain); }),
            "policy file '" + narrow + "' takes 2 observations, system 'duffing' has 3 (x,v,phi)");
  EXPECT_NE(ErrorOf([&] {
              LoadPolicyFor(RunFile(TempDir("policy-for-none"), "none.pb"), *duffing, domain);
            }).find("cannot read"),
            std::string::npos);
}

TEST(RunDir, EvalCsvReadsBackAndRefusesTruncation) {
  EvalRow row;
  row.stage = 1;
  row.bound = 2;
  row.episode = 3;
  row.global_episode = 13;
  row.env_steps = 4000;
  row.evaluated = true;
  row.eval.success = 0.25;
  row.eval.verified_success = 0.5;
  EvalRow skipped = row;
  skipped.evaluated = false;
  const std::string dir = TempDir("csv");
  fs::create_directories(dir);
  const std::string text = EvalCsvText({row, skipped});
  WriteFileAtomically(RunFile(dir, "eval.csv"), text);
  const auto rows = ReadCurve(RunFile(dir, "eval.csv"));
  ASSERT_EQ(rows.size(), 1u);  // only evaluated rows are written
  EXPECT_EQ(rows[0].global_episode, 13);
  EXPECT_EQ(rows[0].verified, 0.5);
  EXPECT_EQ(rows[0].line, 2);
  WriteFileAtomically(RunFile(dir, "eval.csv"), text.substr(0, text.size() - 1));
  EXPECT_THROW(ReadCurve(RunFile(dir, "eval.csv")), InputError);
}

TEST(RunDir, EachWriterRefusesADirectoryWithItsRun) {
  const std::string dir = TempDir("free");
  CreateRunDirectory(dir, RunWriter::kLearner);  // creates it
  ASSERT_TRUE(fs::is_directory(dir));
  WriteFileAtomically(RunFile(dir, "config.toml"), "x");
  EXPECT_THROW(CreateRunDirectory(dir, RunWriter::kLearner), InputError);
  EXPECT_THROW(CreateRunDirectory(dir, RunWriter::kInProcessLearner), InputError);
  // The evaluator shares the directory with the distributed learner.
  EXPECT_NO_THROW(CreateRunDirectory(dir, RunWriter::kEvaluator));
  WriteFileAtomically(RunFile(dir, "eval.csv"), "x");
  EXPECT_THROW(CreateRunDirectory(dir, RunWriter::kEvaluator), InputError);
  EXPECT_EQ(ReadWholeFile(RunFile(dir, "config.toml")), "x");  // nothing overwritten
}

TEST(RunDir, ResumeNeedsTheSameConfiguration) {
  const std::string dir = TempDir("resume");
  CreateRunDirectory(dir, RunWriter::kLearner);
  EXPECT_THROW(CheckResumable(dir, "a"), InputError);  // no config.toml
  WriteFileAtomically(RunFile(dir, "config.toml"), "a");
  EXPECT_THROW(CheckResumable(dir, "a"), InputError);  // no checkpoint.pb
  WriteFileAtomically(RunFile(dir, "checkpoint.pb"), "c");
  EXPECT_NO_THROW(CheckResumable(dir, "a"));
  EXPECT_THROW(CheckResumable(dir, "b"), InputError);
}

// A run with constraints writes a [constraints] table that reads back.
TEST(RunDir, ConstraintsRoundTripThroughConfigToml) {
  RunConfig c;
  c.constraints.impulse_budget = 0.1 + 0.2;
  c.constraints.slew_limit = 1.0;
  c.constraints.state_limits = {{"v", -7.0, 7.5}, {"x", -3.0, 3.0}};
  c.constraints.limit_penalty = 50.0;
  c.constraints.bound_schedule = {{0.0, 4.0}, {4.0, 3.5}};
  const std::string text = ConfigTomlText(c);
  EXPECT_NE(text.find("[constraints]\nimpulse_budget = 0.30000000000000004\nslew_limit = 1\n"
                      "state_limits = [\"v=-7:7.5\", \"x=-3:3\"]\nlimit_penalty = 50\n"
                      "bound_schedule = \"0:4,4:3.5\"\n[system]"),
            std::string::npos)
      << text;
  const std::string dir = TempDir("constraints");
  fs::create_directories(dir);
  WriteFileAtomically(RunFile(dir, "config.toml"), text);
  EXPECT_EQ(ReadRunConfig(RunFile(dir, "config.toml")).constraints, c.constraints);
  WriteFileAtomically(RunFile(dir, "config.toml"), text.substr(0, text.find("[constraints]")) +
                                                       "[constraints]\nstate_limits = [\"v=7\"]\n");
  try {
    ReadRunConfig(RunFile(dir, "config.toml"));
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("[constraints] --state-limit 'v=7'"), std::string::npos)
        << e.what();
  }
}

// The constraint columns come after the first 13 and read back by name; an
// eval.csv of an older run (13 columns) still reads.
TEST(RunDir, EvalCsvConstraintColumnsAreAppended) {
  EvalRow row;
  row.bound = 4;
  row.episode = row.global_episode = 1;
  row.evaluated = true;
  row.eval.max_impulse = 6;
  row.eval.limit_violation_fraction = 0.25;
  row.eval.limited_variables = {"v"};
  row.eval.max_abs = {7.5};
  const std::string text = EvalCsvText({row});
  EXPECT_EQ(text.substr(0, text.find('\n')),
            "stage,bound,episode,global_episode,env_steps,policy_version,success,verified_success,"
            "mean_return,std_return,mean_control_time,mean_impulse,wall_seconds,max_impulse,"
            "limit_violation_fraction,max_abs_v");
  const std::string dir = TempDir("csv-constraints");
  fs::create_directories(dir);
  WriteFileAtomically(RunFile(dir, "eval.csv"), text);
  const auto rows = ReadCurve(RunFile(dir, "eval.csv"));
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].max_impulse, 6);
  EXPECT_EQ(rows[0].limit_violation_fraction, 0.25);
  ASSERT_EQ(rows[0].max_abs.size(), 1u);
  EXPECT_EQ(rows[0].max_abs[0].first, "v");
  EXPECT_EQ(rows[0].max_abs[0].second, 7.5);
  WriteFileAtomically(RunFile(dir, "eval.csv"),
                      "stage,bound,episode,global_episode,env_steps,policy_version,success,"
                      "verified_success,mean_return,std_return,mean_control_time,mean_impulse,"
                      "wall_seconds\n0,4,1,1,10,1,0.5,0.5,1,2,3,4,5\n");
  const auto old = ReadCurve(RunFile(dir, "eval.csv"));
  ASSERT_EQ(old.size(), 1u);
  EXPECT_EQ(old[0].impulse, 4);
  EXPECT_EQ(old[0].wall, 5);
  // A line with another number of columns than the header is refused.
  WriteFileAtomically(RunFile(dir, "eval.csv"),
                      text.substr(0, text.find('\n') + 1) + "0,4,1,1,10,1,0.5,0.5,1,2,3,4,5\n");
  EXPECT_THROW(ReadCurve(RunFile(dir, "eval.csv")), InputError);
}

TEST(RunDir, TrajectoryLogReadsBackAndRefusesTruncation) {
  const std::string dir = TempDir("trajectories");
  fs::create_directories(dir);
  const std::string path = RunFile(dir, "trajectories.pb");
  {
    TrajectoryLog log(path, /*append=*/false);
    for (int i = 0; i < 3; ++i) {
      pb::Trajectory t;
      t.set_seed(static_cast<uint64_t>(i));
      t.add_steps()->set_action(0.5 * i);
      log.Write(t);
    }
    log.Flush();
    EXPECT_EQ(log.written(), 3);
  }
  EXPECT_THROW(TrajectoryLog(path, /*append=*/false), InputError);  // never overwritten
  {
    TrajectoryLog log(path, /*append=*/true);
    pb::Trajectory t;
    t.set_seed(3);
    log.Write(t);
  }
  const auto all = ReadTrajectories(path);
  ASSERT_EQ(all.size(), 4u);
  EXPECT_EQ(all[2].seed(), 2u);
  EXPECT_EQ(all[2].steps(0).action(), 1.0);
  const std::string bytes = ReadWholeFile(path);
  WriteFileAtomically(path, bytes.substr(0, bytes.size() - 1));
  EXPECT_THROW(ReadTrajectories(path), InputError);
}

// robustness.csv / .json (attractor-evaluator robustness): the columns, a
// note with a comma and a quote survives CSV quoting, the JSON holds the
// same rows, and a directory with a measurement refuses another.
TEST(RunDir, RobustnessFilesHoldEveryRowAndAreNeverReplaced) {
  RobustnessReport report;
  report.system = "duffing";
  report.algo = "cem";
  report.from = "SA";
  report.to = "LA";
  report.rollouts = 200;
  report.seed = 424242;
  RobustnessRow a;
  a.bound = 4;
  a.perturbation = "nominal";
  a.value = 1;
  a.rollouts = 200;
  a.success = 1;
  a.verified_success = 0.985;
  a.verified_lo = 0.957;
  a.verified_hi = 0.995;
  RobustnessRow b = a;
  b.perturbation = "parameter";
  b.parameter = "omega";
  b.value = 1.2;
  b.plant_value = 1.68;
  b.verified_success = 0;
  b.note = "plant has no attractor like \"LA\", x";
  report.rows = {a, b};
  const std::string csv = RobustnessCsvText(report.rows);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "bound,perturbation,parameter,value,plant_value,rollouts,success,verified_success,"
            "verified_ci95_lo,verified_ci95_hi,mean_control_time,mean_impulse,note");
  EXPECT_NE(csv.find("\n4,nominal,,1,0,200,1,0.985,0.957,0.995,0,0,\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",\"plant has no attractor like \"\"LA\"\", x\"\n"), std::string::npos) << csv;
  const auto j = nlohmann::json::parse(RobustnessJson(report));
  ASSERT_EQ(j["rows"].size(), 2u);
  EXPECT_EQ(j["rows"][1]["parameter"], "omega");
  EXPECT_EQ(j["rows"][1]["plant_value"], 1.68);
  EXPECT_EQ(j["rows"][1]["note"], b.note);
  EXPECT_EQ(j["rollouts"], 200);
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("robustness_" + std::to_string(::getpid())))
          .string();
  std::filesystem::create_directories(dir);
  WriteRobustness(dir, report);
  EXPECT_EQ(ReadWholeFile(RunFile(dir, "robustness.csv")), csv);
  EXPECT_THROW(WriteRobustness(dir, report), InputError);
  std::filesystem::remove(RunFile(dir, "robustness.csv"));
  EXPECT_THROW(CheckNoRobustness(dir), InputError) << "robustness.json alone counts too";
  std::filesystem::remove_all(dir);
}

// pending-policies.pb: records read back in order; a cut last record (a
// killed append) is dropped and counted; other damage is refused.
TEST(RunDir, PendingPoliciesReadBackAndACutLastRecordIsDropped) {
  const std::string dir = TempDir("pending");
  fs::create_directories(dir);
  const std::string path = RunFile(dir, "pending-policies.pb");
  EXPECT_TRUE(ReadPendingPolicies(path).empty());  // no file: none
  std::vector<pb::PolicySnapshot> in(3);
  for (uint32_t i = 0; i < 3; ++i) {
    in[i].set_global_episode(i + 1);
    in[i].set_algorithm(std::string(100, 'x'));
  }
  AppendPendingPolicy(path, in[0]);
  AppendPendingPolicy(path, in[1]);
  const std::string two = ReadWholeFile(path);
  AppendPendingPolicy(path, in[2]);
  const std::string three = ReadWholeFile(path);
  int cut = 0;
  EXPECT_EQ(ReadPendingPolicies(path, &cut).size(), 3u);
  EXPECT_EQ(cut, 0);
  WriteFileAtomically(path, three.substr(0, three.size() - 10));
  const auto read = ReadPendingPolicies(path, &cut);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[1].global_episode(), 2u);
  EXPECT_EQ(cut, 1);
  WriteFileAtomically(path, two + std::string("\x05\xff\xff\xff\xff\xff", 6));
  EXPECT_THROW(ReadPendingPolicies(path), InputError);
  WritePendingPolicies(path, {in[2]});
  ASSERT_EQ(ReadPendingPolicies(path).size(), 1u);
  WritePendingPolicies(path, {});
  EXPECT_FALSE(fs::exists(path));
}

}  // namespace
}  // namespace attractor
