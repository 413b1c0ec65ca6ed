#include "common/dds/participant.h"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <tuple>
#include <utility>

#include <openssl/pem.h>
#include <openssl/x509.h>

#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/common/Locator.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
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

  // No shared-memory transport: Fast DDS 2.9 does not always recover a
  // shared-memory port whose owner was SIGKILLed, and its peers or a process
  // restarted on that port then stall or never receive (DESIGN.md §4).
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
  qos.wire_protocol().default_unicast_locator_list.clear();
  qos.wire_protocol().default_unicast_locator_list.push_back(Loopback());  // user data
  return qos;
}

rtps::Locator_t Udp4(const std::string& address, std::uint32_t port) {
  rtps::Locator_t loc;
  loc.kind = LOCATOR_KIND_UDPv4;
  rtps::IPLocator::setIPv4(loc, address);
  loc.port = port;
  return loc;
}

bool IsDottedNumbers(const std::string& s) {
  return !s.empty() && s.find_first_not_of("0123456789.") == std::string::npos;
}

// Dotted IPv4 of a numeric address (never DNS) or of a host name.
std::string ResolveIpv4(const std::string& what, const std::string& host) {
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) == 1) return host;
  if (host.empty() || IsDottedNumbers(host) || host.find(':') != std::string::npos)
    throw InputError(what + ": '" + host + "' is not an IPv4 address or host name");
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  if (const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &res); rc != 0 || res == nullptr)
    throw InputError(what + ": host '" + host + "' does not resolve to IPv4 (" + gai_strerror(rc) +
                     ")");
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(res->ai_addr)->sin_addr, text,
            sizeof text);
  freeaddrinfo(res);
  return text;
}

// Throws InputError unless address is a dotted IPv4 address of an interface of this host.
void CheckLocalInterface(const std::string& address) {
  in_addr want{};
  if (inet_pton(AF_INET, address.c_str(), &want) != 1)
    throw InputError("DDS: --dds-interface '" + address + "' is not a dotted IPv4 address");
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return;  // cannot tell; Fast DDS will complain
  bool found = false;
  for (ifaddrs* i = list; i != nullptr && !found; i = i->ifa_next)
    if (i->ifa_addr != nullptr && i->ifa_addr->sa_family == AF_INET)
      found = reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr.s_addr == want.s_addr;
  freeifaddrs(list);
  if (!found)
    throw InputError("DDS: --dds-interface " + address + " is not an address of this host");
}

// The QoS both multi-host modes share: one UDPv4 transport whitelisted to
// interface_address (no shared memory), metatraffic and user unicast there,
// no multicast locator, no initial peers (yet), a 10 s lease.
fdds::DomainParticipantQos MultiHostQos(const ParticipantOptions& o,
                                        rtps::DiscoveryProtocol_t protocol) {
  fdds::DomainParticipantQos qos;  // the library's hard-coded defaults, not XML
  qos.name(o.name);
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.clear();
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList = {o.interface_address};
  udp->maxInitialPeersRange = o.max_local_participants;
  if (o.max_message_bytes > 0) udp->maxMessageSize = o.max_message_bytes;
  qos.transport().user_transports.push_back(udp);

  auto& builtin = qos.wire_protocol().builtin;
  builtin.discovery_config.discoveryProtocol = protocol;
  builtin.discovery_config.leaseDuration = {10, 0};
  builtin.discovery_config.leaseDuration_announcementperiod = {1, 0};
  builtin.metatrafficUnicastLocatorList.clear();
  builtin.metatrafficUnicastLocatorList.push_back(Udp4(o.interface_address, 0));
  builtin.metatrafficMulticastLocatorList.clear();
  builtin.initialPeersList.clear();
  builtin.avoid_builtin_multicast = true;
  qos.wire_protocol().default_multicast_locator_list.clear();
  qos.wire_protocol().default_unicast_locator_list.clear();
  qos.wire_protocol().default_unicast_locator_list.push_back(Udp4(o.interface_address, 0));
  return qos;
}

fdds::DomainParticipantQos ClientQos(const ParticipantOptions& o,
                                     const std::vector<DiscoveryServer>& servers) {
  fdds::DomainParticipantQos qos = MultiHostQos(o, rtps::DiscoveryProtocol_t::CLIENT);
  auto& builtin = qos.wire_protocol().builtin;
  builtin.discovery_config.m_DiscoveryServers.clear();
  for (const DiscoveryServer& s : servers) {
    eprosima::fastdds::rtps::RemoteServerAttributes remote;
    if (!eprosima::fastdds::rtps::get_server_client_default_guidPrefix(s.id, remote.guidPrefix))
      throw InputError("DDS: no default GUID prefix for discovery server id " +
                       std::to_string(s.id));
    remote.metatrafficUnicastLocatorList.push_back(Udp4(s.address, s.port));
    builtin.discovery_config.m_DiscoveryServers.push_back(remote);
  }
  return qos;
}

