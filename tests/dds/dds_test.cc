// In-process DDS tests of common/dds: participants, envelope topics, QoS,
// validation, matching and the loopback-only default. Nothing leaves 127.0.0.1.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>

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

// A valid Trajectory envelope of the test's run, as EnvelopeWriter::Publish
// would write it (tests then break one thing and use PublishRaw).
Envelope TrajectoryEnvelope(std::uint64_t seq) {
  Envelope e;
  e.run_id(TestRunId());
  e.header().sender_id(9);
  e.header().sequence_number(seq);
  e.header().payload_kind(pb::PAYLOAD_KIND_TRAJECTORY);
  e.header().schema_version(SpecOf(pb::PAYLOAD_KIND_TRAJECTORY).schema_version);
  const std::string body = MakeTrajectory(seq, 3).SerializeAsString();
  e.body().assign(body.begin(), body.end());
  return e;
}

Envelope WithSchema(Envelope e, std::uint32_t version) {
  e.header().schema_version(version);
  return e;
}

Envelope WithRun(Envelope e, const std::string& run_id) {
  e.run_id(run_id);
  return e;
}

// Pops until `n` samples were accepted or rejected in all; the accepted ones.
std::vector<Received> Drain(EnvelopeReader& reader, std::uint64_t n) {
  std::vector<Received> out;
  const auto deadline = std::chrono::steady_clock::now() + seconds(10);
  while (reader.Accepted() + reader.RejectedTotal() < n &&
         std::chrono::steady_clock::now() < deadline)
    if (auto r = reader.WaitPop(milliseconds(50))) out.push_back(std::move(*r));
  return out;
}

// Reader options whose rejection log goes nowhere.
ReaderOptions Quiet() {
  ReaderOptions o;
  o.log = [](const std::string&) {};
  return o;
}

// Lines of `text` that contain `what`.
int CountLines(const std::string& text, const std::string& what) {
  int n = 0;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) n += line.find(what) != std::string::npos;
  return n;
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

// Matched writers by their participants' names, and samples by sender:
// what the learner reports as actors and foreign writers.
TEST(Topics, MatchedWritersAndReceivedSamplesByPeerName) {
  EXPECT_TRUE(IsActorParticipantName(ActorParticipantName(7)));
  EXPECT_EQ(ActorParticipantName(7), "attractor-actor-7");
  EXPECT_FALSE(IsActorParticipantName("attractor-actor-"));
  EXPECT_FALSE(IsActorParticipantName("attractor-actor-7x"));
  EXPECT_FALSE(IsActorParticipantName("third-party-client"));
  auto rp = MakeParticipant(Options("learner"));
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY, Quiet());
  auto ap = MakeParticipant(Options(ActorParticipantName(3)));
  auto cp = MakeParticipant(Options("third-party-client"));
  EnvelopeWriter actor(ap, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 3});
  EnvelopeWriter client(cp, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 4242});
  EnvelopeWriter client2(cp, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 4243});
  ASSERT_TRUE(reader.WaitForWriters(3, seconds(10)));
  const std::map<std::string, int> expected = {{"attractor-actor-3", 1}, {"third-party-client", 2}};
  EXPECT_EQ(reader.MatchedWritersByName(), expected);
  ASSERT_TRUE(actor.WaitForReaders(1, seconds(10)));
  ASSERT_TRUE(client.WaitForReaders(1, seconds(10)));
  ASSERT_TRUE(actor.Publish(0, MakeTrajectory(3, 10)));
  ASSERT_TRUE(actor.Publish(1, MakeTrajectory(3, 10)));
  ASSERT_TRUE(client.Publish(0, MakeTrajectory(4242, 10)));
  Envelope bad;  // rejected samples count too
  bad.run_id(rp->run_id());
  bad.header().payload_kind(static_cast<std::uint32_t>(pb::PAYLOAD_KIND_TRAJECTORY));
  bad.header().schema_version(99);
  ASSERT_TRUE(client.PublishRaw(bad));
  Drain(reader, 4);
  const std::map<std::string, std::uint64_t> received = {{"attractor-actor-3", 2},
                                                         {"third-party-client", 2}};
  EXPECT_EQ(reader.ReceivedPeers(), received);
  EXPECT_EQ(reader.Lost(), 0u);
  // Per writer: what was taken and the sequence range (the soak's accounting).
  ASSERT_TRUE(actor.Publish(5, MakeTrajectory(3, 10)));  // 2..4 never sent
  Drain(reader, 5);  // the total taken
  std::map<std::uint32_t, WriterSequences> by_sender;
  for (const WriterSequences& w : reader.Writers()) by_sender[w.sender_id] = w;
  ASSERT_EQ(by_sender.count(3), 1u);
  EXPECT_EQ(by_sender[3].name, "attractor-actor-3");
  EXPECT_EQ(by_sender[3].received, 3u);
  EXPECT_EQ(by_sender[3].first_sequence, 0u);
  EXPECT_EQ(by_sender[3].last_sequence, 5u);
  EXPECT_EQ(by_sender[3].writer, ap->guid_prefix());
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

