// In-process DDS tests of common/dds: participants, envelope topics, QoS,
// validation, matching and the loopback-only default. Nothing leaves 127.0.0.1.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include "attractor.pb.h"
#include "common/dds/participant.h"
#include "common/dds/topics.h"
#include "common/errors.h"

namespace attractor::dds {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

// Fast DDS domain ids are 0..232 with the default port mapping.
std::uint32_t TestDomain() { return static_cast<std::uint32_t>(getpid() % 200 + 10); }

std::string TestRunId() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(info->test_suite_name()) + "." + info->name() + "." + std::to_string(getpid());
}

ParticipantOptions Options(const std::string& name) {
  ParticipantOptions o;
  o.domain_id = TestDomain();
  o.run_id = TestRunId();
  o.name = name;
  return o;
}

pb::PolicySnapshot MakePolicy(std::uint64_t version, int floats) {
  pb::PolicySnapshot p;
  p.set_version(version);
  p.set_algorithm("ddpg");
  p.mutable_episode()->set_bound(4.0);
  auto* net = p.mutable_actor();
  for (int s : {3, 128, 128, 1}) net->add_layer_sizes(s);
  net->set_output_activation("tanh");
  net->set_kind("mlp");
  for (int i = 0; i < floats; ++i) net->add_values(0.001f * static_cast<float>(i % 1000));
  return p;
}

pb::Trajectory MakeTrajectory(std::uint64_t seed, int steps) {
  pb::Trajectory t;
  t.set_seed(seed);
  t.set_actor_id(3);
  for (int i = 0; i < steps; ++i) {
    auto* s = t.add_steps();
    for (int k = 0; k < 3; ++k) s->add_observation(0.5 * i + k);
    s->set_action(-0.25 * i);
    s->set_reward(-0.0625);
  }
  return t;
}

// Waits until every writer/reader pair is matched both ways.
void WaitMatched(const EnvelopeWriter& w, const EnvelopeReader& r) {
  ASSERT_TRUE(w.WaitForReaders(1, seconds(10)));
  ASSERT_TRUE(r.WaitForWriters(1, seconds(10)));
}

TEST(Participant, RejectsBadOptions) {
  ParticipantOptions o = Options("bad");
  o.run_id.clear();
  EXPECT_THROW(MakeParticipant(o), InputError);
  o = Options("bad");
  o.domain_id = 233;
  EXPECT_THROW(MakeParticipant(o), InputError);
  o = Options("bad");
  o.profile_file = "/nonexistent/profile.xml";
  EXPECT_THROW(MakeParticipant(o), InputError);
}

TEST(Participant, RefusesRosDiscoveryServerForTheDefault) {
  ASSERT_EQ(setenv("ROS_DISCOVERY_SERVER", "127.0.0.1:11811", 1), 0);
  EXPECT_THROW(MakeParticipant(Options("ros")), InputError);
  unsetenv("ROS_DISCOVERY_SERVER");
}

// (a) Policy: RELIABLE + TRANSIENT_LOCAL + KEEP_LAST(1).
TEST(Topics, PolicyReachesReaderAndLateJoinerGetsLatest) {
  auto wp = MakeParticipant(Options("learner"));
  auto rp = MakeParticipant(Options("actor"));
  EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_POLICY, {.sender_id = 1});
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_POLICY);
  WaitMatched(writer, reader);

  ASSERT_TRUE(writer.Publish(1, MakePolicy(1, 100)));
  auto got = reader.WaitPop(seconds(10));
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->envelope.header().sender_id(), 1u);
  EXPECT_EQ(got->envelope.header().sequence_number(), 1u);
  EXPECT_EQ(got->envelope.run_id(), TestRunId());
  EXPECT_EQ(got->As<pb::PolicySnapshot>().version(), 1u);
  EXPECT_EQ(got->As<pb::PolicySnapshot>().actor().values_size(), 100);

  ASSERT_TRUE(writer.Publish(2, MakePolicy(2, 100)));
  ASSERT_TRUE(writer.Publish(3, MakePolicy(3, 100)));

  // A participant and reader created after the publishes.
  auto late_p = MakeParticipant(Options("late-actor"));
  EnvelopeReader late(late_p, pb::PAYLOAD_KIND_POLICY);
  auto first = late.WaitPop(seconds(10));
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->As<pb::PolicySnapshot>().version(), 3u);  // KEEP_LAST(1): only the latest
  EXPECT_FALSE(late.WaitPop(milliseconds(300)).has_value());
  EXPECT_EQ(late.RejectedTotal(), 0u);
}