fdds::DomainParticipantQos PeersQos(const ParticipantOptions& o,
                                    const std::vector<std::string>& peers) {
  fdds::DomainParticipantQos qos = MultiHostQos(o, rtps::DiscoveryProtocol_t::SIMPLE);
  auto& builtin = qos.wire_protocol().builtin;
  builtin.discovery_config.initial_announcements.count = 20;
  builtin.discovery_config.initial_announcements.period = {0, 100000000};
  // Every peer host (and this one): participant ids 0..max_local_participants-1.
  builtin.initialPeersList.push_back(Udp4(o.interface_address, 0));
  for (const std::string& peer : peers)
    if (peer != o.interface_address) builtin.initialPeersList.push_back(Udp4(peer, 0));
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

std::vector<DiscoveryServer> ParseDiscoveryServers(const std::string& list) {
  std::vector<std::string> items;
  for (std::size_t start = 0;;) {
    const std::size_t comma = list.find(',', start);
    items.push_back(list.substr(start, comma == std::string::npos ? comma : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (items.size() > 2)
    throw InputError("DDS: --dds-discovery-server '" + list +
                     "': at most two servers (ids 0 and 1), got " + std::to_string(items.size()));
  std::vector<DiscoveryServer> out;
  for (const std::string& item : items) {
    DiscoveryServer s;
    s.id = static_cast<int>(out.size());
    s.spec = item;
    const std::string what = "DDS: discovery server '" + item + "'";
    const std::size_t colon = item.rfind(':');
    if (item.empty() || colon == std::string::npos)
      throw InputError(what + ": expected ADDR:PORT (e.g. 10.0.0.1:11811)");
    const std::string port = item.substr(colon + 1);
    if (port.empty() || port.size() > 5 ||
        port.find_first_not_of("0123456789") != std::string::npos || std::stoul(port) < 1 ||
        std::stoul(port) > 65535)
      throw InputError(what + ": port '" + port + "' is not in 1..65535");
    s.port = static_cast<std::uint16_t>(std::stoul(port));
    s.address = ResolveIpv4(what, item.substr(0, colon));
    rtps::GuidPrefix_t prefix;
    if (!eprosima::fastdds::rtps::get_server_client_default_guidPrefix(s.id, prefix))
      throw InputError(what + ": no default GUID prefix for server id " + std::to_string(s.id));
    s.guid_prefix = GuidPrefixText(BytesOf(prefix));
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<std::string> ParsePeers(const std::string& list) {
  std::vector<std::string> peers;
  std::stringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) {
    in_addr addr{};
    if (!IsDottedNumbers(item) || inet_pton(AF_INET, item.c_str(), &addr) != 1)
      throw InputError("DDS: --dds-peers: '" + item + "' is not a dotted IPv4 address");
    if (std::find(peers.begin(), peers.end(), item) != peers.end())
      throw InputError("DDS: --dds-peers: " + item + " is given twice");
    peers.push_back(item);
  }
  if (peers.empty() || list.back() == ',')
    throw InputError("DDS: --dds-peers: give ADDR[,ADDR...], got '" + list + "'");
  if (peers.size() > 64) throw InputError("DDS: --dds-peers: more than 64 hosts");
  return peers;
}

std::string DescribeDiscovery(const ParticipantOptions& o) {
  if (!o.peers.empty()) {
    std::string peers = o.peers;
    std::replace(peers.begin(), peers.end(), ',', ' ');
    return "simple discovery with peers " + peers + " over UDPv4 on " +
           (o.interface_address.empty() ? "?" : o.interface_address);
  }
  if (!o.discovery_servers.empty()) {
    std::string servers;
    std::vector<DiscoveryServer> parsed;
    try {
      parsed = ParseDiscoveryServers(o.discovery_servers);
    } catch (const std::exception&) {
    }
    for (const DiscoveryServer& s : parsed)
      servers += (servers.empty() ? "" : ", ") + s.spec + " (id " + std::to_string(s.id) + ")";
    if (parsed.empty()) servers = o.discovery_servers;
    return std::string("client of discovery server") + (parsed.size() > 1 ? "s " : " ") + servers +
           " over UDPv4 on " + (o.interface_address.empty() ? "?" : o.interface_address);
  }
  if (!o.profile_file.empty())
    return "Fast DDS profile '" + o.profile_name + "' of " + o.profile_file;
  return "loopback-only (UDPv4 127.0.0.1, simple discovery)";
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
    peer.dropped = info.status == rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT;
    AddLocators(info.info.metatraffic_locators.unicast, false, true, &peer.locators);
    AddLocators(info.info.metatraffic_locators.multicast, true, true, &peer.locators);
    AddLocators(info.info.default_locators.unicast, false, false, &peer.locators);
    AddLocators(info.info.default_locators.multicast, true, false, &peer.locators);
    std::lock_guard<std::mutex> lock(mutex);
    if (!peer.alive && peers.count(peer.guid)) {
      peers[peer.guid].alive = false;  // keep the locators it announced
      peers[peer.guid].dropped = peer.dropped;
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

std::string ActorParticipantName(std::uint32_t actor_id) {
  return kActorNamePrefix + std::to_string(actor_id);
}

bool IsActorParticipantName(const std::string& name) {
  const std::string_view prefix = kActorNamePrefix;
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return false;
  return std::all_of(name.begin() + static_cast<std::ptrdiff_t>(prefix.size()), name.end(),
                     [](char c) { return c >= '0' && c <= '9'; });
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

std::string Participant::DiscoveryStatus() const {
  if (servers_.empty()) return discovery_;
  std::string silent;
  {
    std::lock_guard<std::mutex> lock(listener_->mutex);
    for (const DiscoveryServer& s : servers_) {
      auto it = listener_->peers.find(s.guid_prefix);
      if (it == listener_->peers.end() || !it->second.alive)
        silent += (silent.empty() ? "" : ", ") + s.spec + " (id " + std::to_string(s.id) + ")";
    }
  }
  return discovery_ + (silent.empty() ? "; every server answered" : "; not answering: " + silent);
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

namespace {

// security_dir/name.
std::string SecurityFile(const ParticipantOptions& o, const std::string& name) {
  return (std::filesystem::path(o.security_dir) / name).string();
}

// The builtin plugins' properties (Fast DDS 2.9 "Security" documentation).
void AddSecurityProperties(const ParticipantOptions& o, fdds::DomainParticipantQos& qos) {
  auto& props = qos.properties().properties();
  auto file = [&](const std::string& name) {
    return "file://" + std::filesystem::absolute(SecurityFile(o, name)).string();
  };
  const std::string id = o.identity + "/";
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", file("ca.pem"));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", file(id + "cert.pem"));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", file(id + "key.pem"));
  props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", file("ca.pem"));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance",
                     file("governance.smime"));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions",
                     file("permissions.smime"));
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

// The PEM object of a file (X509 or private key), or InputError naming it.
template <class T, class Read, class Free>
std::unique_ptr<T, Free> ReadPem(const std::string& path, Read read, Free free_fn,
                                 const char* what) {
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "r"), std::fclose);
  if (!f) throw InputError("DDS security: cannot read '" + path + "'");
  // No passphrase prompt: an encrypted key is refused, never waited on.
  pem_password_cb* no_passphrase = [](char*, int, int, void*) { return 0; };
  T* object = read(f.get(), nullptr, no_passphrase, nullptr);
  if (object == nullptr)
    throw InputError("DDS security: '" + path + "' holds no PEM " + what +
                     " (or an encrypted one: the key must be unencrypted)");
  return std::unique_ptr<T, Free>(object, free_fn);
}

}  // namespace

void CheckSecurityFiles(const ParticipantOptions& o) {
  if (o.security_dir.empty()) return;
  if (o.identity.empty()) throw InputError("DDS security: no identity given for this process");
  for (const char* name : {"ca.pem", "governance.smime", "permissions.smime"}) {
    const std::string path = SecurityFile(o, name);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      throw InputError("DDS security: '" + path + "' is missing (deploy/security init " +
                       o.security_dir + " makes it)");
  }
  const std::string cert_path = SecurityFile(o, o.identity + "/cert.pem");
  const std::string key_path = SecurityFile(o, o.identity + "/key.pem");
  for (const std::string& path : {cert_path, key_path}) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      throw InputError("DDS security: '" + path + "' is missing (identity '" + o.identity +
                       "'; deploy/security add-actor adds an actor's)");
  }
  auto ca = ReadPem<X509>(SecurityFile(o, "ca.pem"), PEM_read_X509, X509_free, "certificate");
  auto cert = ReadPem<X509>(cert_path, PEM_read_X509, X509_free, "certificate");
  auto key = ReadPem<EVP_PKEY>(key_path, PEM_read_PrivateKey, EVP_PKEY_free, "private key");
  if (X509_cmp_current_time(X509_get0_notAfter(cert.get())) <= 0)
    throw InputError("DDS security: '" + cert_path + "' has expired");
  if (X509_cmp_current_time(X509_get0_notBefore(cert.get())) >= 0)
    throw InputError("DDS security: '" + cert_path + "' is not valid yet");
  EVP_PKEY* ca_key = X509_get0_pubkey(ca.get());
  if (ca_key == nullptr || X509_verify(cert.get(), ca_key) != 1)
    throw InputError("DDS security: '" + cert_path + "' is not signed by '" +
                     SecurityFile(o, "ca.pem") + "'");
  if (X509_check_private_key(cert.get(), key.get()) != 1)
    throw InputError("DDS security: '" + key_path + "' does not match '" + cert_path + "'");
}

void CheckParticipantOptions(const ParticipantOptions& options) {
  if (options.run_id.empty()) throw InputError("DDS: empty run id");
  if (options.domain_id > kMaxDomainId)
    throw InputError("DDS: domain id " + std::to_string(options.domain_id) + " is over " +
                     std::to_string(kMaxDomainId));
  const char* ros_discovery_server = std::getenv("ROS_DISCOVERY_SERVER");
  const bool ros_env = ros_discovery_server != nullptr && *ros_discovery_server != '\0';
  const bool multi_host = !options.discovery_servers.empty() || !options.peers.empty();
  const char* mode = options.peers.empty() ? "--dds-discovery-server" : "--dds-peers";
  if (!options.interface_address.empty() && !multi_host)
    throw InputError("DDS: --dds-interface needs --dds-discovery-server or --dds-peers");
  if (options.insecure && !options.security_dir.empty())
    throw InputError("DDS: give either --dds-security or --dds-insecure, not both");
  if (multi_host) {
    if (!options.discovery_servers.empty() && !options.peers.empty())
      throw InputError("DDS: give either --dds-discovery-server or --dds-peers, not both");
    if (!options.profile_file.empty())
      throw InputError(std::string("DDS: give either --dds-profile or ") + mode + ", not both");
    if (ros_env)
      throw InputError(std::string("DDS: ROS_DISCOVERY_SERVER is set; unset it, ") + mode +
                       " gives the hosts");
    if (options.peers.empty())
      ParseDiscoveryServers(options.discovery_servers);
    else
      ParsePeers(options.peers);
    if (options.interface_address.empty())
      throw InputError(std::string("DDS: ") + mode +
                       " needs --dds-interface ADDR (this host's address)");
    CheckLocalInterface(options.interface_address);
    if (!options.discovery_servers.empty() && !options.security_dir.empty())
      throw InputError(
          "DDS security: Fast DDS 2.9 cannot secure a discovery server (secured servers came in "
          "2.10); for a secured multi-host run use --dds-peers with --dds-security");
    if (options.security_dir.empty() && !options.insecure)
      throw InputError(
          "DDS: a multi-host run without credentials is open to anyone who reaches these hosts; "
          "give --dds-security DIR (with --dds-peers) or --dds-insecure");
  } else if (options.profile_file.empty()) {
    if (ros_env)
      throw InputError(
          "DDS: ROS_DISCOVERY_SERVER is set; the loopback default refuses it, pass a profile "
          "(--dds-profile) for discovery-server runs");
  }
  CheckSecurityFiles(options);
}

std::shared_ptr<Participant> MakeParticipant(const ParticipantOptions& options) {
  CheckParticipantOptions(options);
  fdds::DomainParticipantQos qos;
  std::vector<DiscoveryServer> servers;
  if (!options.peers.empty()) {
    qos = PeersQos(options, ParsePeers(options.peers));
  } else if (!options.discovery_servers.empty()) {
    servers = ParseDiscoveryServers(options.discovery_servers);
    qos = ClientQos(options, servers);
  } else if (options.profile_file.empty()) {
    qos = LoopbackQos(options);
  } else {
    qos = ProfileQos(options);
  }
  if (!options.security_dir.empty()) AddSecurityProperties(options, qos);

  std::shared_ptr<Participant> p(new Participant());
  p->run_id_ = options.run_id;
  p->domain_id_ = options.domain_id;
  p->name_ = qos.name().to_string();
  p->discovery_ = DescribeDiscovery(options);
  p->heartbeat_seconds_ = options.heartbeat_seconds;
  p->servers_ = std::move(servers);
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