// A reliable Trajectory reader that never takes and holds one sample (a
// stuck foreign program) matched next to the learner's: every write still
// returns at once and the learner's reader gets every sample, far more than
// the writer's history (KEEP_LAST; KEEP_ALL would block write
// kTrajectoryHistory + 1 for its 10 s and fail it).
TEST(Topics, StuckReaderDoesNotBlockTrajectoryWriter) {
  namespace fdds = eprosima::fastdds::dds;
  auto wp = MakeParticipant(Options(ActorParticipantName(1)));
  auto rp = MakeParticipant(Options("learner"));
  auto sp = MakeParticipant(Options("stuck-client"));
  fdds::SubscriberQos sub_qos;
  sub_qos.partition().push_back(sp->run_id().c_str());
  fdds::Subscriber* sub = sp->dds()->create_subscriber(sub_qos);
  ASSERT_NE(sub, nullptr);
  fdds::DataReaderQos qos;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  qos.resource_limits().max_samples = 1;
  qos.resource_limits().max_instances = 1;
  qos.resource_limits().max_samples_per_instance = 1;
  qos.resource_limits().allocated_samples = 1;
  fdds::DataReader* stuck = sub->create_datareader(sp->TopicFor(pb::PAYLOAD_KIND_TRAJECTORY), qos);
  ASSERT_NE(stuck, nullptr);
  EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 1});
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY);
  ASSERT_TRUE(writer.WaitForReaders(2, seconds(10)));
  ASSERT_TRUE(reader.WaitForWriters(1, seconds(10)));
  fdds::SubscriptionMatchedStatus matched;
  for (int i = 0; i < 200 && matched.current_count < 1; ++i) {
    stuck->get_subscription_matched_status(matched);
    std::this_thread::sleep_for(milliseconds(50));
  }
  ASSERT_EQ(matched.current_count, 1) << "the stuck reader did not match the writer";

  constexpr int kCount = 4 * kTrajectoryHistory;
  pb::Trajectory t = MakeTrajectory(0, 20);
  const auto start = std::chrono::steady_clock::now();
  double slowest = 0.0;
  for (int i = 0; i < kCount; ++i) {
    t.set_seed(static_cast<std::uint64_t>(i));
    const auto before = std::chrono::steady_clock::now();
    ASSERT_TRUE(writer.Publish(static_cast<std::uint64_t>(i), t)) << "write " << i << " failed";
    slowest = std::max(
        slowest, std::chrono::duration<double>(std::chrono::steady_clock::now() - before).count());
  }
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%d writes beside a stuck reader in %.3f s, the slowest %.4f s\n", kCount, took,
              slowest);
  int next = 0;
  while (next < kCount) {
    auto got = reader.WaitPop(seconds(10));
    if (!got) break;
    EXPECT_EQ(got->As<pb::Trajectory>().seed(), static_cast<std::uint64_t>(next));
    ++next;
  }
  EXPECT_EQ(next, kCount);
  EXPECT_EQ(reader.Lost(), 0u);
  sub->delete_datareader(stuck);
  sp->dds()->delete_subscriber(sub);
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
  const auto good = TrajectoryEnvelope;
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
  EXPECT_EQ(reader.RejectedPeers(), (std::map<std::string, std::uint64_t>{{"rogue", 6}}));

  // Publish refuses a body of the wrong message type.
  EXPECT_THROW(writer.Publish(1, MakePolicy(1, 1)), std::invalid_argument);
}

