// A stuck third-party Trajectory reader (issue #21): a client written the way
// tests/clients/third_party_client.cc is (its own fastddsgen types, the shipped
// loopback-only profile), whose reader of attractor/Trajectory is reliable
// and never takes a sample. It overrides the profile's history with KEEP_ALL
// and room for one sample, so once it holds one it acknowledges nothing more:
// what a reader that hangs, or a slow program, does to a reliable writer.
//
//   stuck-trajectory-reader PROFILE DOMAIN SECONDS
// (PROFILE "-": the profile comes from FASTRTPS_DEFAULT_PROFILES_FILE.)
//
// It prints "matched writers=N" at once whenever the number of matched
// Trajectory writers changes, and after SECONDS "stuck reader: max_writers=N"
// (the test may also SIGSTOP it: a frozen process). Exit status: 0; 2 on bad
// arguments or DDS setup errors.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "attractor.h"             // fastddsgen -cs: attractor::dds::Envelope
#include "attractorPubSubTypes.h"  // fastddsgen -cs: attractor::dds::EnvelopePubSubType

namespace fdds = eprosima::fastdds::dds;

namespace {

int SetupError(const std::string& what) {
  std::fprintf(stderr, "stuck-trajectory-reader: %s\n", what.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) return SetupError("usage: stuck-trajectory-reader PROFILE DOMAIN SECONDS");
  const std::string profile = argv[1];
  const int domain = std::atoi(argv[2]);
  const double seconds = std::atof(argv[3]);

  // The profile before any participant: none may exist with Fast DDS's multicast defaults.
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (profile != "-" && factory->load_XML_profiles_file(profile) != ReturnCode_t::RETCODE_OK)
    return SetupError("cannot load profile " + profile);
  fdds::DomainParticipant* participant =
      factory->create_participant_with_profile(domain, "attractor_client");
  if (participant == nullptr) return SetupError("no participant from profile attractor_client");
  fdds::TypeSupport type(new attractor::dds::EnvelopePubSubType());
  if (type.register_type(participant) != ReturnCode_t::RETCODE_OK)
    return SetupError("cannot register the Envelope type");
  fdds::Topic* topic = participant->create_topic("attractor/Trajectory", type.get_type_name(),
                                                 fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* subscriber =
      topic ? participant->create_subscriber_with_profile("attractor_trajectory_reader") : nullptr;
  if (subscriber == nullptr) return SetupError("cannot create the topic or the subscriber");

  // The profile's reader (reliable, the run's partition), holding one sample at most.
  fdds::DataReaderQos qos;
  if (subscriber->get_datareader_qos_from_profile("attractor_trajectory_reader", qos) !=
      ReturnCode_t::RETCODE_OK)
    return SetupError("no data_reader profile attractor_trajectory_reader");
  qos.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  qos.resource_limits().max_samples = 1;
  qos.resource_limits().max_instances = 1;
  qos.resource_limits().max_samples_per_instance = 1;
  qos.resource_limits().allocated_samples = 1;
  fdds::DataReader* reader = subscriber->create_datareader(topic, qos);
  if (reader == nullptr) return SetupError("cannot create the stuck reader");

  // Never take; report the matched writers.
  int matched = 0, max_writers = 0;
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::milliseconds(static_cast<long long>(seconds * 1000));
  while (std::chrono::steady_clock::now() < end) {
    fdds::SubscriptionMatchedStatus status;
    reader->get_subscription_matched_status(status);
    if (status.current_count != matched) {
      matched = status.current_count;
      if (matched > max_writers) max_writers = matched;
      std::printf("matched writers=%d\n", matched);
      std::fflush(stdout);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::printf("stuck reader: max_writers=%d\n", max_writers);
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return 0;
}
