#include "common/dds/topics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <stdexcept>
#include <utility>

#include <fastdds/rtps/common/InstanceHandle.h>
#include <fastdds/dds/core/status/BaseStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>

namespace attractor::dds {
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

// The one table of topics. Schema versions: bump when a body changes meaning.
const TopicSpec kSpecs[] = {
    {pb::PAYLOAD_KIND_POLICY, "attractor/Policy", 1, &pb::PolicySnapshot::default_instance()},
    {pb::PAYLOAD_KIND_TRAJECTORY, "attractor/Trajectory", 1, &pb::Trajectory::default_instance()},
    {pb::PAYLOAD_KIND_EVAL_REPORT, "attractor/EvalReport", 1, &pb::EvalReport::default_instance()},
    {pb::PAYLOAD_KIND_EPISODE_POLICY, "attractor/EpisodePolicy", 1,
     &pb::PolicySnapshot::default_instance()},
};

// Instances are run ids; one is normal, a few leave room for rogue writers
// whose samples are then rejected by validation.
constexpr std::int32_t kMaxInstances = 8;

// History, durability and resource limits of a topic, shared by writers and readers.
template <class Qos>
void SetCommonQos(pb::PayloadKind kind, Qos* q) {
  q->reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q->endpoint().history_memory_policy = rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  q->data_sharing().off();
  std::int32_t depth = 1;
  switch (kind) {
    case pb::PAYLOAD_KIND_POLICY:
      q->durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q->history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      depth = 1;
      break;
    case pb::PAYLOAD_KIND_TRAJECTORY:
      q->durability().kind = fdds::VOLATILE_DURABILITY_QOS;
      q->history().kind = fdds::KEEP_LAST_HISTORY_QOS;  // never blocks a writer (topics.h)
      depth = kTrajectoryHistory;
      break;
    case pb::PAYLOAD_KIND_EPISODE_POLICY:
      q->durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q->history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      depth = kEpisodePolicyHistory;
      break;
    default:  // EvalReport
      q->durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q->history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      depth = kEvalReportHistory;
      break;
  }
  q->history().depth = depth;
  q->resource_limits().max_instances = kMaxInstances;
  q->resource_limits().max_samples_per_instance = depth;
  q->resource_limits().max_samples = depth * kMaxInstances;
  q->resource_limits().allocated_samples = std::min(depth, 64);
}

}  // namespace

const TopicSpec& SpecOf(pb::PayloadKind kind) {
  for (const TopicSpec& s : kSpecs)
    if (s.kind == kind) return s;
  throw std::invalid_argument("DDS: no topic for payload kind " + std::to_string(kind));
}

const char* ReasonName(RejectReason reason) {
  switch (reason) {
    case RejectReason::kWrongKind:
      return "wrong payload kind";
    case RejectReason::kWrongSchema:
      return "wrong schema version";
    case RejectReason::kWrongRun:
      return "wrong run id";
    case RejectReason::kBodyTooLarge:
      return "body too large";
    case RejectReason::kBadBody:
      return "body does not parse";
    case RejectReason::kHook:
      return "rejected by validator";
    default:
      return "unknown";
  }
}

// ---------------------------------------------------------------- writer

struct EnvelopeWriter::Listener : public fdds::DataWriterListener {
  explicit Listener(EnvelopeWriter* w) : owner(w) {}
  void on_publication_matched(fdds::DataWriter*,
                              const fdds::PublicationMatchedStatus& status) override {
    {
      std::lock_guard<std::mutex> lock(owner->mutex_);
      owner->matched_.store(status.current_count);
    }
    owner->matched_cv_.notify_all();
  }
  EnvelopeWriter* owner;
};

