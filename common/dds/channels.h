// Inbox and Outbox (common/channels.h) over the envelope topics: what the
// process bodies use when they run over DDS.
#pragma once

#include <chrono>
#include <cmath>
#include <memory>
#include <string>

#include "common/channels.h"
#include "common/dds/participant.h"
#include "common/dds/topics.h"

namespace attractor::dds {

template <class Message>
class DdsInbox final : public Inbox<Message> {
 public:
  DdsInbox(std::shared_ptr<Participant> participant, pb::PayloadKind kind,
           ReaderOptions options = {})
      : participant_(participant), reader_(participant, kind, std::move(options)) {}
  std::optional<Message> TryPop() override {
    if (auto r = reader_.TryPop()) return Take(*r);
    return std::nullopt;
  }
  std::optional<Message> WaitPop(double seconds) override {
    const auto ms = std::chrono::milliseconds(static_cast<long>(std::ceil(seconds * 1000)));
    if (auto r = reader_.WaitPop(ms)) return Take(*r);
    return std::nullopt;
  }
  double LastQueuedSeconds() const override { return last_queued_seconds_; }
  std::size_t Queued() const override { return reader_.Queued(); }
  int Peers() const override { return reader_.MatchedWriters(); }
  std::map<std::string, int> PeersByName() const override { return reader_.MatchedWritersByName(); }
  std::map<std::string, std::uint64_t> ReceivedByPeer() const override {
    return reader_.ReceivedPeers();
  }
  std::uint64_t Lost() const override { return reader_.Lost(); }
  std::vector<WriterSequences> SequencesByWriter() const override { return reader_.Writers(); }
  std::uint64_t Rejected() const override { return reader_.RejectedTotal(); }
  std::string LastRejection() const override { return reader_.LastRejection(); }
  std::map<std::string, std::uint64_t> RejectedByReason() const override {
    std::map<std::string, std::uint64_t> by;
    for (int r = 0; r < static_cast<int>(RejectReason::kCount); ++r)
      if (const auto n = reader_.Rejected(static_cast<RejectReason>(r)); n > 0)
        by[ReasonName(static_cast<RejectReason>(r))] = n;
    return by;
  }
  std::string Status() const override { return participant_->DiscoveryStatus(); }

 private:
  Message Take(Received& r) {
    last_queued_seconds_ =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - r.arrived).count();
    return std::move(static_cast<Message&>(*r.body));
  }

  std::shared_ptr<Participant> participant_;
  EnvelopeReader reader_;
  double last_queued_seconds_ = 0.0;  // the consumer's thread only, as TryPop/WaitPop
};

template <class Message>
class DdsOutbox final : public Outbox<Message> {
 public:
  DdsOutbox(std::shared_ptr<Participant> participant, pb::PayloadKind kind,
            WriterOptions options = {})
      : writer_(participant, kind, options) {}
  bool Publish(std::uint64_t sequence, const Message& message) override {
    return writer_.Publish(sequence, message);
  }
  int Peers() const override { return writer_.MatchedReaders(); }

 private:
  EnvelopeWriter writer_;
};

}  // namespace attractor::dds