// A peer with another schema version is named in LastRejection and
// RejectedPeers (from discovery: the writer GUID prefix of each sample);
// samples of a good peer still arrive and name nobody.
TEST(Topics, RejectionNamesPeerWithOtherSchema) {
  auto rogue_p = MakeParticipant(Options("rogue-7"));
  auto actor_p = MakeParticipant(Options("attractor-actor-3"));
  auto rp = MakeParticipant(Options("learner"));
  EnvelopeWriter rogue(rogue_p, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 7});
  EnvelopeWriter actor(actor_p, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = 3});
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY, Quiet());
  WaitMatched(rogue, reader);
  ASSERT_TRUE(reader.WaitForWriters(2, seconds(10)));
  ASSERT_TRUE(actor.WaitForReaders(1, seconds(10)));

  for (std::uint64_t i = 1; i <= 3; ++i)
    ASSERT_TRUE(rogue.PublishRaw(WithSchema(TrajectoryEnvelope(i), 9)));
  ASSERT_TRUE(actor.Publish(4, MakeTrajectory(4, 3)));
  const auto got = Drain(reader, 4);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].envelope.header().sender_id(), 3u);
  EXPECT_EQ(reader.Rejected(RejectReason::kWrongSchema), 3u);
  EXPECT_EQ(reader.LastRejection(),
            "from 'rogue-7': wrong schema version 9 of attractor/Trajectory (ours 1)");
  EXPECT_EQ(reader.RejectedPeers(), (std::map<std::string, std::uint64_t>{{"rogue-7", 3}}));
}

// The one-line log: once per (peer, reason), however many samples; to stderr
// by default.
TEST(Topics, RejectionLoggedOncePerPeerAndReason) {
  auto a_p = MakeParticipant(Options("rogue-a"));
  auto b_p = MakeParticipant(Options("rogue-b"));
  auto rp = MakeParticipant(Options("learner"));
  EnvelopeWriter a(a_p, pb::PAYLOAD_KIND_TRAJECTORY);
  EnvelopeWriter b(b_p, pb::PAYLOAD_KIND_TRAJECTORY);
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY);
  WaitMatched(a, reader);
  ASSERT_TRUE(reader.WaitForWriters(2, seconds(10)));
  ASSERT_TRUE(b.WaitForReaders(1, seconds(10)));

  const std::string other_run = TestRunId() + ".other";
  for (std::uint64_t i = 0; i < 10; ++i) {
    ASSERT_TRUE(a.PublishRaw(WithSchema(TrajectoryEnvelope(i), 9)));
    ASSERT_TRUE(a.PublishRaw(WithRun(TrajectoryEnvelope(i), other_run)));
    ASSERT_TRUE(b.PublishRaw(WithSchema(TrajectoryEnvelope(i), 2)));
  }
  testing::internal::CaptureStderr();
  const auto got = Drain(reader, 30);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(reader.RejectedTotal(), 30u);
  EXPECT_EQ(reader.RejectedPeers(),
            (std::map<std::string, std::uint64_t>{{"rogue-a", 20}, {"rogue-b", 10}}));
  EXPECT_EQ(CountLines(err, "attractor-dds: "), 3) << err;
  EXPECT_EQ(CountLines(err,
                       "attractor-dds: ignoring samples from peer 'rogue-a' on "
                       "attractor/Trajectory: wrong schema version 9 (ours 1)"),
            1)
      << err;
  EXPECT_EQ(CountLines(err,
                       "attractor-dds: ignoring samples from peer 'rogue-a' on "
                       "attractor/Trajectory: wrong run id '" +
                           other_run + "' (ours '" + TestRunId() + "')"),
            1)
      << err;
  EXPECT_EQ(CountLines(err,
                       "attractor-dds: ignoring samples from peer 'rogue-b' on "
                       "attractor/Trajectory: wrong schema version 2 (ours 1)"),
            1)
      << err;

  // More of the same: counted, not logged again.
  testing::internal::CaptureStderr();
  ASSERT_TRUE(a.PublishRaw(WithSchema(TrajectoryEnvelope(99), 9)));
  Drain(reader, 31);
  EXPECT_EQ(CountLines(testing::internal::GetCapturedStderr(), "attractor-dds: "), 0);
  EXPECT_EQ(reader.RejectedPeers().at("rogue-a"), 21u);
}