// (4) Matching follows writers appearing and leaving.
TEST(Topics, MatchingTracksWriters) {
  auto rp = MakeParticipant(Options("learner"));
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY);
  EXPECT_EQ(reader.MatchedWriters(), 0);
  {
    auto wp = MakeParticipant(Options("actor"));
    EnvelopeWriter a(wp, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 1});
    EnvelopeWriter b(wp, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 2});
    ASSERT_TRUE(reader.WaitForWriters(2, seconds(10)));
    EXPECT_TRUE(a.WaitForReaders(1, seconds(10)));
    EXPECT_EQ(a.MatchedReaders(), 1);
  }
  const auto deadline = std::chrono::steady_clock::now() + seconds(10);
  while (reader.MatchedWriters() > 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(milliseconds(20));
  EXPECT_EQ(reader.MatchedWriters(), 0);
}

// Another run id is another partition: not even matched.
TEST(Topics, OtherRunIsNotMatched) {
  auto wp = MakeParticipant(Options("learner"));
  ParticipantOptions other = Options("other-run");
  other.run_id += ".other";
  auto rp = MakeParticipant(other);
  EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_POLICY);
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_POLICY);
  ASSERT_TRUE(writer.Publish(1, MakePolicy(1, 10)));
  EXPECT_FALSE(reader.WaitPop(milliseconds(1500)).has_value());
  EXPECT_EQ(reader.MatchedWriters(), 0);
}

// (b) Trajectory: 1000 samples of ~10 KB, all received in order.
TEST(Topics, ThousandTrajectoriesInOrderNoneLost) {
  auto wp = MakeParticipant(Options("actor"));
  auto rp = MakeParticipant(Options("learner"));
  EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 5});
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY);
  WaitMatched(writer, reader);
  constexpr int kCount = 1000;
  pb::Trajectory t = MakeTrajectory(0, 220);
  ASSERT_GT(t.ByteSizeLong(), 9000u);
  ASSERT_LT(t.ByteSizeLong(), 12000u);

  std::thread producer([&] {
    for (int i = 0; i < kCount; ++i) {
      t.set_seed(static_cast<std::uint64_t>(i));
      ASSERT_TRUE(writer.Publish(static_cast<std::uint64_t>(i), t)) << i;
    }
  });
  int next = 0;
  while (next < kCount) {
    auto got = reader.WaitPop(seconds(10));
    if (!got) break;
    EXPECT_EQ(got->envelope.header().sequence_number(), static_cast<std::uint64_t>(next));
    EXPECT_EQ(got->As<pb::Trajectory>().seed(), static_cast<std::uint64_t>(next));
    EXPECT_EQ(got->As<pb::Trajectory>().steps_size(), 220);
    ++next;
  }
  producer.join();
  EXPECT_EQ(next, kCount);
  EXPECT_EQ(reader.RejectedTotal(), 0u);
}

// (c) A body far over one UDP datagram and fastddsgen's nominal bound.
TEST(Topics, LargeBodyDelivered) {
  auto wp = MakeParticipant(Options("learner"));
  auto rp = MakeParticipant(Options("actor"));
  EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_POLICY);
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_POLICY);
  WaitMatched(writer, reader);
  const pb::PolicySnapshot policy = MakePolicy(7, 75000);  // ~300 KB
  ASSERT_GT(policy.ByteSizeLong(), 300000u);
  ASSERT_TRUE(writer.Publish(7, policy));
  auto got = reader.WaitPop(seconds(10));
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->envelope.body().size(), policy.ByteSizeLong());
  EXPECT_EQ(got->As<pb::PolicySnapshot>().SerializeAsString(), policy.SerializeAsString());
}

