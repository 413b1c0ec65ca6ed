// In-memory fakes of the transport and clock seams (common/channels.h), for
// unit tests of the process bodies without DDS (envpool's dummy pool and
// LevelDB's Env are the models).
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/channels.h"

namespace attractor::testing {

// Time moves only when told (or when a fake inbox is waited on, or SleepFor).
class FakeClock final : public Clock {
 public:
  double Now() const override { return now_; }
  void SleepFor(double seconds) const override {
    ++sleeps;
    now_ += seconds;
    if (on_sleep) on_sleep();
  }
  void Advance(double seconds) { now_ += seconds; }
  mutable int sleeps = 0;
  std::function<void()> on_sleep;  // a scripted peer may act while the code under test sleeps

 private:
  mutable double now_ = 1000.0;
};

// A queue the test fills. Waiting on an empty inbox first calls on_empty (a
// scripted peer may push there), then, if still empty, advances the clock by
// the whole wait: a timeout costs no real time. A message's arrival is the
// clock's time at Push; each pop advances the clock by pop_seconds (0: time
// stands still), so what the consumer does after a pop comes after the
// arrivals of the messages still queued.
template <class Message>
class FakeInbox final : public Inbox<Message> {
 public:
  explicit FakeInbox(FakeClock* clock) : clock_(clock) {}

  void Push(Message m) { queue_.push_back({std::move(m), clock_->Now()}); }
  std::function<void()> on_empty;
  double pop_seconds = 0.0;
  int peers = 1;
  std::uint64_t rejected = 0;
  std::map<std::string, int> peers_by_name;
  std::map<std::string, std::uint64_t> received_by_peer;
  std::uint64_t lost = 0;
  int waits = 0;  // WaitPop calls on an empty inbox

  std::optional<Message> TryPop() override {
    if (queue_.empty()) return std::nullopt;
    Message m = std::move(queue_.front().first);
    last_queued_seconds_ = clock_->Now() - queue_.front().second;
    queue_.pop_front();
    clock_->Advance(pop_seconds);
    return m;
  }
  std::optional<Message> WaitPop(double seconds) override {
    if (queue_.empty()) {
      ++waits;
      if (on_empty) on_empty();
      if (queue_.empty()) {
        clock_->Advance(seconds);
        return std::nullopt;
      }
    }
    return TryPop();
  }
  std::size_t Queued() const override { return queue_.size(); }
  int Peers() const override { return peers; }
  // peers_by_name when set, else all peers named "attractor-actor-0".
  std::map<std::string, int> PeersByName() const override {
    if (!peers_by_name.empty()) return peers_by_name;
    return {{"attractor-actor-0", peers}};
  }
  std::map<std::string, std::uint64_t> ReceivedByPeer() const override { return received_by_peer; }
  std::uint64_t Lost() const override { return lost; }
  std::uint64_t Rejected() const override { return rejected; }
  std::string LastRejection() const override { return ""; }
  std::map<std::string, std::uint64_t> RejectedByReason() const override { return {}; }
  std::string Status() const override { return "fake transport"; }
  double LastQueuedSeconds() const override { return last_queued_seconds_; }

 private:
  FakeClock* clock_;
  std::deque<std::pair<Message, double>> queue_;  // with the arrival time
  double last_queued_seconds_ = 0.0;
};

// Keeps what was published; on_publish (may be empty) sees each message.
template <class Message>
class FakeOutbox final : public Outbox<Message> {
 public:
  std::vector<Message> sent;
  std::function<void(const Message&)> on_publish;
  int peers = 1;

  bool Publish(std::uint64_t, const Message& m) override {
    sent.push_back(m);
    if (on_publish) on_publish(m);
    return true;
  }
  int Peers() const override { return peers; }
};

}  // namespace attractor::testing
