// The seams between a process body and its transport and clock (LevelDB's
// Env is the model): the actor and the learner talk to Inbox / Outbox of
// protobuf messages and read time from a Clock. Over DDS they are
// common/dds/channels.h; unit tests use the in-memory fakes of tests/fakes.
// Header-only; no DDS here.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace attractor {

// Monotonic time in seconds.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual double Now() const = 0;
  // Blocks the calling thread for about `seconds` (a fake clock advances).
  virtual void SleepFor(double seconds) const = 0;
};

// std::chrono::steady_clock.
class SteadyClock final : public Clock {
 public:
  double Now() const override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  void SleepFor(double seconds) const override {
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  }
};

// What one writer (one process incarnation: its DDS participant) sent that
// was taken so far, valid or rejected: with its header's sender id and the
// lowest and highest sequence numbers seen (a writer numbering its messages
// 0, 1, ... lets a reader tell what it never got).
struct WriterSequences {
  std::string writer;  // the writer's participant GUID prefix (text)
  std::string name;    // its participant name, else the GUID prefix
  std::uint32_t sender_id = 0;
  std::uint64_t received = 0;
  std::uint64_t first_sequence = 0;
  std::uint64_t last_sequence = 0;
};

// Messages of one kind arriving from peers, already validated (rejected ones
// are counted, never delivered). Used from one thread.
template <class Message>
class Inbox {
 public:
  virtual ~Inbox() = default;
  virtual std::optional<Message> TryPop() = 0;
  // Waits up to seconds for a message (the wait may end early).
  virtual std::optional<Message> WaitPop(double seconds) = 0;
  // Messages waiting (not yet validated) right now.
  virtual std::size_t Queued() const = 0;
  // Peers currently publishing to this inbox.
  virtual int Peers() const = 0;
  // The same peers by participant name (else GUID prefix); a name several
  // peers share counts each, so the counts add up to Peers().
  virtual std::map<std::string, int> PeersByName() const = 0;
  // Messages received so far, valid or rejected, by sending peer's name.
  virtual std::map<std::string, std::uint64_t> ReceivedByPeer() const = 0;
  // Messages the transport reports lost on the way (never delivered).
  virtual std::uint64_t Lost() const = 0;
  virtual std::uint64_t Rejected() const = 0;
  virtual std::string LastRejection() const = 0;
  // Rejected messages by reason name, the reasons that occurred (they add up
  // to Rejected()).
  virtual std::map<std::string, std::uint64_t> RejectedByReason() const = 0;
  // How discovery stands, for error messages ("3 participants, ...").
  virtual std::string Status() const = 0;
  // Per writer, what was taken (valid or rejected); empty where the
  // transport does not tell writers apart.
  virtual std::vector<WriterSequences> SequencesByWriter() const { return {}; }
  // Seconds the message the last TryPop/WaitPop returned had waited in this
  // process since it arrived (0 where the transport does not tell).
  virtual double LastQueuedSeconds() const { return 0.0; }
};

// Messages of one kind to peers.
template <class Message>
class Outbox {
 public:
  virtual ~Outbox() = default;
  // False if the message could not be sent (counted by the caller).
  virtual bool Publish(std::uint64_t sequence, const Message& message) = 0;
  virtual int Peers() const = 0;
};

}  // namespace attractor