// (d) A rogue writer in the right partition: every bad sample is rejected
// and counted by reason; the good ones are delivered.
TEST(Topics, RogueSamplesRejectedAndCounted) {
  auto wp = MakeParticipant(Options("rogue"));
  auto rp = MakeParticipant(Options("learner"));
  EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 9});
  ReaderOptions ro;
  ro.max_body_bytes = 4096;
  ro.validate = [](const Envelope&, const google::protobuf::Message& body, std::string* why) {
    if (static_cast<const pb::Trajectory&>(body).seed() == 666) {
      *why = "seed 666";
      return false;
    }
    return true;
  };
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY, ro);
  WaitMatched(writer, reader);

  const std::string run = TestRunId();
  auto good = [&](std::uint64_t seq) {
    Envelope e;
    e.run_id(run);
    e.header().sender_id(9);
    e.header().sequence_number(seq);
    e.header().payload_kind(pb::PAYLOAD_KIND_TRAJECTORY);
    e.header().schema_version(SpecOf(pb::PAYLOAD_KIND_TRAJECTORY).schema_version);
    const std::string body = MakeTrajectory(seq, 3).SerializeAsString();
    e.body().assign(body.begin(), body.end());
    return e;
  };
  ASSERT_TRUE(writer.PublishRaw(good(1)));
  Envelope e = good(2);
  e.run_id(run + ".x");
  ASSERT_TRUE(writer.PublishRaw(e));
  e = good(3);
  e.header().schema_version(e.header().schema_version() + 1);
  ASSERT_TRUE(writer.PublishRaw(e));
  e = good(4);
  e.header().payload_kind(pb::PAYLOAD_KIND_POLICY);
  ASSERT_TRUE(writer.PublishRaw(e));
  e = good(5);
  e.body().assign(64, 0xff);
  ASSERT_TRUE(writer.PublishRaw(e));
  e = good(6);
  e.body().assign(5000, 0);  // over max_body_bytes
  ASSERT_TRUE(writer.PublishRaw(e));
  ASSERT_TRUE(writer.PublishRaw(good(666)));  // the validate hook rejects it
  ASSERT_TRUE(writer.PublishRaw(good(8)));

  std::vector<std::uint64_t> delivered;
  while (delivered.size() < 2) {
    auto got = reader.WaitPop(seconds(10));
    if (!got) break;
    delivered.push_back(got->envelope.header().sequence_number());
  }
  EXPECT_EQ(delivered, (std::vector<std::uint64_t>{1, 8}));
  EXPECT_FALSE(reader.TryPop().has_value());
  EXPECT_EQ(reader.Accepted(), 2u);
  EXPECT_EQ(reader.Rejected(RejectReason::kWrongRun), 1u);
  EXPECT_EQ(reader.Rejected(RejectReason::kWrongSchema), 1u);
  EXPECT_EQ(reader.Rejected(RejectReason::kWrongKind), 1u);
  EXPECT_EQ(reader.Rejected(RejectReason::kBadBody), 1u);
  EXPECT_EQ(reader.Rejected(RejectReason::kBodyTooLarge), 1u);
  EXPECT_EQ(reader.Rejected(RejectReason::kHook), 1u);
  EXPECT_EQ(reader.RejectedTotal(), 6u);
  EXPECT_NE(reader.LastRejection().find("seed 666"), std::string::npos) << reader.LastRejection();

  // Publish refuses a body of the wrong message type.
  EXPECT_THROW(writer.Publish(1, MakePolicy(1, 1)), std::invalid_argument);
}

// Waits until `observer` has discovered a participant named `name` and
// returns its announced locators.
std::vector<PeerLocator> DiscoveredLocators(const Participant& observer, const std::string& name) {
  const auto deadline = std::chrono::steady_clock::now() + seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    for (const DiscoveredPeer& p : observer.Peers())
      if (p.name == name && !p.locators.empty()) return p.locators;
    std::this_thread::sleep_for(milliseconds(20));
  }
  return {};
}

std::string Describe(const std::vector<PeerLocator>& locs) {
  std::string s;
  for (const auto& l : locs)
    s += std::string(l.metatraffic ? "meta " : "data ") + (l.multicast ? "multicast " : "") +
         "kind=" + std::to_string(static_cast<int>(l.kind)) + " " + l.address + ":" +
         std::to_string(l.port) + "\n";
  return s;
}

// (e) A default participant announces only SHM or UDPv4 127.0.0.1 locators,
// and no multicast locator.
TEST(Participant, DefaultAnnouncesLoopbackAndShmOnly) {
  auto a = MakeParticipant(Options("observer"));
  auto b = MakeParticipant(Options("observed"));
  const auto locs = DiscoveredLocators(*a, "observed");
  ASSERT_FALSE(locs.empty());
  // Observed with Fast DDS 2.9: discovery over UDPv4 127.0.0.1, user data
  // announced on SHM only (UDPv4 gets no default data locator when the
  // whitelist leaves only loopback and SHM is present).
  bool meta_udp = false, data_shm = false;
  for (const auto& l : locs) {
    EXPECT_FALSE(l.multicast) << Describe(locs);
    EXPECT_TRUE(l.kind == PeerLocator::Kind::kShm || l.kind == PeerLocator::Kind::kUdpV4)
        << Describe(locs);
    if (l.kind == PeerLocator::Kind::kUdpV4) {
      EXPECT_EQ(l.address, "127.0.0.1") << Describe(locs);
    }
    meta_udp |= l.metatraffic && l.kind == PeerLocator::Kind::kUdpV4;
    data_shm |= !l.metatraffic && l.kind == PeerLocator::Kind::kShm;
  }
  EXPECT_TRUE(meta_udp) << Describe(locs);
  EXPECT_TRUE(data_shm) << Describe(locs);
  std::printf("locators announced by a default participant:\n%s", Describe(locs).c_str());
}