// ReaderOptions::log takes the lines instead of stderr.
TEST(Topics, RejectionLogSinkIsInjectable) {
  auto wp = MakeParticipant(Options("rogue-sink"));
  auto rp = MakeParticipant(Options("learner"));
  EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_TRAJECTORY);
  std::vector<std::string> lines;  // the sink runs on this (the consumer's) thread
  ReaderOptions ro;
  ro.log = [&lines](const std::string& line) { lines.push_back(line); };
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY, ro);
  WaitMatched(writer, reader);
  for (std::uint64_t i = 0; i < 5; ++i) {
    Envelope e = TrajectoryEnvelope(i);
    e.body().assign(64, 0xff);
    ASSERT_TRUE(writer.PublishRaw(e));
  }
  testing::internal::CaptureStderr();
  Drain(reader, 5);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(CountLines(err, "attractor-dds: "), 0) << err;
  EXPECT_EQ(reader.Rejected(RejectReason::kBadBody), 5u);
  EXPECT_EQ(lines,
            (std::vector<std::string>{"attractor-dds: ignoring samples from peer 'rogue-sink' on "
                                      "attractor/Trajectory: body does not parse (not a valid "
                                      "attractor.pb.Trajectory)"}));
}

// A peer without a name shows as its GUID prefix; a writer of the reader's
// own participant by that participant's name.
TEST(Topics, UnnamedPeerShowsAsGuidPrefixAndOwnParticipantByName) {
  auto unnamed = MakeParticipant(Options(""));
  auto rp = MakeParticipant(Options("learner"));
  EXPECT_EQ(rp->name(), "learner");
  EXPECT_EQ(rp->PeerName(rp->guid_prefix()), "learner");
  EXPECT_EQ(rp->PeerName("00.00.00.00.00.00.00.00.00.00.00.00"), "");
  EnvelopeWriter stranger(unnamed, pb::PAYLOAD_KIND_TRAJECTORY);
  EnvelopeWriter own(rp, pb::PAYLOAD_KIND_TRAJECTORY);
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY, Quiet());
  ASSERT_TRUE(reader.WaitForWriters(2, seconds(10)));
  ASSERT_TRUE(stranger.WaitForReaders(1, seconds(10)));
  ASSERT_TRUE(own.WaitForReaders(1, seconds(10)));
  ASSERT_EQ(unnamed->guid_prefix().size(), 35u);  // 12 hex bytes joined by '.'
  EXPECT_NE(unnamed->guid_prefix(), rp->guid_prefix());

  ASSERT_TRUE(stranger.PublishRaw(WithSchema(TrajectoryEnvelope(1), 5)));
  ASSERT_TRUE(own.PublishRaw(WithSchema(TrajectoryEnvelope(2), 5)));
  Drain(reader, 2);
  EXPECT_EQ(reader.RejectedPeers(),
            (std::map<std::string, std::uint64_t>{{unnamed->guid_prefix(), 1}, {"learner", 1}}));
}

// The defect of a trajectory the rogue tool sent that passed the envelope
// checks: "nan", "sizes", "bound", or "" (none found: the system kind, told
// apart by its parameters).
std::string DefectOf(const pb::Trajectory& t) {
  const double bound = t.episode().bound();
  bool nan = false, sizes = t.final_observation_size() != 3, outside = false, paid = false;
  const bool reached = t.reached_target();
  for (int k = 0; k < t.steps_size(); ++k) {
    const pb::Step& s = t.steps(k);
    for (double v : s.observation()) nan |= std::isnan(v);
    nan |= std::isnan(s.action()) || std::isnan(s.reward());
    sizes |= s.observation_size() != 3;  // Duffing: [x, v, phi]
    outside |= std::abs(s.action()) > bound;
    // A reward other than -|a| dt (the last step of a claimed success aside).
    const bool last_of_success = reached && k + 1 == t.steps_size();
    paid |= !std::isnan(s.reward()) && !last_of_success &&
            std::abs(s.reward() + std::abs(s.action()) * t.episode().dt()) > 1e-9;
  }
  if (nan + sizes + outside + paid + reached > 1) return "several";
  return nan       ? "nan"
         : sizes   ? "sizes"
         : outside ? "bound"
         : paid    ? "reward"
         : reached ? "reached"
                   : "";
}

