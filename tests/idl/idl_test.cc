// Wire formats: protobuf messages (attractor.proto) and the DDS envelope
// (attractor.idl) that carries them.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include <fastdds/rtps/common/InstanceHandle.h>
#include <fastdds/rtps/common/SerializedPayload.h>

#include "attractor.pb.h"
#include "attractorPubSubTypes.h"

namespace {

attractor::pb::Trajectory make_trajectory() {
  attractor::pb::Trajectory t;
  auto* sys = t.mutable_system();
  sys->set_name("duffing");
  sys->set_schema_version(1);
  auto* p = sys->add_params();
  p->set_name("delta");
  p->set_value(0.1);
  auto* d = sys->add_domain();
  d->set_name("phi");
  d->set_lo(0.0);
  d->set_hi(6.283185307179586);
  d->set_periodic(true);
  auto* ep = t.mutable_episode();
  ep->set_bound(4.0);
  ep->set_dt(0.25);
  ep->set_t1(15.0);
  ep->set_t2(20.0);
  ep->set_success_reward(100.0);
  ep->set_from_attractor("SA");
  ep->set_to_attractor("LA");
  t.set_seed(0x123456789abcdefULL);
  for (double v : {0.5, -1.25, 3.0}) t.add_initial_state(v);
  t.set_phase1_duration(17.5);
  for (int i = 0; i < 5; ++i) {
    auto* s = t.add_steps();
    for (int k = 0; k < 3; ++k) s->add_observation(i + 0.1 * k);
    s->set_action(-0.5 * i);
    s->set_reward(-0.125 * i);
  }
  for (double v : {6.0, 0.0, 1.0}) t.add_final_observation(v);
  t.set_reached_target(true);
  t.set_total_reward(98.75);
  t.set_policy_version(42);
  t.set_actor_id(7);
  return t;
}

TEST(Proto, TrajectoryRoundTrip) {
  const auto in = make_trajectory();
  std::string bytes;
  ASSERT_TRUE(in.SerializeToString(&bytes));
  attractor::pb::Trajectory out;
  ASSERT_TRUE(out.ParseFromString(bytes));

  EXPECT_EQ(out.system().name(), "duffing");
  EXPECT_EQ(out.system().schema_version(), 1u);
  ASSERT_EQ(out.system().params_size(), 1);
  EXPECT_EQ(out.system().params(0).name(), "delta");
  EXPECT_EQ(out.system().params(0).value(), 0.1);
  ASSERT_EQ(out.system().domain_size(), 1);
  EXPECT_TRUE(out.system().domain(0).periodic());
  EXPECT_EQ(out.system().domain(0).hi(), 6.283185307179586);
  EXPECT_EQ(out.episode().bound(), 4.0);
  EXPECT_EQ(out.episode().dt(), 0.25);
  EXPECT_EQ(out.episode().from_attractor(), "SA");
  EXPECT_EQ(out.episode().to_attractor(), "LA");
  EXPECT_EQ(out.seed(), 0x123456789abcdefULL);
  ASSERT_EQ(out.initial_state_size(), 3);
  EXPECT_EQ(out.initial_state(1), -1.25);
  EXPECT_EQ(out.phase1_duration(), 17.5);
  ASSERT_EQ(out.steps_size(), 5);
  ASSERT_EQ(out.steps(4).observation_size(), 3);
  EXPECT_EQ(out.steps(4).observation(2), 4 + 0.1 * 2);
  EXPECT_EQ(out.steps(4).action(), -2.0);
  EXPECT_EQ(out.steps(4).reward(), -0.5);
  ASSERT_EQ(out.final_observation_size(), 3);
  EXPECT_EQ(out.final_observation(0), 6.0);
  EXPECT_TRUE(out.reached_target());
  EXPECT_EQ(out.total_reward(), 98.75);
  EXPECT_EQ(out.policy_version(), 42u);
  EXPECT_EQ(out.actor_id(), 7u);
  EXPECT_EQ(out.SerializeAsString(), bytes);
}

// Protobuf has no end marker: a cut at a field boundary parses (into a different
// message), a cut inside a field fails. So a truncated file is never silently the
// original; the file layer must still detect truncation itself (length/checksum).
TEST(Proto, TruncatedRepeatedDoubleFailsOrDiffers) {
  attractor::pb::Step step;
  for (double v : {1.0, 2.0, 3.0}) step.add_observation(v);
  step.set_action(0.5);
  step.set_reward(-1.0);
  const std::string bytes = step.SerializeAsString();
  // packed observation: tag + length + 24 bytes; action and reward: tag + 8 bytes.
  ASSERT_EQ(bytes.size(), 2u + 24u + 9u + 9u);

  for (std::size_t len = 1; len < bytes.size(); ++len) {
    attractor::pb::Step out;
    const bool ok = out.ParseFromString(bytes.substr(0, len));
    EXPECT_TRUE(!ok || out.SerializeAsString() != bytes) << "len " << len;
  }
  // A cut inside the packed repeated double always fails.
  for (std::size_t len = 1; len < 26; ++len) {
    attractor::pb::Step out;
    EXPECT_FALSE(out.ParseFromString(bytes.substr(0, len))) << "len " << len;
  }
  // A cut at a field boundary parses and loses the later fields.
  attractor::pb::Step out;
  ASSERT_TRUE(out.ParseFromString(bytes.substr(0, 26)));
  EXPECT_EQ(out.observation_size(), 3);
  EXPECT_EQ(out.action(), 0.0);
}

attractor::dds::Envelope make_envelope(const std::string& run_id, std::uint64_t seq) {
  attractor::dds::Envelope env;
  env.run_id(run_id);
  env.header().sender_id(7);
  env.header().sequence_number(seq);
  env.header().payload_kind(3);
  env.header().schema_version(1);
  const std::string body = make_trajectory().SerializeAsString();
  env.body(std::vector<std::uint8_t>(body.begin(), body.end()));
  return env;
}

TEST(Dds, EnvelopeRoundTrip) {
  attractor::dds::EnvelopePubSubType type;
  auto in = make_envelope("run-1", 99);
  ASSERT_GT(in.body().size(), 100u);  // larger than fastddsgen's default bound

  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&in)());
  ASSERT_TRUE(type.serialize(&in, &payload));
  EXPECT_EQ(payload.length, payload.max_size);

  attractor::dds::Envelope out;
  ASSERT_TRUE(type.deserialize(&payload, &out));
  EXPECT_EQ(out.run_id(), "run-1");
  EXPECT_EQ(out.header().sender_id(), 7u);
  EXPECT_EQ(out.header().sequence_number(), 99u);
  EXPECT_EQ(out.header().payload_kind(), 3u);
  EXPECT_EQ(out.header().schema_version(), 1u);
  EXPECT_EQ(out.body(), in.body());

  attractor::pb::Trajectory t;
  ASSERT_TRUE(t.ParseFromArray(out.body().data(), static_cast<int>(out.body().size())));
  EXPECT_EQ(t.actor_id(), 7u);
  EXPECT_EQ(t.steps_size(), 5);
}

