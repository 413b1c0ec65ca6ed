// DDS participants: the one place the project creates Fast DDS participants.
//
// Default (no profile file): loopback only, built into the binary (DESIGN.md §4):
// builtin transports off; one UDPv4 transport whitelisted to 127.0.0.1 (no
// shared memory); metatraffic unicast, user data and initial peers at
// 127.0.0.1; no multicast locator at all. The QoS is set explicitly, so
// FASTRTPS_DEFAULT_PROFILES_FILE / FASTDDS_DEFAULT_PROFILES_FILE cannot change
// it; ROS_DISCOVERY_SERVER (which would turn a default participant into a
// discovery-server client) is refused. With a profile file the named
// participant profile of that file is used as it is.
//
// Peers (secured multi-host runs, ParticipantOptions::peers): simple
// discovery by unicast only: the one transport is UDPv4 whitelisted to
// interface_address, initial peers are the peer hosts' (and this host's)
// participant ports, no multicast locator at all, no shared memory.
//
// Multi-host without credentials is refused unless ParticipantOptions::
// insecure; a discovery-server run cannot be secured with Fast DDS 2.9.
//
// Discovery-server client (multi-host runs, ParticipantOptions::
// discovery_servers): discovery is CLIENT of one or two Fast DDS discovery
// servers (`fast-discovery-server -i 0 ...`, `-i 1 ...`; the server of list
// position N has Fast DDS 2.9's default prefix 44.53.0N.5f.45.50.52.4f.53.49.
// 4d.41); the one transport is UDPv4 whitelisted to interface_address (shared
// memory off: network namespaces on one host share /dev/shm); metatraffic and
// user unicast on that address; no multicast, no initial peers.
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

// An actor's participant is named "attractor-actor-K" (K its --actor-id). The
// learner counts Trajectory writers of such participants as actors and every
// other one as a foreign writer (dds.json). Without DDS Security a name is
// what the peer declares; with it only actor and client identities may
// write trajectories at all.
inline constexpr char kActorNamePrefix[] = "attractor-actor-";
std::string ActorParticipantName(std::uint32_t actor_id);
bool IsActorParticipantName(const std::string& name);

struct ParticipantOptions {
  std::uint32_t domain_id = 0;  // Fast DDS accepts 0..232 with its default ports
  std::string run_id;           // DDS partition of every endpoint; must not be empty
  std::string profile_file;     // empty: the built-in loopback QoS
  std::string profile_name = kDefaultProfileName;  // participant profile in profile_file
  std::string name = "attractor";                  // participant name seen by peers
  // Participants per host the initial peer 127.0.0.1 reaches (ports of
  // participant ids 0..max_local_participants-1).
  std::uint32_t max_local_participants = 32;
  // "ADDR:PORT[,ADDR:PORT]": be a client of these discovery servers (server
  // ids 0 and 1 in that order; ADDR an IPv4 address or a host name). Empty:
  // the loopback default (or the profile).
  std::string discovery_servers;
  // "ADDR[,ADDR...]" (dotted IPv4, up to 64): multi-host without a discovery
  // server, for secured runs (Fast DDS 2.9 cannot secure a discovery
  // server): simple discovery by unicast to these hosts' participant ports
  // (ids 0..max_local_participants-1; this host's own address is added), no
  // multicast. Excludes discovery_servers and profile_file.
  std::string peers;
  // With discovery_servers or peers (and only then, required): the IPv4
  // address of this host that the participant uses and announces instead of
  // 127.0.0.1.
  std::string interface_address;
  // Multi-host (discovery_servers or peers) without security_dir is refused
  // unless this is set (--dds-insecure): such a run is open to anyone who
  // reaches the hosts. Contradicts security_dir.
  bool insecure = false;
  // DDS Security (deploy/security): not empty, the participant authenticates
  // with PKI-DH as security_dir/<identity>/{cert.pem,key.pem} (CA
  // security_dir/ca.pem), is access-controlled by security_dir/
  // governance.smime and permissions.smime, and encrypts with AES-GCM-GMAC;
  // peers without credentials of the same CA see nothing of it. Empty: no
  // security.
  std::string security_dir;
  std::string identity;  // with security_dir: learner, evaluator, actor-K
  // Multi-host only (discovery_servers or peers), for lossy links: the UDPv4
  // transport's largest datagram (0: Fast DDS's 65500; a sample larger than
  // it goes as RTPS fragments of this size, so 1472 keeps each one frame on
  // a 1500-byte MTU: one lost frame costs one fragment, not a whole 64 KB
  // datagram), and the reliable writers' heartbeat period in seconds (0:
  // Fast DDS's 3 s; a shorter one repairs a lost last fragment sooner).
  std::uint32_t max_message_bytes = 0;
  double heartbeat_seconds = 0.0;
};