EnvelopeWriter::EnvelopeWriter(std::shared_ptr<Participant> participant, pb::PayloadKind kind,
                               WriterOptions options)
    : participant_(std::move(participant)),
      spec_(SpecOf(kind)),
      options_(options),
      listener_(std::make_unique<Listener>(this)) {
  fdds::DomainParticipant* dp = participant_->dds();
  fdds::Topic* topic = participant_->TopicFor(kind);
  fdds::PublisherQos pub_qos;  // explicit, not the XML default
  pub_qos.partition().push_back(participant_->run_id().c_str());
  publisher_ = dp->create_publisher(pub_qos, nullptr, fdds::StatusMask::none());
  if (publisher_ == nullptr) throw std::runtime_error("DDS: cannot create publisher");
  fdds::DataWriterQos qos;
  SetCommonQos(kind, &qos);
  if (const double hb = participant_->heartbeat_seconds(); hb > 0.0) {
    const auto sec = static_cast<std::int32_t>(hb);
    qos.reliable_writer_qos().times.heartbeatPeriod = {
        sec, static_cast<std::uint32_t>(std::lround((hb - sec) * 1e9))};
  }
  writer_ = publisher_->create_datawriter(topic, qos, listener_.get(),
                                          fdds::StatusMask::publication_matched());
  if (writer_ == nullptr) {
    dp->delete_publisher(publisher_);
    throw std::runtime_error(std::string("DDS: cannot create writer on ") + spec_.name);
  }
}

EnvelopeWriter::~EnvelopeWriter() {
  publisher_->delete_datawriter(writer_);
  participant_->dds()->delete_publisher(publisher_);
}

bool EnvelopeWriter::Publish(std::uint64_t sequence, const google::protobuf::Message& body) {
  if (body.GetDescriptor() != spec_.prototype->GetDescriptor())
    throw std::invalid_argument(std::string("DDS: ") + spec_.name + " carries " +
                                spec_.prototype->GetTypeName() + ", not " + body.GetTypeName());
  Envelope env;
  env.run_id(participant_->run_id());
  env.header().sender_id(options_.sender_id);
  env.header().sequence_number(sequence);
  env.header().payload_kind(static_cast<std::uint32_t>(spec_.kind));
  env.header().schema_version(spec_.schema_version);
  env.body().resize(body.ByteSizeLong());
  if (!body.SerializeToArray(env.body().data(), static_cast<int>(env.body().size()))) return false;
  return PublishRaw(env);
}

bool EnvelopeWriter::PublishRaw(const Envelope& envelope) {
  return writer_->write(const_cast<Envelope*>(&envelope));
}

bool EnvelopeWriter::WaitForReaders(int n, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return matched_cv_.wait_for(lock, timeout, [&] { return matched_.load() >= n; });
}

bool EnvelopeWriter::WaitForAcknowledgments(std::chrono::milliseconds timeout) const {
  const eprosima::fastrtps::Duration_t max_wait(static_cast<double>(timeout.count()) / 1000.0);
  return writer_->wait_for_acknowledgments(max_wait) == ReturnCode_t::RETCODE_OK;
}

// ---------------------------------------------------------------- reader

struct EnvelopeReader::Listener : public fdds::DataReaderListener {
  explicit Listener(EnvelopeReader* r) : owner(r) {}
  void on_data_available(fdds::DataReader* reader) override { owner->OnData(reader); }
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& status) override {
    {
      GuidPrefix writer{};
      const rtps::GuidPrefix_t& prefix =
          rtps::iHandle2GUID(status.last_publication_handle).guidPrefix;
      std::copy(std::begin(prefix.value), std::end(prefix.value), writer.begin());
      std::lock_guard<std::mutex> lock(owner->mutex_);
      owner->matched_.store(status.current_count);
      if (status.current_count_change > 0) {
        owner->matched_writers_.insert(writer);
      } else if (status.current_count_change < 0) {
        if (auto it = owner->matched_writers_.find(writer); it != owner->matched_writers_.end())
          owner->matched_writers_.erase(it);
      }
    }
    owner->cv_.notify_all();
  }
  void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& status) override {
    owner->lost_.fetch_add(static_cast<std::uint64_t>(std::max(0, status.total_count_change)));
  }
  EnvelopeReader* owner;
};

