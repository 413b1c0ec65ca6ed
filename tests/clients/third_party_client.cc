// A third-party DDS client of an attractor run, written the way a user would
// write one (DESIGN.md "Talking to a run from your own program"): the Envelope
// types come from this directory's own `fastddsgen -cs idl/attractor.idl`,
// the bodies are decoded with libprotobuf and the generated attractor.pb.h;
// the project's DDS library (common/dds) is not used. Every DDS entity comes
// from the shipped loopback-only profile (deploy/dds/client-profile.xml,
// partition already set to the run id), loaded before the participant exists.
//
//   third-party-client PROFILE DOMAIN RUN_ID MALFORMED TIMEOUT_SECONDS
// (PROFILE "-": the profile comes from FASTRTPS_DEFAULT_PROFILES_FILE.)
//
// It reads attractor/Policy until the final snapshot (or the timeout) and
// checks every sample: header payload_kind 1 and schema version 1, the run id,
// a body that parses as attractor.pb.PolicySnapshot with an actor network
// whose values fit its layer sizes. Once the learner's Trajectory reader has
// matched it publishes MALFORMED envelopes on attractor/Trajectory (right
// header and run id, a body that is not a Trajectory) and waits for their
// acknowledgment. It prints one line per topic, the trajectory line as soon
// as the acknowledgment came (or at the end if nothing was sent), e.g.
//   trajectory malformed_sent=5 acknowledged=1
//   policy samples=9 bad=0 final=1 first_version=0 last_version=8 kind=1 schema=1 body_bytes=18209 layers=3,64,64,1 values=4481
// Exit status: 0 when at least one good policy, the final one, no bad one
// arrived and every malformed sample was acknowledged; 1 otherwise; 2 on bad
// arguments or DDS setup errors.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "attractor.h"              // fastddsgen -cs: attractor::dds::Envelope
#include "attractor.pb.h"           // protoc: attractor::pb::PolicySnapshot
#include "attractorPubSubTypes.h"   // fastddsgen -cs: attractor::dds::EnvelopePubSubType

namespace fdds = eprosima::fastdds::dds;

namespace {

constexpr std::uint32_t kPayloadPolicy = 1;      // attractor.pb.PayloadKind
constexpr std::uint32_t kPayloadTrajectory = 2;
constexpr std::uint32_t kSchemaVersion = 1;      // every topic's schema version

int SetupError(const std::string& what) {
  std::fprintf(stderr, "third-party-client: %s\n", what.c_str());
  return 2;
}

// The number of values an "mlp" network of these layer sizes holds (W and b per layer).
std::size_t MlpValueCount(const attractor::pb::NetworkParams& net) {
  std::size_t n = 0;
  for (int i = 1; i < net.layer_sizes_size(); ++i)
    n += static_cast<std::size_t>(net.layer_sizes(i)) * (net.layer_sizes(i - 1) + 1);
  return n;
}

std::string Join(const attractor::pb::NetworkParams& net) {
  std::string s;
  for (int i = 0; i < net.layer_sizes_size(); ++i)
    s += (i ? "," : "") + std::to_string(net.layer_sizes(i));
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 6)
    return SetupError("usage: third-party-client PROFILE DOMAIN RUN_ID MALFORMED TIMEOUT_SECONDS");
  const std::string profile = argv[1];
  const int domain = std::atoi(argv[2]);
  const std::string run_id = argv[3];
  const int malformed = std::atoi(argv[4]);
  const double timeout_seconds = std::atof(argv[5]);

  // The profile first: no participant may exist with Fast DDS's multicast
  // defaults. PROFILE "-": Fast DDS loaded it from FASTRTPS_DEFAULT_PROFILES_FILE.
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (profile != "-" && factory->load_XML_profiles_file(profile) != ReturnCode_t::RETCODE_OK)
    return SetupError("cannot load profile " + profile);
  fdds::DomainParticipant* participant =
      factory->create_participant_with_profile(domain, "attractor_client");
  if (participant == nullptr) return SetupError("no participant from profile attractor_client");