// Every check MakeParticipant makes before it creates anything: the run id,
// the domain, how the options combine (multi-host needs --dds-interface, an
// address of this host, and --dds-security or --dds-insecure; a
// discovery-server run cannot be secured; ROS_DISCOVERY_SERVER is refused),
// then CheckSecurityFiles. Throws InputError, one line. Executables call it
// before they load models or touch a run directory.
void CheckParticipantOptions(const ParticipantOptions& options);

// The files a secured participant of options needs, checked before any DDS
// entity exists: each must be a readable regular file, the identity's
// certificate must be signed by ca.pem and within its validity period, and
// the key must match the certificate. Throws InputError, one line naming the
// file and what is wrong. Does nothing when options.security_dir is empty.
void CheckSecurityFiles(const ParticipantOptions& options);

// One discovery server of ParticipantOptions::discovery_servers.
struct DiscoveryServer {
  int id = 0;               // fast-discovery-server -i ID (position in the list)
  std::string spec;         // as given, "ADDR:PORT"
  std::string address;      // resolved dotted IPv4
  std::uint16_t port = 0;   // UDP port (fast-discovery-server -p)
  std::string guid_prefix;  // text (GuidPrefixText), 44.53.0N.5f.45.50.52.4f.53.49.4d.41
};

// Parses and resolves "ADDR:PORT[,ADDR:PORT]". Throws InputError with one
// line naming the bad part (no port, bad port, more than two servers, an
// address that does not resolve to IPv4). A dotted-number address is never
// looked up in DNS.
std::vector<DiscoveryServer> ParseDiscoveryServers(const std::string& list);

// Parses "ADDR[,ADDR...]" of ParticipantOptions::peers: dotted IPv4
// addresses, 1 to 64, no repeats. Throws InputError with one line naming the
// bad part.
std::vector<std::string> ParsePeers(const std::string& list);

// One line describing how a participant with these options discovers peers,
// for messages such as an idle timeout: "loopback-only (UDPv4 127.0.0.1,
// simple discovery)", "Fast DDS profile 'P' of FILE", or
// "client of discovery server 10.77.0.1:11811 (id 0) over UDPv4 on 10.77.0.2",
// "simple discovery with peers 10.77.0.3, 10.77.0.4 over UDPv4 on 10.77.0.2".
// Does not validate (an unparsable server list is described as given).
std::string DescribeDiscovery(const ParticipantOptions& options);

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
  std::string guid;      // Fast DDS GUID prefix, text (GuidPrefixText)
  bool alive = true;     // false once removed or dropped (lease expired)
  bool dropped = false;  // its lease expired (it vanished without leaving: killed, cut off)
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
  // ParticipantOptions::heartbeat_seconds (0: Fast DDS's default), for its writers.
  double heartbeat_seconds() const { return heartbeat_seconds_; }
  // Every participant discovery has reported so far (latest state each).
  std::vector<DiscoveredPeer> Peers() const;
  // The name of the participant with this GUID prefix (text form): the one
  // discovery reported (kept after the peer left), this participant's own
  // name for its own prefix; empty when not discovered (yet) or unnamed.
  std::string PeerName(const std::string& guid_prefix) const;
  // DescribeDiscovery of the options it was made with.
  const std::string& discovery() const { return discovery_; }
  // discovery() plus, for a discovery-server client, which servers have
  // answered so far, e.g. "client of discovery server 10.77.0.1:11811 (id 0)
  // over UDPv4 on 10.77.0.2; not answering: 10.77.0.1:11811 (id 0)". Meant
  // for the idle-timeout messages of the executables.
  std::string DiscoveryStatus() const;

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
  std::string discovery_;
  double heartbeat_seconds_ = 0.0;
  std::vector<DiscoveryServer> servers_;  // empty unless a discovery-server client
  std::unique_ptr<Listener> listener_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  std::mutex mutex_;  // guards topics_
  std::map<pb::PayloadKind, eprosima::fastdds::dds::Topic*> topics_;
};

// Creates and enables a participant. Throws InputError (common/errors.h) on
// bad options (empty run id, domain out of range, unreadable profile, unknown
// profile name, ROS_DISCOVERY_SERVER set; a bad discovery-server list, a
// server list without an interface address or with a profile, an interface
// address without servers or not of this host) and std::runtime_error when Fast DDS
// refuses to create it.
std::shared_ptr<Participant> MakeParticipant(const ParticipantOptions& options);

}  // namespace attractor::dds
