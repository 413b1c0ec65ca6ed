// Typed envelope topics over DDS (DESIGN.md §3): one topic per payload kind, an
// EnvelopeWriter that fills the routing header, and an EnvelopeReader whose
// DDS listener only copies samples (with their writer's GUID prefix) into a
// queue; validation runs on the consumer's thread in TryPop/WaitPop.
//
// Rejected samples are counted by reason and by sending peer: the name of the
// participant whose writer sent it (Participant::PeerName of the writer GUID
// prefix in SampleInfo), or that GUID prefix when discovery has not named it.
// The first rejection of each (peer, reason) is logged as one line
//   attractor-dds: ignoring samples from peer 'NAME' on TOPIC: REASON
// (to stderr unless ReaderOptions::log says otherwise); later ones of the same
// peer and reason are only counted, so a hostile peer cannot flood the log.
// (A peer rejected before discovery named it is counted and logged under its
// GUID prefix until then.)
//
// QoS (all: partition = run id, history memory PREALLOCATED_WITH_REALLOC,
// data sharing off since the body is unbounded):
//   Policy     RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(1)
//   Trajectory RELIABLE, VOLATILE, KEEP_LAST(kTrajectoryHistory): a write
//              never blocks, whatever a reader does. A reader that falls
//              kTrajectoryHistory samples behind (stuck, stopped, or never
//              taking) loses the oldest ones instead of stalling the actor;
//              the learner's reader takes each sample as it arrives, so the
//              history is its repair window (it counts any it lost, Lost()).
//              With KEEP_ALL one such foreign reader would block every
//              actor's write once the history filled.
//   EvalReport RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(kEvalReportHistory)
//   EpisodePolicy (learner -> evaluator: the policy at the end of every
//              episode) RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(kEpisodePolicyHistory)
//
// Ownership: writers and readers hold their Participant (shared_ptr) and
// delete their own DDS entities on destruction.
// Thread safety: Publish, TryPop, WaitPop, every counter, LastRejection and
// RejectedPeers may be called from any thread. The validate hook and the log
// sink run on whichever thread calls TryPop/WaitPop.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <google/protobuf/message.h>

#include "attractor.h"  // attractor::dds::Envelope (fastddsgen)
#include "attractor.pb.h"
#include "common/channels.h"
#include "common/dds/participant.h"

namespace eprosima::fastdds::dds {
class Publisher;
class Subscriber;
class DataWriter;
class DataReader;
}  // namespace eprosima::fastdds::dds

namespace attractor::dds {

inline constexpr std::int32_t kTrajectoryHistory = 4096;     // samples a writer keeps for repair
inline constexpr std::int32_t kEvalReportHistory = 1024;     // samples kept for late joiners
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
  // Returns false if DDS did not accept it.
  bool Publish(std::uint64_t sequence, const google::protobuf::Message& body);
  // Writes an envelope as it is (tests, bridges).
  bool PublishRaw(const Envelope& envelope);

  int MatchedReaders() const { return matched_.load(); }
  // Waits until at least n readers are matched; false on timeout.
  bool WaitForReaders(int n, std::chrono::milliseconds timeout) const;
  // Waits until every matched reader acknowledged every sample written so far
  // (before a short-lived writer goes away); false on timeout.
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout) const;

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
  std::chrono::steady_clock::time_point arrived{};  // when the DDS listener queued it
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
  // Sink of the one line logged per (peer, reason) (no trailing newline);
  // empty: the line goes to stderr. Called on the consumer's thread, with no
  // lock of the reader held.
  std::function<void(const std::string& line)> log;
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
  // The writers matched right now, by their participant's name (see above:
  // else the GUID prefix); a name several writers share counts each.
  std::map<std::string, int> MatchedWritersByName() const;
  // Samples received so far (accepted or rejected) by sending peer.
  std::map<std::string, std::uint64_t> ReceivedPeers() const;
  // Samples taken so far (accepted or rejected) by writer's participant, with
  // the header's sender id and lowest / highest sequence number.
  std::vector<WriterSequences> Writers() const;
  // Samples DDS reports lost: a writer dropped them before this reader had
  // them (SampleLostStatus).
  std::uint64_t Lost() const { return lost_.load(); }

  std::uint64_t Accepted() const { return accepted_.load(); }
  std::uint64_t Rejected(RejectReason reason) const;
  std::uint64_t RejectedTotal() const;
  std::size_t Queued() const;  // raw samples waiting for validation
  // Text of the most recent rejection, naming the peer, e.g.
  //   from 'rogue-7': wrong schema version 9 of attractor/Trajectory (ours 1)
  std::string LastRejection() const;
  // Rejected samples by sending peer (name, else GUID prefix; see above).
  // Peers sharing a name share an entry.
  std::map<std::string, std::uint64_t> RejectedPeers() const;

 private:
  struct Listener;
  // A sample as the DDS listener queued it: the envelope and the GUID prefix
  // of the writer that sent it.
  struct Pending {
    Envelope envelope;
    GuidPrefix writer{};
    std::chrono::steady_clock::time_point arrived{};
  };
  void OnData(eprosima::fastdds::dds::DataReader* reader);  // DDS thread: copies into queue_
  std::optional<Received> Check(Pending&& pending);         // consumer's thread
  // The peer name of a writer's participant (PeerName), else its GUID prefix.
  std::string PeerLabel(const GuidPrefix& writer) const;

  std::shared_ptr<Participant> participant_;
  const TopicSpec& spec_;
  ReaderOptions options_;
  std::atomic<int> matched_{0};
  std::atomic<std::uint64_t> accepted_{0};
  std::atomic<std::uint64_t> lost_{0};
  std::array<std::atomic<std::uint64_t>, static_cast<int>(RejectReason::kCount)> rejected_{};
  // Guards queue_, last_rejection_, rejected_peers_, received_writers_,
  // matched_writers_ and logged_.
  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;  // queue_ grew or matched_ changed
  std::deque<Pending> queue_;
  std::string last_rejection_;
  std::map<std::string, std::uint64_t> rejected_peers_;    // by peer name (or GUID prefix)
  struct Tally {
    std::uint64_t received = 0;
    std::uint32_t sender_id = 0;
    std::uint64_t first = 0, last = 0;
  };
  std::map<GuidPrefix, Tally> received_writers_;           // by writer's participant
  std::multiset<GuidPrefix> matched_writers_;              // their participants' GUID prefixes
  std::set<std::pair<std::string, RejectReason>> logged_;  // (peer, reason) already logged
  std::unique_ptr<Listener> listener_;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
};

}  // namespace attractor::dds
