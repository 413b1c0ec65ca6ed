#include "common/proto_convert.h"

#include <gtest/gtest.h>

#include "common/errors.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

TEST(ProtoConvert, SystemSpecRoundTrips) {
  auto sys = MakeSystem("duffing", {{"gamma", 0.7}});
  const auto spec = ToProto(*sys, sys->DefaultDomain());
  std::string bytes;
  ASSERT_TRUE(spec.SerializeToString(&bytes));
  pb::SystemSpec back;
  ASSERT_TRUE(back.ParseFromString(bytes));
  Domain dom;
  auto rebuilt = SystemFromProto(back, &dom);
  EXPECT_EQ(rebuilt->Name(), "duffing");
  EXPECT_EQ(rebuilt->Params()[3].value, 0.7);
  ASSERT_EQ(dom.size(), 3u);
  EXPECT_EQ(dom[1].lo, -15.0);
  EXPECT_NO_THROW(CheckSameSystem(spec, ToProto(*rebuilt, dom)));
}

TEST(ProtoConvert, OtherSystemsVersionsAndParametersAreRefusedWithTheReason) {
  auto a = MakeSystem("duffing"), b = MakeSystem("duffing", {{"beta", 0.05}});
  const auto sa = ToProto(*a, a->DefaultDomain()), sb = ToProto(*b, b->DefaultDomain());
  try {
    CheckSameSystem(sa, sb);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("beta"), std::string::npos) << e.what();
  }
  auto other = sa;
  other.set_name("lorenz");
  EXPECT_THROW(CheckSameSystem(sa, other), InputError);
  EXPECT_THROW(SystemFromProto(other), InputError);
  auto future = sa;
  future.set_schema_version(kSystemSpecSchema + 1);
  try {
    SystemFromProto(future);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("schema version"), std::string::npos) << e.what();
  }
  auto inverted = sa;
  inverted.mutable_domain(0)->set_lo(20.0);
  EXPECT_THROW(SystemFromProto(inverted), InputError);
}

TEST(ProtoConvert, RecordedEpisodeIsComplete) {
  auto sys = MakeSystem("duffing");
  int calls = 0;
  auto basins = std::make_shared<testing::FunctionClassifier>(
      testing::TwoNamedAttractors(), [&](std::span<const double>) { return ++calls > 11 ? 1 : 0; },
      3);
  EpisodeConfig cfg;
  EnvBatch envs(sys, basins, cfg, 1);
  TrajectoryRecorder rec(ToProto(*sys, sys->DefaultDomain()), ToProto(cfg, basins->attractors()));
  const uint64_t seed[1] = {17};
  envs.Reset(seed);  // one classification (s0 accepted at once)
  rec.Begin(envs, 0, 17);
  while (!envs.done(0)) {
    const auto o = envs.obs(0);
    const std::vector<double> before(o.begin(), o.end());
    const double a[1] = {9.0};
    envs.Step(a);
    rec.Add(before, envs, 0);
  }
  const auto t = rec.End(envs, 0);
  ASSERT_EQ(t.steps_size(), 11);  // steps 1..10 (calls 2..11) say "SA", step 11 "LA"
  EXPECT_TRUE(t.reached_target());
  double sum = 0.0;
  for (const auto& s : t.steps()) {
    EXPECT_EQ(s.action(), 4.0);  // clipped
    EXPECT_EQ(s.observation_size(), 3);
    sum += s.reward();
  }
  EXPECT_DOUBLE_EQ(sum, t.total_reward());
  EXPECT_DOUBLE_EQ(t.total_reward(), 11 * -1.0 + 100.0);
  EXPECT_EQ(t.seed(), 17u);
  EXPECT_EQ(t.episode().from_attractor(), "SA");
  EXPECT_EQ(t.system().name(), "duffing");
  EXPECT_EQ(t.final_observation_size(), 3);
}

}  // namespace
}  // namespace attractor