EnvelopeReader::EnvelopeReader(std::shared_ptr<Participant> participant, pb::PayloadKind kind,
                               ReaderOptions options)
    : participant_(std::move(participant)),
      spec_(SpecOf(kind)),
      options_(std::move(options)),
      listener_(std::make_unique<Listener>(this)) {
  fdds::DomainParticipant* dp = participant_->dds();
  fdds::Topic* topic = participant_->TopicFor(kind);
  fdds::SubscriberQos sub_qos;  // explicit, not the XML default
  sub_qos.partition().push_back(participant_->run_id().c_str());
  subscriber_ = dp->create_subscriber(sub_qos, nullptr, fdds::StatusMask::none());
  if (subscriber_ == nullptr) throw std::runtime_error("DDS: cannot create subscriber");
  fdds::DataReaderQos qos;
  SetCommonQos(kind, &qos);
  reader_ = subscriber_->create_datareader(topic, qos, listener_.get(),
                                           fdds::StatusMask::data_available()
                                               << fdds::StatusMask::subscription_matched()
                                               << fdds::StatusMask::sample_lost());
  if (reader_ == nullptr) {
    dp->delete_subscriber(subscriber_);
    throw std::runtime_error(std::string("DDS: cannot create reader on ") + spec_.name);
  }
}

EnvelopeReader::~EnvelopeReader() {
  subscriber_->delete_datareader(reader_);  // no callbacks after this
  participant_->dds()->delete_subscriber(subscriber_);
}

void EnvelopeReader::OnData(fdds::DataReader* reader) {
  Pending p;
  fdds::SampleInfo info;
  bool any = false;
  while (reader->take_next_sample(&p.envelope, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;  // dispose / unregister notifications
    const rtps::GuidPrefix_t& writer = info.sample_identity.writer_guid().guidPrefix;
    std::copy(std::begin(writer.value), std::end(writer.value), p.writer.begin());
    p.arrived = std::chrono::steady_clock::now();
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back(std::move(p));
    p = Pending();
    any = true;
  }
  if (any) cv_.notify_all();
}

std::optional<Received> EnvelopeReader::Check(Pending&& pending) {
  Envelope& env = pending.envelope;
  RejectReason reason = RejectReason::kCount;
  // The rejection text: what + " of|on TOPIC" + detail (LastRejection), and
  // what + detail in the log line (which names the topic before).
  std::string what, on = " on ", detail;
  std::unique_ptr<google::protobuf::Message> body;
  const auto& h = env.header();
  if (h.payload_kind() != static_cast<std::uint32_t>(spec_.kind)) {
    reason = RejectReason::kWrongKind;
    what = "wrong payload kind " + std::to_string(h.payload_kind());
    detail = " (ours " + std::to_string(static_cast<int>(spec_.kind)) + ")";
  } else if (h.schema_version() != spec_.schema_version) {
    reason = RejectReason::kWrongSchema;
    what = "wrong schema version " + std::to_string(h.schema_version());
    on = " of ";
    detail = " (ours " + std::to_string(spec_.schema_version) + ")";
  } else if (env.run_id() != participant_->run_id()) {
    reason = RejectReason::kWrongRun;
    what = "wrong run id '" + env.run_id() + "'";
    detail = " (ours '" + participant_->run_id() + "')";
  } else if (env.body().size() > options_.max_body_bytes) {
    reason = RejectReason::kBodyTooLarge;
    what = "body too large";
    detail = " (" + std::to_string(env.body().size()) + " bytes, limit " +
             std::to_string(options_.max_body_bytes) + ")";
  } else {
    body.reset(spec_.prototype->New());
    if (!body->ParseFromArray(env.body().data(), static_cast<int>(env.body().size()))) {
      reason = RejectReason::kBadBody;
      what = "body does not parse";
      detail = " (not a valid " + spec_.prototype->GetTypeName() + ")";
    } else if (std::string why; options_.validate && !options_.validate(env, *body, &why)) {
      reason = RejectReason::kHook;
      what = "rejected by validator";
      if (!why.empty()) detail = ": " + why;
    }
  }
  {
    // Counted by writer (named only when asked: ReceivedPeers), off the
    // per-sample path's string work.
    std::lock_guard<std::mutex> lock(mutex_);
    Tally& t = received_writers_[pending.writer];
    const std::uint64_t seq = h.sequence_number();
    if (t.received == 0 || seq < t.first) t.first = seq;
    if (t.received == 0 || seq > t.last) t.last = seq;
    t.sender_id = h.sender_id();
    ++t.received;
  }
  if (reason == RejectReason::kCount) {
    accepted_.fetch_add(1);
    return Received{std::move(env), std::move(body), pending.arrived};
  }
  rejected_[static_cast<int>(reason)].fetch_add(1);

  const std::string peer = PeerLabel(pending.writer);
  bool first = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_rejection_ = "from '" + peer + "': " + what + on + spec_.name + detail;
    ++rejected_peers_[peer];
    first = logged_.emplace(peer, reason).second;
  }
  if (first) {
    const std::string line = "attractor-dds: ignoring samples from peer '" + peer + "' on " +
                             spec_.name + ": " + what + detail;
    if (options_.log) {
      options_.log(line);
    } else {
      std::fprintf(stderr, "%s\n", line.c_str());
    }
  }
  return std::nullopt;
}

