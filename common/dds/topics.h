// Typed envelope topics over DDS (DESIGN §3): one topic per payload kind, an
// EnvelopeWriter that fills the routing header, and an EnvelopeReader whose
// DDS listener only copies samples into a queue; validation runs on the
// consumer's thread in TryPop/WaitPop.
//
// QoS (all: partition = run id, history memory PREALLOCATED_WITH_REALLOC,
// data sharing off since the body is unbounded):
//   Policy     RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(1)
//   Trajectory RELIABLE, VOLATILE, KEEP_ALL (writer blocks up to
//              kTrajectoryBlockingSeconds when kTrajectoryHistory samples are unacknowledged)
//   EvalReport RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(kEvalReportHistory)
//   EpisodePolicy (learner -> evaluator: the policy at the end of every
//              episode) RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(kEpisodePolicyHistory)
//
// Ownership: writers and readers hold their Participant (shared_ptr) and
// delete their own DDS entities on destruction.
// Thread safety: Publish, TryPop, WaitPop and every counter may be called from
// any thread.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <google/protobuf/message.h>

#include "attractor.h"  // attractor::dds::Envelope (fastddsgen)
#include "attractor.pb.h"
#include "common/dds/participant.h"

namespace eprosima::fastdds::dds {
class Publisher;
class Subscriber;
class DataWriter;
class DataReader;
}  // namespace eprosima::fastdds::dds

namespace attractor::dds {

inline constexpr std::int32_t kTrajectoryHistory = 4096;    // samples
inline constexpr double kTrajectoryBlockingSeconds = 10.0;  // writer blocking limit
inline constexpr std::int32_t kEvalReportHistory = 1024;    // samples kept for late joiners
inline constexpr std::int32_t kEpisodePolicyHistory = 4096;  // episode-end policies kept

// The topic of a payload kind: its name, the proto message its body holds and
// the schema version this build writes and accepts.
struct TopicSpec {
  pb::PayloadKind kind;
  const char* name;
  std::uint32_t schema_version;
  const google::protobuf::Message* prototype;  // default instance of the body type
};
// Throws std::invalid_argument for PAYLOAD_KIND_UNSPECIFIED or an unknown kind.
const TopicSpec& SpecOf(pb::PayloadKind kind);

// Why a received sample was not delivered.
enum class RejectReason {
  kWrongKind = 0,  // header.payload_kind is not the topic's kind
  kWrongSchema,    // header.schema_version differs from ours
  kWrongRun,       // run_id differs from the participant's
  kBodyTooLarge,   // body over ReaderOptions::max_body_bytes
  kBadBody,        // body does not parse as the topic's proto message
  kHook,           // ReaderOptions::validate returned false
  kCount
};
const char* ReasonName(RejectReason reason);

struct WriterOptions {
  std::uint32_t sender_id = 0;  // goes into every header
};

class EnvelopeWriter {
 public:
  EnvelopeWriter(std::shared_ptr<Participant> participant, pb::PayloadKind kind,
                 WriterOptions options = {});
  ~EnvelopeWriter();
  EnvelopeWriter(const EnvelopeWriter&) = delete;
  EnvelopeWriter& operator=(const EnvelopeWriter&) = delete;

  // Serializes body (must be the topic's message type) into an envelope with
  // header {sender id, sequence, kind, our schema version} and the run id.
  // Returns false if DDS did not accept it (e.g. KEEP_ALL blocking timed out).
  bool Publish(std::uint64_t sequence, const google::protobuf::Message& body);
  // Writes an envelope as it is (tests, bridges).
  bool PublishRaw(const Envelope& envelope);

  int MatchedReaders() const { return matched_.load(); }
  // Waits until at least n readers are matched; false on timeout.
  bool WaitForReaders(int n, std::chrono::milliseconds timeout) const;

 private:
  struct Listener;
  std::shared_ptr<Participant> participant_;
  const TopicSpec& spec_;
  WriterOptions options_;
  std::atomic<int> matched_{0};
  mutable std::mutex mutex_;  // with matched_cv_
  mutable std::condition_variable matched_cv_;
  std::unique_ptr<Listener> listener_;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

// A validated sample: the envelope as received and its parsed body (of the
// topic's message type).
struct Received {
  Envelope envelope;
  std::unique_ptr<google::protobuf::Message> body;
  template <class M>
  const M& As() const {
    return static_cast<const M&>(*body);
  }
};

struct ReaderOptions {
  std::size_t max_body_bytes = 16u << 20;
  // Domain checks after the envelope checks, on the consumer's thread; return
  // false (optionally with a reason in *why) to reject.
  std::function<bool(const Envelope&, const google::protobuf::Message& body, std::string* why)>
      validate;
};

class EnvelopeReader {
 public:
  EnvelopeReader(std::shared_ptr<Participant> participant, pb::PayloadKind kind,
                 ReaderOptions options = {});
  ~EnvelopeReader();
  EnvelopeReader(const EnvelopeReader&) = delete;
  EnvelopeReader& operator=(const EnvelopeReader&) = delete;

  // The next valid sample in arrival order, if any; invalid ones are counted
  // and dropped on the way.
  std::optional<Received> TryPop();
  std::optional<Received> WaitPop(std::chrono::milliseconds timeout);

  int MatchedWriters() const { return matched_.load(); }
  bool WaitForWriters(int n, std::chrono::milliseconds timeout) const;

  std::uint64_t Accepted() const { return accepted_.load(); }
  std::uint64_t Rejected(RejectReason reason) const;
  std::uint64_t RejectedTotal() const;
  std::size_t Queued() const;         // raw samples waiting for validation
  std::string LastRejection() const;  // text of the most recent rejection

 private:
  struct Listener;
  void OnData(eprosima::fastdds::dds::DataReader* reader);  // DDS thread: copies into queue_
  std::optional<Received> Check(Envelope&& envelope);

  std::shared_ptr<Participant> participant_;
  const TopicSpec& spec_;
  ReaderOptions options_;
  std::atomic<int> matched_{0};
  std::atomic<std::uint64_t> accepted_{0};
  std::array<std::atomic<std::uint64_t>, static_cast<int>(RejectReason::kCount)> rejected_{};
  mutable std::mutex mutex_;            // guards queue_, last_rejection_
  mutable std::condition_variable cv_;  // queue_ grew or matched_ changed
  std::deque<Envelope> queue_;
  std::string last_rejection_;
  std::unique_ptr<Listener> listener_;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
};

}  // namespace attractor::dds
