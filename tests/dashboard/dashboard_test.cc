#include "evaluator/dashboard.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "testing/error_of.h"

namespace attractor::dashboard {
namespace {

using attractor::testing::ErrorOf;

TEST(Dashboard, ListenParsesLoopbackAndOtherAddresses) {
  const ListenAddress a = ParseListen("127.0.0.1:8080");
  EXPECT_EQ(a.host, "127.0.0.1");
  EXPECT_EQ(a.port, 8080);
  EXPECT_TRUE(a.loopback);
  EXPECT_TRUE(ParseListen("127.9.0.3:0").loopback);
  EXPECT_EQ(ParseListen("localhost:65535").host, "127.0.0.1");
  const ListenAddress any = ParseListen("0.0.0.0:80");
  EXPECT_FALSE(any.loopback);
  EXPECT_FALSE(ParseListen("192.168.1.10:8080").loopback);
}

TEST(Dashboard, ListenRefusesBadAddresses) {
  for (const std::string bad :
       {"8080", "127.0.0.1", "127.0.0.1:", "127.0.0.1:65536", "127.0.0.1:-1", "127.0.0.1:80x",
        "127.1:80", "example.com:80", "[::1]:80", "::1:80", ":80", "127.0.0.1:0x50"}) {
    const std::string why = ErrorOf([&] { ParseListen(bad); });
    EXPECT_NE(why.find("--listen '" + bad + "'"), std::string::npos) << bad << ": " << why;
    EXPECT_EQ(why.find('\n'), std::string::npos) << why;
  }
}

TEST(Dashboard, SseMessageFramesEveryLine) {
  EXPECT_EQ(SseMessage("eval", "{\"a\":1}", 7), "id: 7\nevent: eval\ndata: {\"a\":1}\n\n");
  // A newline inside the data must not end the message.
  EXPECT_EQ(SseMessage("x", "one\ntwo\r\nthree\rfour", 1),
            "id: 1\nevent: x\ndata: one\ndata: two\ndata: three\ndata: four\n\n");
  EXPECT_EQ(SseMessage("x", "", 2), "id: 2\nevent: x\ndata: \n\n");
  EXPECT_EQ(SseComment("alive"), ": alive\n\n");
}

TEST(Dashboard, CurveJsonUsesEvalCsvColumnNames) {
  std::vector<CurveRow> curve(3);
  for (int i = 0; i < 3; ++i) {
    curve[i].stage = i / 2;
    curve[i].global_episode = i + 1;
    curve[i].verified = 0.1 * i;
    curve[i].ret = -5.0 - i;
  }
  curve[2].ret_std = std::numeric_limits<double>::quiet_NaN();
  const Json j = CurveJson(curve, 1);
  EXPECT_EQ(j["from"], 1);
  ASSERT_EQ(j["rows"].size(), 2u);
  const auto& cols = j["columns"];
  auto at = [&](size_t row, const std::string& name) {
    for (size_t c = 0; c < cols.size(); ++c)
      if (cols[c] == name) return j["rows"][row][c];
    ADD_FAILURE() << "no column " << name;
    return Json();
  };
  EXPECT_EQ(at(0, "global_episode"), 2);
  EXPECT_EQ(at(1, "stage"), 1);
  EXPECT_EQ(at(1, "verified_success").get<double>(), 0.1 * 2);
  EXPECT_EQ(at(0, "mean_return").get<double>(), -6.0);
  EXPECT_TRUE(at(1, "std_return").is_null());  // NaN is null, the JSON stays valid
  EXPECT_EQ(CurveJson(curve, 3)["rows"].size(), 0u);
}

TEST(Dashboard, StatusSaysHowTheRunEnded) {
  StatusInputs in;
  in.has_dir = true;
  EXPECT_EQ(DeriveStatus(in).state, "no data yet");
  in.points = 3;
  in.seconds_since_change = 1;
  EXPECT_EQ(DeriveStatus(in).state, "running");
  in.seconds_since_change = 120;
  EXPECT_EQ(DeriveStatus(in).state, "stopped");
  in.learner_alive = true;  // a learner on DDS: still running
  EXPECT_EQ(DeriveStatus(in).state, "running");
  in.summary = RunSummary{};
  EXPECT_EQ(DeriveStatus(in).state, "completed");  // no evaluator.json: in-process
  in.evaluator = EvaluatorCounts{};
  EXPECT_EQ(DeriveStatus(in).state, "interrupted");
  in.evaluator->finished = true;
  EXPECT_EQ(DeriveStatus(in).state, "completed");
  in.summary->status = "failed";  // summary.json's own word wins
  in.summary->reason = "disk full";
  EXPECT_EQ(DeriveStatus(in).state, "failed");
  EXPECT_EQ(DeriveStatus(in).reason, "disk full");
}

TEST(Dashboard, StatusOfADdsOnlyRun) {
  StatusInputs in;
  EXPECT_EQ(DeriveStatus(in).state, "no data yet");  // a run id nobody publishes
  in.learner_seen = in.learner_alive = true;
  EXPECT_EQ(DeriveStatus(in).state, "running");
  in.learner_alive = false;
  in.points = 4;
  EXPECT_EQ(DeriveStatus(in).state, "ended");
}

TEST(Dashboard, ActorRatesFromTwoReadings) {
  DdsRunStats a, b;
  a.used_per_actor = {{0, 10}, {1, 10}};
  b.used_per_actor = {{0, 30}, {1, 10}, {2, 5}};
  const auto r = ActorRates(a, b, 2.0);
  EXPECT_DOUBLE_EQ(r.at(0), 10.0);
  EXPECT_DOUBLE_EQ(r.at(1), 0.0);  // a stopped actor
  EXPECT_DOUBLE_EQ(r.at(2), 2.5);  // a new one counts from 0
  EXPECT_TRUE(ActorRates(a, b, 0.0).empty());
}

dds::DiscoveredPeer Peer(const std::string& name, const std::string& guid, bool alive,
                         bool dropped = false) {
  dds::DiscoveredPeer p;
  p.name = name;
  p.guid = guid;
  p.alive = alive;
  p.dropped = dropped;
  return p;
}

TEST(Dashboard, PeersJoinLeaveAndGetLost) {
  std::map<std::string, PeerState> known;
  auto ev =
      UpdatePeers(known,
                  {Peer("attractor-learner", "g1", true), Peer("attractor-actor-1", "g2", true),
                   Peer("attractor-dashboard", "self", true)},
                  "self");
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind, "joined");
  EXPECT_TRUE(UpdatePeers(known, {Peer("attractor-actor-1", "g2", true)}, "self").empty());
  // Actor 1 killed (lease expired), restarted (a new participant of the same name).
  ev = UpdatePeers(known,
                   {Peer("attractor-actor-1", "g2", false, true),
                    Peer("attractor-actor-1", "g3", true), Peer("attractor-learner", "g1", false)},
                   "self");
  ASSERT_EQ(ev.size(), 3u);
  EXPECT_EQ(ev[0].kind, "lost");
  EXPECT_EQ(ev[1].kind, "joined");
  EXPECT_EQ(ev[2].kind, "left");
  const Json j = PeersJson(known);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["role"], "actor 1");
  EXPECT_EQ(j[0]["lost"], 1);
  EXPECT_EQ(j[0]["restarts"], 1);
  EXPECT_EQ(j[0]["alive"], 1);
  EXPECT_EQ(j[1]["role"], "learner");
  EXPECT_EQ(j[1]["lost"], 0);  // left, not lost
}

TEST(Dashboard, SuccessTableHasEveryStage) {
  RunSummary s;
  s.stages.resize(2);
  s.stages[0].bound = 4;
  s.stages[1].bound = 2;
  s.stages[1].verified_success = 0.97;
  s.stages[1].mean_impulse = std::numeric_limits<double>::quiet_NaN();
  const Json t = SuccessTableJson(s);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[1]["bound"].get<double>(), 2.0);
  EXPECT_EQ(t[1]["verified_success"].get<double>(), 0.97);
  EXPECT_TRUE(t[1]["mean_impulse"].is_null());
}

}  // namespace
}  // namespace attractor::dashboard