std::optional<Received> EnvelopeReader::TryPop() {
  for (;;) {
    Pending p;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (queue_.empty()) return std::nullopt;
      p = std::move(queue_.front());
      queue_.pop_front();
    }
    if (auto r = Check(std::move(p))) return r;
  }
}

std::optional<Received> EnvelopeReader::WaitPop(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    Pending p;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (!cv_.wait_until(lock, deadline, [&] { return !queue_.empty(); })) return std::nullopt;
      p = std::move(queue_.front());
      queue_.pop_front();
    }
    if (auto r = Check(std::move(p))) return r;
  }
}

bool EnvelopeReader::WaitForWriters(int n, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_for(lock, timeout, [&] { return matched_.load() >= n; });
}

std::uint64_t EnvelopeReader::Rejected(RejectReason reason) const {
  return rejected_[static_cast<int>(reason)].load();
}

std::uint64_t EnvelopeReader::RejectedTotal() const {
  std::uint64_t n = 0;
  for (const auto& r : rejected_) n += r.load();
  return n;
}

std::size_t EnvelopeReader::Queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queue_.size();
}

std::string EnvelopeReader::LastRejection() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_rejection_;
}

std::map<std::string, std::uint64_t> EnvelopeReader::RejectedPeers() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return rejected_peers_;
}

std::map<std::string, std::uint64_t> EnvelopeReader::ReceivedPeers() const {
  std::map<GuidPrefix, Tally> by_writer;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    by_writer = received_writers_;
  }
  std::map<std::string, std::uint64_t> by_name;
  for (const auto& [writer, t] : by_writer) by_name[PeerLabel(writer)] += t.received;
  return by_name;
}

std::vector<WriterSequences> EnvelopeReader::Writers() const {
  std::map<GuidPrefix, Tally> by_writer;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    by_writer = received_writers_;
  }
  std::vector<WriterSequences> out;
  out.reserve(by_writer.size());
  for (const auto& [writer, t] : by_writer)
    out.push_back({GuidPrefixText(writer), PeerLabel(writer), t.sender_id, t.received, t.first,
                   t.last});
  return out;
}

std::map<std::string, int> EnvelopeReader::MatchedWritersByName() const {
  std::multiset<GuidPrefix> writers;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    writers = matched_writers_;
  }
  std::map<std::string, int> by_name;
  for (const GuidPrefix& w : writers) ++by_name[PeerLabel(w)];
  return by_name;
}

std::string EnvelopeReader::PeerLabel(const GuidPrefix& writer) const {
  const std::string guid = GuidPrefixText(writer);
  std::string name = participant_->PeerName(guid);
  return name.empty() ? guid : name;
}

}  // namespace attractor::dds