  // The one type of every topic, registered under its IDL name attractor::dds::Envelope.
  fdds::TypeSupport type(new attractor::dds::EnvelopePubSubType());
  if (type.register_type(participant) != ReturnCode_t::RETCODE_OK)
    return SetupError("cannot register the Envelope type");
  fdds::Topic* policy_topic =
      participant->create_topic("attractor/Policy", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* trajectory_topic = participant->create_topic(
      "attractor/Trajectory", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (policy_topic == nullptr || trajectory_topic == nullptr)
    return SetupError("cannot create the topics");

  // Reader and writer with the profile's QoS and partition.
  fdds::Subscriber* subscriber = participant->create_subscriber_with_profile("attractor_policy_reader");
  fdds::Publisher* publisher = participant->create_publisher_with_profile("attractor_trajectory_writer");
  if (subscriber == nullptr || publisher == nullptr)
    return SetupError("cannot create subscriber/publisher from the profile");
  fdds::DataReader* policy_reader =
      subscriber->create_datareader_with_profile(policy_topic, "attractor_policy_reader");
  fdds::DataWriter* trajectory_writer =
      publisher->create_datawriter_with_profile(trajectory_topic, "attractor_trajectory_writer");
  if (policy_reader == nullptr || trajectory_writer == nullptr)
    return SetupError("cannot create reader/writer from the profile");

  int samples = 0, bad = 0, sent = 0;
  bool final_seen = false, acknowledged = malformed == 0;
  std::uint64_t first_version = 0, last_version = 0;
  std::size_t body_bytes = 0;
  std::string layers, first_bad;
  int value_count = 0;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<long long>(timeout_seconds * 1000));
  while (!(final_seen && acknowledged) && std::chrono::steady_clock::now() < deadline) {
    // Malformed Trajectory envelopes, once the learner's reader matched.
    fdds::PublicationMatchedStatus matched;
    trajectory_writer->get_publication_matched_status(matched);
    if (sent < malformed && matched.current_count > 0) {
      for (; sent < malformed; ++sent) {
        attractor::dds::Envelope env;
        env.run_id(run_id);
        env.header().sender_id(4242);
        env.header().sequence_number(static_cast<std::uint64_t>(sent));
        env.header().payload_kind(kPayloadTrajectory);
        env.header().schema_version(kSchemaVersion);
        env.body() = {0x0a, 0x7f};  // field 1, 127 bytes long, then nothing: no Trajectory
        if (!trajectory_writer->write(&env)) return SetupError("a Trajectory write failed");
      }
      acknowledged = trajectory_writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10)) ==
                     ReturnCode_t::RETCODE_OK;
      // At once: the test starts the actors only after this line.
      std::printf("trajectory malformed_sent=%d acknowledged=%d\n", sent, acknowledged ? 1 : 0);
      std::fflush(stdout);
    }

    // Every Policy sample: header, run id, body.
    if (!policy_reader->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 200000000)))
      continue;
    attractor::dds::Envelope env;
    fdds::SampleInfo info;
    while (policy_reader->take_next_sample(&env, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      attractor::pb::PolicySnapshot snapshot;
      std::string why;
      if (env.header().payload_kind() != kPayloadPolicy) {
        why = "payload_kind " + std::to_string(env.header().payload_kind());
      } else if (env.header().schema_version() != kSchemaVersion) {
        why = "schema_version " + std::to_string(env.header().schema_version());
      } else if (env.run_id() != run_id) {
        why = "run id " + env.run_id();
      } else if (!snapshot.ParseFromArray(env.body().data(), static_cast<int>(env.body().size()))) {
        why = "body is not a PolicySnapshot";
      } else if (snapshot.actor().layer_sizes_size() < 2 ||
                 static_cast<std::size_t>(snapshot.actor().values_size()) !=
                     MlpValueCount(snapshot.actor())) {
        why = "actor network " + Join(snapshot.actor()) + " with " +
              std::to_string(snapshot.actor().values_size()) + " values";
      } else if (snapshot.version() != env.header().sequence_number()) {
        why = "version " + std::to_string(snapshot.version()) + " != sequence number";
      }
      if (!why.empty()) {
        if (bad++ == 0) first_bad = why;
        continue;
      }
      if (samples++ == 0) first_version = snapshot.version();
      last_version = snapshot.version();
      body_bytes = env.body().size();
      layers = Join(snapshot.actor());
      value_count = snapshot.actor().values_size();
      final_seen = final_seen || snapshot.final();
    }
  }

  std::printf("policy samples=%d bad=%d final=%d first_version=%llu last_version=%llu kind=%u "
              "schema=%u body_bytes=%zu layers=%s values=%d\n",
              samples, bad, final_seen ? 1 : 0, static_cast<unsigned long long>(first_version),
              static_cast<unsigned long long>(last_version), kPayloadPolicy, kSchemaVersion,
              body_bytes, layers.empty() ? "-" : layers.c_str(), value_count);
  if (sent == 0) std::printf("trajectory malformed_sent=0 acknowledged=%d\n", acknowledged ? 1 : 0);
  std::fflush(stdout);
  if (bad > 0) std::fprintf(stderr, "third-party-client: bad policy sample: %s\n", first_bad.c_str());

  participant->delete_contained_entities();
  factory->delete_participant(participant);
  const bool ok = samples > 0 && bad == 0 && final_seen && sent == malformed && acknowledged;
  if (!ok) std::fprintf(stderr, "third-party-client: incomplete before the %.0f s timeout\n", timeout_seconds);
  return ok ? 0 : 1;
}