// The test tool attractor-rogue (tests/dds/rogue_publisher.cc), run as a
// child process: the reader rejects its schema, run and body samples with
// the right reasons under its participant name; its nan, sizes, bound,
// system, reward and reached samples pass the envelope checks (they are for
// the learner's validation hook) and each carries exactly its one defect.
TEST(RogueTool, ReaderRejectsSchemaRunAndBodyByPeerName) {
  auto rp = MakeParticipant(Options("learner"));
  std::vector<std::string> lines;
  ReaderOptions ro;
  ro.log = [&lines](const std::string& line) { lines.push_back(line); };
  EnvelopeReader reader(rp, pb::PAYLOAD_KIND_TRAJECTORY, ro);
  const std::string command = std::string(ATTRACTOR_ROGUE) + " --run-id '" + TestRunId() +
                              "' --dds-domain " + std::to_string(TestDomain()) +
                              " --seconds 20 --count 18 --rate 200 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr) << command;
  std::string out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, pipe) != nullptr) out += buf;
  const int status = pclose(pipe);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << command << "\n" << out;
  EXPECT_NE(out.find("attractor-rogue: sent nan=2 sizes=2 bound=2 run=2 schema=2 body=2 "
                     "system=2 reward=2 reached=2 total=18"),
            std::string::npos)
      << out;

  const auto got = Drain(reader, 18);
  EXPECT_EQ(reader.Rejected(RejectReason::kWrongSchema), 2u);
  EXPECT_EQ(reader.Rejected(RejectReason::kWrongRun), 2u);
  EXPECT_EQ(reader.Rejected(RejectReason::kBadBody), 2u);
  EXPECT_EQ(reader.RejectedTotal(), 6u);
  EXPECT_EQ(reader.RejectedPeers(), (std::map<std::string, std::uint64_t>{{"rogue-publisher", 6}}));
  EXPECT_EQ(reader.LastRejection().rfind("from 'rogue-publisher': ", 0), 0u)
      << reader.LastRejection();
  EXPECT_EQ(lines.size(), 3u);  // one per reason
  for (const std::string& line : lines)
    EXPECT_EQ(line.rfind("attractor-dds: ignoring samples from peer 'rogue-publisher' on "
                         "attractor/Trajectory: ",
                         0),
              0u)
        << line;

  ASSERT_EQ(got.size(), 12u);
  std::map<std::string, int> defects;
  std::map<double, int> first_param;  // the system kind changes params(0)
  for (const Received& r : got) {
    const auto& t = r.As<pb::Trajectory>();
    EXPECT_EQ(t.system().name(), "duffing");
    ASSERT_GT(t.system().params_size(), 0);
    ++defects[DefectOf(t)];
    ++first_param[t.system().params(0).value()];
  }
  EXPECT_EQ(defects,
            (std::map<std::string, int>{
                {"", 2}, {"bound", 2}, {"nan", 2}, {"sizes", 2}, {"reward", 2}, {"reached", 2}}));
  ASSERT_EQ(first_param.size(), 2u);
  EXPECT_EQ(std::min(first_param.begin()->second, first_param.rbegin()->second), 2);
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

