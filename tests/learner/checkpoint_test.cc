#include "learner/checkpoint.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/errors.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
#include "common/systems.h"

namespace attractor::learner {
namespace {

ObservationScaler Scaler() { return ObservationScaler(MakeSystem("duffing")->DefaultDomain()); }
pb::SystemSpec Spec(const std::map<std::string, double>& p = {}) {
  auto s = MakeSystem("duffing", p);
  return ToProto(*s, s->DefaultDomain());
}

Transition T(int i) {
  const double x = 0.01 * i;
  return {{x, -x, 1.0}, i % 3 == 0 ? 0.5 : -0.25, -1.0 + (i % 7 == 0 ? 100.0 : 0.0),
          {x + 0.1, x, 1.2}, i % 7 == 0};
}

std::string TempPath(const char* name) {
  return (std::filesystem::temp_directory_path() /
          (std::string(name) + "_" + std::to_string(::getpid()) + ".pb"))
      .string();
}

TEST(Checkpoint, DdpgResumesExactly) {
  DdpgLearnerOptions o;
  o.min_replay = 16;
  o.ddpg.minibatch = 16;
  o.seed = 4;
  DdpgLearner a(o, Scaler());
  for (int i = 0; i < 100; ++i) {
    a.Observe(T(i));
    a.Step();
  }
  const std::string path = TempPath("ddpg_checkpoint");
  SaveCheckpoint(path, MakeCheckpoint(a, Spec(), {1, 7, 100}));
  o.seed = 99;  // everything must come from the checkpoint
  DdpgLearner b(o, Scaler());
  const RunPosition at = Restore(LoadCheckpoint(path, Spec(), "ddpg"), &b);
  EXPECT_EQ(at.stage, 1u);
  EXPECT_EQ(at.episode, 7u);
  EXPECT_EQ(at.env_steps, 100u);
  EXPECT_EQ(b.version(), a.version());
  EXPECT_EQ(b.replay().size(), a.replay().size());
  for (int i = 100; i < 130; ++i) {
    a.Observe(T(i));
    b.Observe(T(i));
    a.Step();
    b.Step();
  }
  EXPECT_EQ(a.policy().params(), b.policy().params());  // bit for bit
  EXPECT_EQ(a.ddpg().target_critic().params(), b.ddpg().target_critic().params());
  std::filesystem::remove(path);
}

TEST(Checkpoint, CemResumesExactly) {
  CemOptions o;
  o.seed = 3;
  CemLearner a(o, Scaler());
  auto traj = [](double x, uint64_t v) {
    pb::Trajectory t;
    t.mutable_episode()->set_bound(4.0);
    for (int i = 0; i < 30; ++i) {
      auto* s = t.add_steps();
      for (double c : {x + 0.1 * i, 1.0, 2.0}) s->add_observation(c);
      s->set_action(i % 2 ? 4.0 : -2.0);
    }
    for (double c : {x + 3.0, 1.0, 2.0}) t.add_final_observation(c);
    t.set_reached_target(true);
    t.set_total_reward(50 + x);
    t.set_policy_version(v);
    return t;
  };
  a.Learn({traj(1, 0), traj(2, 0)});
  const pb::Checkpoint c = MakeCheckpoint(a, Spec(), {0, 1, 60});
  o.seed = 8;
  CemLearner b(o, Scaler());
  Restore(c, &b);
  EXPECT_EQ(b.version(), 1u);
  a.Learn({traj(3, 1)});
  b.Learn({traj(3, 1)});
  EXPECT_EQ(a.policy().params(), b.policy().params());
  DdpgLearner d(DdpgLearnerOptions{}, Scaler());
  EXPECT_THROW(Restore(c, &d), InputError);  // another algorithm
}

TEST(Checkpoint, BadFilesAreRefusedWithTheReason) {
  DdpgLearner a(DdpgLearnerOptions{}, Scaler());
  for (int i = 0; i < 10; ++i) a.Observe(T(i));
  const std::string path = TempPath("bad_checkpoint");
  SaveCheckpoint(path, MakeCheckpoint(a, Spec(), {}));
  auto message = [&](auto f) {
    try {
      f();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message([&] { LoadCheckpoint(path, Spec({{"beta", 0.05}}), "ddpg"); }).find("beta"),
            std::string::npos);
  EXPECT_NE(message([&] { LoadCheckpoint(path, Spec(), "cem"); }).find("algorithm"),
            std::string::npos);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::string flipped = bytes;
  flipped[flipped.size() / 2] ^= 0x20;
  std::ofstream(path, std::ios::binary) << flipped;
  EXPECT_NE(message([&] { LoadCheckpoint(path, Spec(), "ddpg"); }).find("checkpoint"),
            std::string::npos);
  std::ofstream(path, std::ios::binary) << bytes.substr(0, bytes.size() - 9);
  EXPECT_NE(message([&] { LoadCheckpoint(path, Spec(), "ddpg"); }), "(accepted)");
  std::filesystem::remove(path);
  EXPECT_NE(message([&] { LoadCheckpoint(path, Spec(), "ddpg"); }).find("cannot read"),
            std::string::npos);
}

// Warm start (--init-policy, --init-critic): the networks of the files, the
// rest fresh; a file that does not fit is refused and changes nothing.
void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

TEST(Checkpoint, WarmStartTakesThePolicyAndTheCriticOnly) {
  DdpgLearnerOptions o;
  o.min_replay = 16;
  o.ddpg.minibatch = 16;
  o.seed = 4;
  DdpgLearner a(o, Scaler());
  for (int i = 0; i < 100; ++i) {
    a.Observe(T(i));
    a.Step();
  }
  const std::string policy = TempPath("warm_policy"), checkpoint = TempPath("warm_ckpt");
  WriteBytes(policy, ToProto(a.policy()).SerializeAsString());
  // The checkpoint may be of another system (a transfer): gamma 1.5.
  SaveCheckpoint(checkpoint, MakeCheckpoint(a, Spec({{"gamma", 1.5}}), {0, 5, 100}));
  o.seed = 9;
  DdpgLearner b(o, Scaler());
  ASSERT_NE(b.policy().params(), a.policy().params());
  WarmStart(policy, checkpoint, nullptr, &b);
  EXPECT_EQ(b.policy().params(), a.policy().params());
  EXPECT_EQ(b.ddpg().target_actor().params(), a.policy().params());
  EXPECT_EQ(b.ddpg().critic().params(), a.ddpg().critic().params());
  EXPECT_EQ(b.ddpg().target_critic().params(), a.ddpg().critic().params());
  EXPECT_EQ(b.version(), 0u) << "counters stay fresh";
  EXPECT_EQ(b.replay().size(), 0) << "the replay buffer stays empty";
  EXPECT_EQ(b.ddpg().actor_optimizer().step(), 0) << "a fresh optimizer";

  // CEM takes a policy of its own shape; DDPG's actor (128 units) does not fit.
  CemLearner cem(CemOptions{}, Scaler());
  const Mlp before = cem.policy();
  try {
    WarmStart(policy, "", &cem, nullptr);
    ADD_FAILURE() << "a DDPG actor was accepted as a CEM policy";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("--init-policy '" + policy + "'"), std::string::npos) << m;
  }
  EXPECT_EQ(cem.policy().params(), before.params()) << "unchanged when refused";
  WriteBytes(policy, ToProto(before).SerializeAsString());
  CemOptions o5;
  o5.seed = 5;
  CemLearner cem2(o5, Scaler());
  WarmStart(policy, "", &cem2, nullptr);
  EXPECT_EQ(cem2.policy().params(), before.params());
  EXPECT_THROW(WarmStart("", checkpoint, &cem2, nullptr), InputError) << "cem has no critic";

  // Not a policy, not a checkpoint, a missing file, a CEM checkpoint as critic.
  WriteBytes(policy, "garbage that is no protobuf \xff\xff\xff");
  EXPECT_THROW(WarmStart(policy, "", nullptr, &b), InputError);
  EXPECT_THROW(WarmStart(policy + ".missing", "", nullptr, &b), InputError);
  EXPECT_THROW(WarmStart("", policy, nullptr, &b), InputError);
  SaveCheckpoint(checkpoint, MakeCheckpoint(cem2, Spec(), {0, 1, 10}));
  try {
    WarmStart("", checkpoint, nullptr, &b);
    ADD_FAILURE() << "a CEM checkpoint was accepted as a critic";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--init-critic"), std::string::npos) << e.what();
  }
  std::filesystem::remove(policy);
  std::filesystem::remove(checkpoint);
}

}  // namespace
}  // namespace attractor::learner