// Unbounded sequences count as 100 elements in the type's maximum size, so a
// payload sized from m_typeSize cannot hold a real body: writers must size
// from getSerializedSizeProvider (a realloc history memory policy).
TEST(Dds, TypeSizeIsNotAnUpperBound) {
  attractor::dds::EnvelopePubSubType type;
  auto in = make_envelope("run-1", 1);
  in.body().resize(4096);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  EXPECT_FALSE(type.serialize(&in, &payload));
}

TEST(Dds, KeyIsRunIdOnly) {
  attractor::dds::EnvelopePubSubType type;
  ASSERT_TRUE(type.m_isGetKeyDefined);
  auto a = make_envelope("run-1", 1);
  auto b = make_envelope("run-1", 2);
  b.header().sender_id(8);
  b.body().clear();
  auto c = make_envelope("run-2", 1);

  eprosima::fastrtps::rtps::InstanceHandle_t ka, kb, kc;
  ASSERT_TRUE(type.getKey(&a, &ka));
  ASSERT_TRUE(type.getKey(&b, &kb));
  ASSERT_TRUE(type.getKey(&c, &kc));
  EXPECT_TRUE(ka.isDefined());
  EXPECT_EQ(ka, kb);
  EXPECT_NE(ka, kc);
}

}  // namespace