// (e) A default participant announces only UDPv4 127.0.0.1 locators (no
// shared memory, no multicast), for discovery and for user data.
TEST(Participant, DefaultAnnouncesLoopbackUdpOnly) {
  auto a = MakeParticipant(Options("observer"));
  auto b = MakeParticipant(Options("observed"));
  const auto locs = DiscoveredLocators(*a, "observed");
  ASSERT_FALSE(locs.empty());
  bool meta_udp = false, data_udp = false;
  for (const auto& l : locs) {
    EXPECT_FALSE(l.multicast) << Describe(locs);
    EXPECT_EQ(l.kind, PeerLocator::Kind::kUdpV4) << Describe(locs);
    EXPECT_EQ(l.address, "127.0.0.1") << Describe(locs);
    meta_udp |= l.metatraffic;
    data_udp |= !l.metatraffic;
  }
  EXPECT_TRUE(meta_udp) << Describe(locs);
  EXPECT_TRUE(data_udp) << Describe(locs);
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
  // Fast DDS read the file (it does when nothing created a participant before
  // in this process; ctest runs each test in its own): its default
  // participant QoS then has the multicast locator. Without that this test
  // would prove nothing.
  const bool read = !eprosima::fastdds::dds::DomainParticipantFactory::get_instance()
                         ->get_default_participant_qos()
                         .wire_protocol()
                         .builtin.metatrafficMulticastLocatorList.empty();
  ASSERT_TRUE(read) << "Fast DDS did not read FASTRTPS_DEFAULT_PROFILES_FILE: run this test in a "
                       "process of its own (as ctest does)";
  auto b = MakeParticipant(Options("env-observed"));
  const auto locs = DiscoveredLocators(*a, "env-observed");
  ASSERT_FALSE(locs.empty());
  for (const auto& l : locs) {
    EXPECT_FALSE(l.multicast) << Describe(locs);
    if (l.kind == PeerLocator::Kind::kUdpV4) {
      EXPECT_EQ(l.address, "127.0.0.1") << Describe(locs);
    }
  }
  unsetenv("FASTRTPS_DEFAULT_PROFILES_FILE");
  unsetenv("FASTDDS_DEFAULT_PROFILES_FILE");
  std::filesystem::remove(path);
}

// --dds-discovery-server / --dds-interface bad input: one clear InputError
// before any participant exists (no DNS lookup for these addresses); the
// parsed servers carry Fast DDS 2.9's default prefixes of ids 0 and 1.
TEST(Participant, DiscoveryServerBadInputRejected) {
  const auto servers = ParseDiscoveryServers("10.77.0.1:11811,10.77.0.9:11812");
  ASSERT_EQ(servers.size(), 2u);
  EXPECT_EQ(servers[0].address, "10.77.0.1");
  EXPECT_EQ(servers[0].port, 11811);
  EXPECT_EQ(servers[0].guid_prefix, "44.53.00.5f.45.50.52.4f.53.49.4d.41");
  EXPECT_EQ(servers[1].id, 1);
  EXPECT_EQ(servers[1].guid_prefix, "44.53.01.5f.45.50.52.4f.53.49.4d.41");

  for (const char* bad :
       {"", "10.77.0.1", "10.77.0.1:", "10.77.0.1:0", "10.77.0.1:70000", "10.77.0.1:port",
        "999.1.2.3:11811", ":11811", "10.77.0.1:11811,", "1.2.3.4:1,1.2.3.5:2,1.2.3.6:3"}) {
    ParticipantOptions o = Options("ds-bad");
    o.discovery_servers = bad;
    o.interface_address = "127.0.0.1";
    o.insecure = true;
    if (*bad == '\0') {
      EXPECT_THROW(ParseDiscoveryServers(bad), InputError);
      continue;
    }
    try {
      MakeParticipant(o);
      ADD_FAILURE() << "accepted --dds-discovery-server '" << bad << "'";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
      EXPECT_NE(what.find("discovery"), std::string::npos) << what;
    }
  }

  ParticipantOptions no_interface = Options("ds-no-interface");
  no_interface.discovery_servers = "127.0.0.1:11811";
  try {
    MakeParticipant(no_interface);
    ADD_FAILURE() << "a discovery server without --dds-interface was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--dds-interface"), std::string::npos) << e.what();
  }
  ParticipantOptions interface_only = Options("ds-interface-only");
  interface_only.interface_address = "127.0.0.1";
  EXPECT_THROW(MakeParticipant(interface_only), InputError);
  ParticipantOptions not_local = Options("ds-not-local");
  not_local.discovery_servers = "127.0.0.1:11811";
  not_local.interface_address = "192.0.2.77";  // TEST-NET-1, never an address of this host
  EXPECT_THROW(MakeParticipant(not_local), InputError);
  ParticipantOptions with_profile = Options("ds-profile");
  with_profile.discovery_servers = "127.0.0.1:11811";
  with_profile.interface_address = "127.0.0.1";
  with_profile.profile_file = "/nonexistent.xml";
  EXPECT_THROW(MakeParticipant(with_profile), InputError);

  // Without the new options the description is the loopback default's.
  auto p = MakeParticipant(Options("ds-default"));
  EXPECT_EQ(p->discovery(), DescribeDiscovery(Options("ds-default")));
  EXPECT_NE(p->discovery().find("loopback-only"), std::string::npos) << p->discovery();
  EXPECT_EQ(p->DiscoveryStatus(), p->discovery());
}

