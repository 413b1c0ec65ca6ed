// DDS participants: the one place the project creates Fast DDS participants.
//
// Default (no profile file): loopback only, built into the binary (DESIGN §4):
// builtin transports off; a shared-memory transport plus a UDPv4 transport
// whitelisted to 127.0.0.1; metatraffic unicast and initial peers at
// 127.0.0.1; no multicast locator at all. The QoS is set explicitly, so
// FASTRTPS_DEFAULT_PROFILES_FILE / FASTDDS_DEFAULT_PROFILES_FILE cannot change
// it; ROS_DISCOVERY_SERVER (which would turn a default participant into a
// discovery-server client) is refused. With a profile file the named
// participant profile of that file is used as it is (multi-host runs).
//
// Peers: a DomainParticipantListener records every participant discovery
// reports (name, GUID prefix, locators; Fast DDS calls it on its own thread);
// Peers() and PeerName() read that record, so an EnvelopeReader can name the
// participant a sample came from (its writer's GUID prefix, SampleInfo).
//
// Ownership: MakeParticipant returns a shared_ptr; writers and readers
// (common/dds/topics.h) hold it, so a participant outlives its endpoints.
// Thread safety: all methods may be called from any thread.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "attractor.pb.h"

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Topic;
}  // namespace eprosima::fastdds::dds

namespace attractor::dds {

// Conventional participant profile name in project XML profiles (deploy/).
inline constexpr char kDefaultProfileName[] = "attractor_participant";

struct ParticipantOptions {
  std::uint32_t domain_id = 0;  // Fast DDS accepts 0..232 with its default ports
  std::string run_id;           // DDS partition of every endpoint; must not be empty
  std::string profile_file;     // empty: the built-in loopback QoS
  std::string profile_name = kDefaultProfileName;  // participant profile in profile_file
  std::string name = "attractor";                  // participant name seen by peers
  std::uint32_t shm_segment_bytes = 4u << 20;      // shared-memory segment per participant
  // Participants per host the initial peer 127.0.0.1 reaches (ports of
  // participant ids 0..max_local_participants-1).
  std::uint32_t max_local_participants = 32;
};

// A locator a discovered participant announced.
struct PeerLocator {
  enum class Kind { kUdpV4, kUdpV6, kTcpV4, kTcpV6, kShm, kOther };
  Kind kind = Kind::kOther;
  std::string address;  // dotted IPv4 for UDPv4/TCPv4; else Fast DDS's text form
  std::uint32_t port = 0;
  bool multicast = false;    // announced in a multicast list (or a multicast address)
  bool metatraffic = false;  // discovery traffic (else user data)
};

// The 12 bytes of an RTPS GUID prefix (one per participant).
using GuidPrefix = std::array<std::uint8_t, 12>;
// Fast DDS's text form of a GUID prefix: 12 two-digit hex bytes joined by '.'.
std::string GuidPrefixText(const GuidPrefix& prefix);

// A participant seen by discovery.
struct DiscoveredPeer {
  std::string name;
  std::string guid;   // Fast DDS GUID prefix, text (GuidPrefixText)
  bool alive = true;  // false once removed or dropped (lease expired)
  std::vector<PeerLocator> locators;
};

class Participant {
 public:
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  const std::string& run_id() const { return run_id_; }
  std::uint32_t domain_id() const { return domain_id_; }
  const std::string& name() const { return name_; }                // as peers see it
  const std::string& guid_prefix() const { return guid_prefix_; }  // text (GuidPrefixText)
  // Every participant discovery has reported so far (latest state each).
  std::vector<DiscoveredPeer> Peers() const;
  // The name of the participant with this GUID prefix (text form): the one
  // discovery reported (kept after the peer left), this participant's own
  // name for its own prefix; empty when not discovered (yet) or unnamed.
  std::string PeerName(const std::string& guid_prefix) const;

  // Adapter internals (common/dds/topics.cc): the Fast DDS participant and
  // the topic of a payload kind (created on first use, owned here).
  eprosima::fastdds::dds::DomainParticipant* dds() const { return participant_; }
  eprosima::fastdds::dds::Topic* TopicFor(pb::PayloadKind kind);

 private:
  struct Listener;
  friend std::shared_ptr<Participant> MakeParticipant(const ParticipantOptions& options);
  Participant();

  std::string run_id_;
  std::uint32_t domain_id_ = 0;
  std::string name_;
  std::string guid_prefix_;
  std::unique_ptr<Listener> listener_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  std::mutex mutex_;  // guards topics_
  std::map<pb::PayloadKind, eprosima::fastdds::dds::Topic*> topics_;
};

// Creates and enables a participant. Throws InputError (common/errors.h) on
// bad options (empty run id, domain out of range, unreadable profile, unknown
// profile name, ROS_DISCOVERY_SERVER set) and std::runtime_error when Fast DDS
// refuses to create it.
std::shared_ptr<Participant> MakeParticipant(const ParticipantOptions& options);

}  // namespace attractor::dds
