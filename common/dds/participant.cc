#include "common/dds/participant.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <utility>

#include <fastdds/rtps/common/Locator.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/dds/topic/qos/TopicQos.hpp>

#include "attractorPubSubTypes.h"
#include "common/dds/topics.h"
#include "common/errors.h"

namespace attractor::dds {
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

// Highest domain id whose well-known ports (7400 + 250 * id + offsets) fit in 16 bits.
constexpr std::uint32_t kMaxDomainId = 232;

rtps::Locator_t Loopback() {
  rtps::Locator_t loc;
  loc.kind = LOCATOR_KIND_UDPv4;
  rtps::IPLocator::setIPv4(loc, 127, 0, 0, 1);
  loc.port = 0;  // 0: Fast DDS fills the participant's well-known port
  return loc;
}

fdds::DomainParticipantQos LoopbackQos(const ParticipantOptions& o) {
  fdds::DomainParticipantQos qos;  // the library's hard-coded defaults, not XML
  qos.name(o.name);
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.clear();

  auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
  shm->segment_size(o.shm_segment_bytes);
  qos.transport().user_transports.push_back(shm);

  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList = {"127.0.0.1"};
  udp->maxInitialPeersRange = o.max_local_participants;
  qos.transport().user_transports.push_back(udp);

  auto& builtin = qos.wire_protocol().builtin;
  builtin.discovery_config.discoveryProtocol = rtps::DiscoveryProtocol_t::SIMPLE;
  builtin.discovery_config.leaseDuration = {10, 0};
  builtin.discovery_config.leaseDuration_announcementperiod = {1, 0};
  // A joining participant announces itself 20 times in its first second (not
  // Fast DDS's 5 in 0.5 s): on a loaded machine a missed burst otherwise waits
  // for the periodic announcement. Loopback only, so the traffic is local.
  builtin.discovery_config.initial_announcements.count = 20;
  builtin.discovery_config.initial_announcements.period = {0, 50000000};
  builtin.metatrafficUnicastLocatorList.clear();
  builtin.metatrafficUnicastLocatorList.push_back(Loopback());
  builtin.metatrafficMulticastLocatorList.clear();
  builtin.initialPeersList.clear();
  builtin.initialPeersList.push_back(Loopback());
  builtin.avoid_builtin_multicast = true;
  qos.wire_protocol().default_multicast_locator_list.clear();
  qos.wire_protocol().default_unicast_locator_list.clear();  // one per transport
  return qos;
}

fdds::DomainParticipantQos ProfileQos(const ParticipantOptions& o) {
  if (!std::filesystem::is_regular_file(o.profile_file))
    throw InputError("DDS profile " + o.profile_file + ": no such file");
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (factory->load_XML_profiles_file(o.profile_file) != ReturnCode_t::RETCODE_OK)
    throw InputError("DDS profile " + o.profile_file + ": not a valid Fast DDS XML file");
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(o.profile_name, qos) != ReturnCode_t::RETCODE_OK)
    throw InputError("DDS profile " + o.profile_file + ": no participant profile named '" +
                     o.profile_name + "'");
  if (!o.name.empty()) qos.name(o.name);
  return qos;
}

PeerLocator::Kind KindOf(std::int32_t kind) {
  switch (kind) {
    case LOCATOR_KIND_UDPv4:
      return PeerLocator::Kind::kUdpV4;
    case LOCATOR_KIND_UDPv6:
      return PeerLocator::Kind::kUdpV6;
    case LOCATOR_KIND_TCPv4:
      return PeerLocator::Kind::kTcpV4;
    case LOCATOR_KIND_TCPv6:
      return PeerLocator::Kind::kTcpV6;
    case LOCATOR_KIND_SHM:
      return PeerLocator::Kind::kShm;
    default:
      return PeerLocator::Kind::kOther;
  }
}

template <class List>
void AddLocators(const List& list, bool multicast, bool metatraffic,
                 std::vector<PeerLocator>* out) {
  for (const rtps::Locator_t& loc : list) {
    PeerLocator p;
    p.kind = KindOf(loc.kind);
    p.port = loc.port;
    p.metatraffic = metatraffic;
    if (loc.kind == LOCATOR_KIND_UDPv4 || loc.kind == LOCATOR_KIND_TCPv4) {
      p.address = rtps::IPLocator::toIPv4string(loc);
    } else {
      std::ostringstream s;
      s << loc;
      p.address = s.str();
    }
    p.multicast = multicast || rtps::IPLocator::isMulticast(loc);
    out->push_back(std::move(p));
  }
}

GuidPrefix BytesOf(const rtps::GuidPrefix_t& p) {
  GuidPrefix out{};
  static_assert(sizeof(p.value) == std::tuple_size_v<GuidPrefix>);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = p.value[i];
  return out;
}

}  // namespace