// A discovery-server client whose server does not answer (nobody listens on
// that loopback port; the client's only transport is UDPv4 on 127.0.0.1):
// the participant exists and its status names the silent server, for the
// executables' idle-timeout messages.
TEST(Participant, DiscoveryServerClientNamesSilentServer) {
  ParticipantOptions o = Options("ds-client");
  o.discovery_servers = "127.0.0.1:" + std::to_string(20000 + getpid() % 20000);
  o.interface_address = "127.0.0.1";
  o.insecure = true;
  auto p = MakeParticipant(o);
  EXPECT_EQ(p->discovery(), "client of discovery server " + o.discovery_servers +
                                " (id 0) over UDPv4 on 127.0.0.1");
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(p->DiscoveryStatus(),
            p->discovery() + "; not answering: " + o.discovery_servers + " (id 0)");
}

// Multi-host without credentials is refused unless --dds-insecure; a
// discovery-server run cannot be secured (Fast DDS 2.9); --dds-peers parses
// dotted IPv4 lists only. Each refusal is one line, before any entity exists.
TEST(Participant, MultiHostNeedsCredentialsOrInsecure) {
  auto refusal = [](const ParticipantOptions& o) -> std::string {
    try {
      CheckParticipantOptions(o);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  ParticipantOptions ds = Options("mh-ds");
  ds.discovery_servers = "127.0.0.1:11811";
  ds.interface_address = "127.0.0.1";
  EXPECT_NE(refusal(ds).find("--dds-insecure"), std::string::npos) << refusal(ds);
  ds.insecure = true;
  EXPECT_EQ(refusal(ds), "");
  ds.insecure = false;
  ds.security_dir = "/nonexistent-creds";
  ds.identity = "learner";
  EXPECT_NE(refusal(ds).find("cannot secure a discovery server"), std::string::npos) << refusal(ds);
  ds.insecure = true;
  EXPECT_NE(refusal(ds).find("not both"), std::string::npos) << refusal(ds);

  ParticipantOptions peers = Options("mh-peers");
  peers.peers = "127.0.0.1";
  peers.interface_address = "127.0.0.1";
  EXPECT_NE(refusal(peers).find("without credentials"), std::string::npos) << refusal(peers);
  peers.insecure = true;
  EXPECT_EQ(refusal(peers), "");
  peers.discovery_servers = "127.0.0.1:11811";
  EXPECT_NE(refusal(peers).find("not both"), std::string::npos) << refusal(peers);
  ParticipantOptions no_interface = Options("mh-peers-no-interface");
  no_interface.peers = "127.0.0.1";
  no_interface.insecure = true;
  EXPECT_NE(refusal(no_interface).find("--dds-interface"), std::string::npos);
  for (const ParticipantOptions& o : {ds, peers, no_interface})
    EXPECT_EQ(refusal(o).find('\n'), std::string::npos) << refusal(o);

  EXPECT_EQ(ParsePeers("10.77.0.2,10.77.0.3"),
            (std::vector<std::string>{"10.77.0.2", "10.77.0.3"}));
  for (const char* bad : {"", ",", "10.77.0.2,", "10.77.0.2,10.77.0.2", "host.example", "999.1.1.1",
                          "10.77.0.2;10.77.0.3"}) {
    try {
      ParsePeers(bad);
      ADD_FAILURE() << "accepted --dds-peers '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--dds-peers"), std::string::npos) << e.what();
    }
  }
}

// A secured-capable peers participant: simple discovery by unicast on the
// interface only (no multicast locator), described as such.
TEST(Participant, PeersParticipantIsUnicastOnly) {
  ParticipantOptions o = Options("peers");
  o.peers = "127.0.0.1";
  o.interface_address = "127.0.0.1";
  o.insecure = true;
  auto p = MakeParticipant(o);
  EXPECT_EQ(p->discovery(), "simple discovery with peers 127.0.0.1 over UDPv4 on 127.0.0.1");
}

}  // namespace
}  // namespace attractor::dds