std::string WriteFile(const std::string& name, const std::string& text) {
  const auto path =
      std::filesystem::temp_directory_path() / (name + "." + std::to_string(getpid()) + ".xml");
  std::ofstream(path) << text;
  return path.string();
}

// A UDPv4-only, 127.0.0.1-only profile (builtin transports off).
constexpr char kLoopbackUdpProfile[] = R"(<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="attractor_participant">
      <rtps>
        <userTransports><transport_id>udp_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
)";

// (f) --dds-profile: two participants from a profile file communicate, and
// the profile (UDPv4 only: no SHM locator) is what they use.
TEST(Participant, ProfileFileParticipantsCommunicate) {
  const std::string path = WriteFile("attractor_dds_profile", kLoopbackUdpProfile);
  ParticipantOptions o = Options("profile-writer");
  o.profile_file = path;
  auto wp = MakeParticipant(o);
  o.name = "profile-reader";
  auto rp = MakeParticipant(o);
  EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_EVAL_REPORT);
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_EVAL_REPORT);
  WaitMatched(writer, reader);
  pb::EvalReport report;
  report.set_policy_version(4);
  report.set_success(0.97);
  ASSERT_TRUE(writer.Publish(4, report));
  auto got = reader.WaitPop(seconds(10));
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->As<pb::EvalReport>().success(), 0.97);

  const auto locs = DiscoveredLocators(*rp, "profile-writer");
  ASSERT_FALSE(locs.empty());
  for (const auto& l : locs) {
    EXPECT_EQ(l.kind, PeerLocator::Kind::kUdpV4) << Describe(locs);
    EXPECT_EQ(l.address, "127.0.0.1") << Describe(locs);
    EXPECT_FALSE(l.multicast) << Describe(locs);
  }

  o.profile_name = "no_such_profile";
  EXPECT_THROW(MakeParticipant(o), InputError);
  std::filesystem::remove(path);
}

// A stock-defaults profile in FASTRTPS_DEFAULT_PROFILES_FILE (builtin
// transports, multicast discovery) must not change the built-in default.
// Effective when this test runs in its own process (CTest), before Fast DDS
// has read its environment.
TEST(Participant, ProfilesEnvironmentDoesNotChangeDefault) {
  const std::string path =
      WriteFile("attractor_env_profile", R"(<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="env_default" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>true</useBuiltinTransports>
        <builtin>
          <metatrafficMulticastLocatorList>
            <locator><udpv4><address>239.255.0.1</address></udpv4></locator>
          </metatrafficMulticastLocatorList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
)");
  ASSERT_EQ(setenv("FASTRTPS_DEFAULT_PROFILES_FILE", path.c_str(), 1), 0);
  ASSERT_EQ(setenv("FASTDDS_DEFAULT_PROFILES_FILE", path.c_str(), 1), 0);
  auto a = MakeParticipant(Options("env-observer"));
  auto b = MakeParticipant(Options("env-observed"));
  const auto locs = DiscoveredLocators(*a, "env-observed");
  ASSERT_FALSE(locs.empty());
  for (const auto& l : locs) {
    EXPECT_FALSE(l.multicast) << Describe(locs);
    if (l.kind == PeerLocator::Kind::kUdpV4) {
      EXPECT_EQ(l.address, "127.0.0.1") << Describe(locs);
    }
  }
  // Whether Fast DDS read the file (it does when nothing created a participant
  // before in this process): its default participant QoS then has the multicast locator.
  const bool read = !eprosima::fastdds::dds::DomainParticipantFactory::get_instance()
                         ->get_default_participant_qos()
                         .wire_protocol()
                         .builtin.metatrafficMulticastLocatorList.empty();
  std::printf("Fast DDS read FASTRTPS_DEFAULT_PROFILES_FILE: %s\n", read ? "yes" : "no");
  unsetenv("FASTRTPS_DEFAULT_PROFILES_FILE");
  unsetenv("FASTDDS_DEFAULT_PROFILES_FILE");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace attractor::dds