std::string GuidPrefixText(const GuidPrefix& prefix) {
  std::string s;
  char byte[3];
  for (std::size_t i = 0; i < prefix.size(); ++i) {
    std::snprintf(byte, sizeof byte, "%02x", static_cast<unsigned>(prefix[i]));
    if (i > 0) s += '.';
    s += byte;
  }
  return s;
}

// Discovery callbacks (DDS thread): record the peer's name and locators,
// nothing else.
struct Participant::Listener : public fdds::DomainParticipantListener {
  void on_participant_discovery(fdds::DomainParticipant*,
                                rtps::ParticipantDiscoveryInfo&& info) override {
    DiscoveredPeer peer;
    peer.name = info.info.m_participantName.to_string();
    peer.guid = GuidPrefixText(BytesOf(info.info.m_guid.guidPrefix));
    peer.alive = info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT ||
                 info.status == rtps::ParticipantDiscoveryInfo::CHANGED_QOS_PARTICIPANT;
    AddLocators(info.info.metatraffic_locators.unicast, false, true, &peer.locators);
    AddLocators(info.info.metatraffic_locators.multicast, true, true, &peer.locators);
    AddLocators(info.info.default_locators.unicast, false, false, &peer.locators);
    AddLocators(info.info.default_locators.multicast, true, false, &peer.locators);
    std::lock_guard<std::mutex> lock(mutex);
    if (!peer.alive && peers.count(peer.guid)) {
      peers[peer.guid].alive = false;  // keep the locators it announced
    } else {
      peers[peer.guid] = std::move(peer);
    }
  }

  mutable std::mutex mutex;
  std::map<std::string, DiscoveredPeer> peers;  // by GUID prefix
};

Participant::Participant() : listener_(std::make_unique<Listener>()) {}

Participant::~Participant() {
  if (participant_ == nullptr) return;
  for (auto& [kind, topic] : topics_) participant_->delete_topic(topic);
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

std::vector<DiscoveredPeer> Participant::Peers() const {
  std::lock_guard<std::mutex> lock(listener_->mutex);
  std::vector<DiscoveredPeer> out;
  for (const auto& [guid, peer] : listener_->peers) out.push_back(peer);
  return out;
}

std::string Participant::PeerName(const std::string& guid_prefix) const {
  if (guid_prefix == guid_prefix_) return name_;
  std::lock_guard<std::mutex> lock(listener_->mutex);
  auto it = listener_->peers.find(guid_prefix);
  return it == listener_->peers.end() ? std::string() : it->second.name;
}

fdds::Topic* Participant::TopicFor(pb::PayloadKind kind) {
  const TopicSpec& spec = SpecOf(kind);
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = topics_.find(kind);
  if (it != topics_.end()) return it->second;
  fdds::TopicQos qos;  // explicit, not the XML default
  fdds::Topic* topic = participant_->create_topic(spec.name, EnvelopePubSubType().getName(), qos);
  if (topic == nullptr)
    throw std::runtime_error(std::string("DDS: cannot create topic ") + spec.name);
  topics_[kind] = topic;
  return topic;
}

std::shared_ptr<Participant> MakeParticipant(const ParticipantOptions& options) {
  if (options.run_id.empty()) throw InputError("DDS: empty run id");
  if (options.domain_id > kMaxDomainId)
    throw InputError("DDS: domain id " + std::to_string(options.domain_id) + " is over " +
                     std::to_string(kMaxDomainId));
  fdds::DomainParticipantQos qos;
  if (options.profile_file.empty()) {
    if (const char* env = std::getenv("ROS_DISCOVERY_SERVER"); env != nullptr && *env != '\0')
      throw InputError(
          "DDS: ROS_DISCOVERY_SERVER is set; the loopback default refuses it, pass a profile "
          "(--dds-profile) for discovery-server runs");
    if (options.shm_segment_bytes < (64u << 10))
      throw InputError("DDS: shared-memory segment under 64 KiB");
    qos = LoopbackQos(options);
  } else {
    qos = ProfileQos(options);
  }

  std::shared_ptr<Participant> p(new Participant());
  p->run_id_ = options.run_id;
  p->domain_id_ = options.domain_id;
  p->name_ = qos.name().to_string();
  p->participant_ = fdds::DomainParticipantFactory::get_instance()->create_participant(
      options.domain_id, qos, p->listener_.get(), fdds::StatusMask::none());
  if (p->participant_ == nullptr)
    throw std::runtime_error("DDS: cannot create participant on domain " +
                             std::to_string(options.domain_id));
  p->guid_prefix_ = GuidPrefixText(BytesOf(p->participant_->guid().guidPrefix));
  fdds::TypeSupport type(new EnvelopePubSubType());
  if (type.register_type(p->participant_) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("DDS: cannot register the Envelope type");
  return p;
}

}  // namespace attractor::dds
