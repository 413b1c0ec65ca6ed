// The pure parts of the web dashboard (`attractor-evaluator serve`,
// evaluator/dashboard_server.h): the --listen address, Server-Sent Events
// framing, the JSON the page reads (README "Watch a run live") and how a run
// says where it is (its status). No I/O here: the server reads the run files
// through common/run and hands the results to these functions.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/dds/participant.h"
#include "common/run/run_dir.h"

namespace attractor::dashboard {

using Json = nlohmann::ordered_json;

// Where the server listens.
struct ListenAddress {
  std::string host;      // dotted IPv4
  uint16_t port = 0;     // 0: any free port
  bool loopback = true;  // host is in 127.0.0.0/8
};
// Parses "ADDR:PORT": ADDR a dotted IPv4 address or "localhost" (127.0.0.1),
// PORT a whole number in [0, 65535] (0: any free port). Throws InputError
// (one line naming the value) otherwise: no port, a bad port, a host name,
// an IPv6 address.
ListenAddress ParseListen(const std::string& text);

// One Server-Sent Events message: "id: ID", "event: EVENT", a "data: " line
// per line of data, then an empty line (the SSE framing: a newline inside
// data must not end the message).
std::string SseMessage(const std::string& event, const std::string& data, uint64_t id);
// A comment line (keeps a connection alive; the browser ignores it).
std::string SseComment(const std::string& text);

// eval.csv's columns as the page reads them: the names eval.csv has.
const std::vector<std::string>& CurveColumns();
// Rows from..end of curve as {"from": from, "columns": CurveColumns(),
// "rows": [[value per column], ...]}.
Json CurveJson(const std::vector<CurveRow>& curve, size_t from = 0);

// A run's status: "no data yet", "running", "completed", "interrupted",
// "failed", "stopped", "ended" (state), and why (reason, may be empty).
struct Status {
  std::string state;
  std::string reason;
};
// What the status is derived from.
struct StatusInputs {
  bool has_dir = false;                      // a run directory (else DDS only)
  size_t points = 0;                         // evaluations seen (eval.csv rows or EvalReports)
  bool dds_running = false;                  // dds.json says "running"
  std::optional<RunSummary> summary;         // summary.json
  std::optional<EvaluatorCounts> evaluator;  // evaluator.json
  double seconds_since_change = 0.0;         // since eval.csv or dds.json last changed
  double stale_after = 60.0;                 // no change for this long: not running
  bool learner_alive = false;                // a learner peer is alive (DDS)
  bool learner_seen = false;                 // a learner peer was ever seen (DDS)
};
// summary.json's own status if it has one; else with summary.json:
// "completed" when evaluator.json says the learner's final policy arrived
// (or there is no evaluator.json: an in-process run), "interrupted" when it
// did not; without it: "running" while files change (or a learner peer is
// alive), "stopped" when they have not for stale_after seconds, and "no data
// yet" without any evaluation.
Status DeriveStatus(const StatusInputs& in);

// summary.json's stages as the success table: [{"bound", "success",
// "verified_success", "episodes", "env_steps", "episodes_to_90", ...}].
Json SuccessTableJson(const RunSummary& summary);
// dds.json's counters as the page reads them (DdsJson's keys).
Json DdsStatsJson(const DdsRunStats& stats);
// evaluator.json's counters.
Json EvaluatorCountsJson(const EvaluatorCounts& counts);

// Trajectories per second per actor id between two dds.json readings
// seconds apart (used_per_actor); an actor only in now counts from 0.
std::map<uint32_t, double> ActorRates(const DdsRunStats& before, const DdsRunStats& now,
                                      double seconds);

// A participant of the run's DDS domain as the dashboard tracks it.
struct PeerState {
  std::string name;
  std::string guid;
  bool alive = true;
  bool dropped = false;  // lease expired: vanished without leaving (a fault)
};
// What changed between two looks at the peers.
struct PeerEvent {
  std::string kind;  // "joined", "left", "lost" (lease expired: killed or cut off)
  std::string name;
  std::string guid;
};
// Updates known (by GUID prefix) from now and returns the changes: a new
// alive peer "joined", an alive one that is now gone "left" or, when its
// lease expired, "lost". Peers named like ours (self_guid) are skipped.
std::vector<PeerEvent> UpdatePeers(std::map<std::string, PeerState>& known,
                                   const std::vector<dds::DiscoveredPeer>& now,
                                   const std::string& self_guid);
// The role of a participant name: "actor K", "learner", "evaluator", or the
// name itself.
std::string PeerRole(const std::string& name);
// Per role: peers seen, alive now, lost (faults), restarts (peers seen with
// that name beyond the first): [{"role", "name", "seen", "alive", "lost",
// "restarts"}], by name.
Json PeersJson(const std::map<std::string, PeerState>& known);

}  // namespace attractor::dashboard
