#include "evaluator/dashboard.h"

#include <arpa/inet.h>

#include <charconv>
#include <cmath>
#include <set>
#include <sstream>

#include "common/errors.h"

namespace attractor::dashboard {
namespace {

// A double for JSON: non-finite values become null.
Json Num(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

}  // namespace

ListenAddress ParseListen(const std::string& text) {
  auto bad = [&](const std::string& why) {
    return InputError("--listen '" + text + "': " + why +
                      " (expected ADDR:PORT, e.g. 127.0.0.1:8080)");
  };
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos) throw bad("no port");
  std::string host = text.substr(0, colon);
  const std::string port_text = text.substr(colon + 1);
  if (host.find(':') != std::string::npos || host.find('[') != std::string::npos)
    throw bad("IPv6 is not supported");
  if (host == "localhost") host = "127.0.0.1";
  in_addr addr{};
  // inet_pton takes only the four-part dotted form (no "127.1", no hex).
  if (host.empty() || inet_pton(AF_INET, host.c_str(), &addr) != 1)
    throw bad("'" + host + "' is not a dotted IPv4 address");
  unsigned port = 0;
  const auto r = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (port_text.empty() || r.ec != std::errc() || r.ptr != port_text.data() + port_text.size() ||
      port > 65535)
    throw bad("port '" + port_text + "' is not a whole number in [0, 65535]");
  ListenAddress out;
  out.host = host;
  out.port = static_cast<uint16_t>(port);
  out.loopback = (ntohl(addr.s_addr) >> 24) == 127;
  return out;
}

std::string SseMessage(const std::string& event, const std::string& data, uint64_t id) {
  std::string out = "id: " + std::to_string(id) + "\nevent: " + event + "\n";
  size_t start = 0;
  // Each line of data on its own "data:" line; \r\n and \r end lines too.
  for (;;) {
    const size_t end = data.find_first_of("\r\n", start);
    out += "data: " + data.substr(start, end == std::string::npos ? end : end - start) + "\n";
    if (end == std::string::npos) break;
    start = end + 1;
    if (data[end] == '\r' && start < data.size() && data[start] == '\n') ++start;
  }
  return out + "\n";
}

std::string SseComment(const std::string& text) { return ": " + text + "\n\n"; }

const std::vector<std::string>& CurveColumns() {
  static const std::vector<std::string> columns = {"stage",
                                                   "bound",
                                                   "episode",
                                                   "global_episode",
                                                   "env_steps",
                                                   "success",
                                                   "verified_success",
                                                   "mean_return",
                                                   "std_return",
                                                   "mean_control_time",
                                                   "mean_impulse",
                                                   "wall_seconds"};
  return columns;
}

Json CurveJson(const std::vector<CurveRow>& curve, size_t from) {
  Json rows = Json::array();
  for (size_t i = from; i < curve.size(); ++i) {
    const CurveRow& r = curve[i];
    rows.push_back({r.stage, Num(r.bound), r.episode, r.global_episode, Num(r.env_steps),
                    Num(r.success), Num(r.verified), Num(r.ret), Num(r.ret_std), Num(r.time),
                    Num(r.impulse), Num(r.wall)});
  }
  return {{"from", from}, {"columns", CurveColumns()}, {"rows", rows}};
}

Status DeriveStatus(const StatusInputs& in) {
  if (in.summary) {
    if (!in.summary->status.empty()) return {in.summary->status, in.summary->reason};
    if (!in.evaluator) return {"completed", "summary.json written (in-process run)"};
    if (in.evaluator->finished)
      return {"completed", "the evaluator evaluated the learner's final policy"};
    return {"interrupted",
            "the evaluator stopped before the learner's final policy (evaluator.json finished: "
            "false)"};
  }
  if (in.points == 0 && !in.dds_running && !in.learner_alive) return {"no data yet", ""};
  if (!in.has_dir) {
    if (in.learner_alive) return {"running", "the learner is on DDS"};
    if (in.learner_seen) return {"ended", "the learner left DDS"};
    return {"running", "evaluation reports arrive over DDS"};
  }
  if (in.learner_alive || in.seconds_since_change < in.stale_after)
    return {"running", "no summary.json yet"};
  std::ostringstream why;
  why << "no summary.json and no change for " << static_cast<long>(in.seconds_since_change)
      << " s (the evaluator did not finish)";
  return {"stopped", why.str()};
}

Json SuccessTableJson(const RunSummary& s) {
  Json stages = Json::array();
  for (const SummaryStage& st : s.stages)
    stages.push_back({{"bound", Num(st.bound)},
                      {"success", Num(st.success)},
                      {"verified_success", Num(st.verified_success)},
                      {"episodes", st.episodes},
                      {"env_steps", st.env_steps},
                      {"episodes_to_90", st.episodes_to_90},
                      {"env_steps_to_90", st.env_steps_to_90},
                      {"mean_return", Num(st.mean_return)},
                      {"mean_control_time", Num(st.mean_control_time)},
                      {"mean_impulse", Num(st.mean_impulse)}});
  return stages;
}

Json DdsStatsJson(const DdsRunStats& s) {
  Json per = Json::object();
  for (const auto& [id, n] : s.used_per_actor) per[std::to_string(id)] = n;
  return {{"trajectories", s.trajectories},
          {"used", s.used},
          {"stale", s.stale},
          {"rejected", s.rejected},
          {"last_rejection", s.last_rejection},
          {"rejected_by_reason", s.rejected_by_reason},
          {"used_env_steps", s.used_env_steps},
          {"updates", s.updates},
          {"updates_per_env_step", Num(s.UpdatesPerEnvStep())},
          {"publications", s.publications},
          {"mean_staleness", Num(s.mean_staleness)},
          {"max_staleness", s.max_staleness},
          {"max_actors", s.max_actors},
          {"max_foreign_writers", s.max_foreign_writers},
          {"foreign_writers", s.foreign_writers},
          {"lost", s.lost},
          {"go_on", s.go_on},
          {"used_per_actor", per},
          {"used_other_actors", s.used_other_actors},
          {"running", s.running}};
}

Json EvaluatorCountsJson(const EvaluatorCounts& c) {
  return {
      {"received", c.received}, {"evaluated", c.evaluated}, {"skipped", c.skipped_versions.size()},
      {"rejected", c.rejected}, {"rewinds", c.rewinds},     {"rewound_rows", c.rewound_rows},
      {"finished", c.finished}};
}

std::map<uint32_t, double> ActorRates(const DdsRunStats& before, const DdsRunStats& now,
                                      double seconds) {
  std::map<uint32_t, double> rates;
  if (!(seconds > 0.0)) return rates;
  for (const auto& [id, n] : now.used_per_actor) {
    const auto it = before.used_per_actor.find(id);
    const int64_t prev = it == before.used_per_actor.end() ? 0 : it->second;
    rates[id] = static_cast<double>(std::max<int64_t>(0, n - prev)) / seconds;
  }
  return rates;
}

std::vector<PeerEvent> UpdatePeers(std::map<std::string, PeerState>& known,
                                   const std::vector<dds::DiscoveredPeer>& now,
                                   const std::string& self_guid) {
  std::vector<PeerEvent> events;
  for (const dds::DiscoveredPeer& p : now) {
    if (p.guid == self_guid) continue;
    auto it = known.find(p.guid);
    if (it == known.end()) {
      // A peer first seen already gone joined and left between two looks.
      known[p.guid] = {p.name, p.guid, p.alive, p.dropped};
      events.push_back({"joined", p.name, p.guid});
      if (!p.alive) events.push_back({p.dropped ? "lost" : "left", p.name, p.guid});
      continue;
    }
    PeerState& k = it->second;
    if (k.alive && !p.alive) events.push_back({p.dropped ? "lost" : "left", p.name, p.guid});
    k.alive = p.alive;
    k.dropped = p.dropped;
    if (!p.name.empty()) k.name = p.name;
  }
  return events;
}

std::string PeerRole(const std::string& name) {
  const std::string actor = "attractor-actor-";
  if (name.rfind(actor, 0) == 0) return "actor " + name.substr(actor.size());
  if (name == "attractor-learner") return "learner";
  if (name == "attractor-evaluator") return "evaluator";
  return name.empty() ? "(unnamed)" : name;
}

Json PeersJson(const std::map<std::string, PeerState>& known) {
  struct Tally {
    int seen = 0, alive = 0, lost = 0;
  };
  std::map<std::string, Tally> by_name;
  for (const auto& [guid, p] : known) {
    Tally& t = by_name[p.name];
    ++t.seen;
    if (p.alive) ++t.alive;
    if (!p.alive && p.dropped) ++t.lost;
  }
  Json out = Json::array();
  for (const auto& [name, t] : by_name)
    out.push_back({{"role", PeerRole(name)},
                   {"name", name},
                   {"seen", t.seen},
                   {"alive", t.alive},
                   {"lost", t.lost},
                   {"restarts", t.seen - 1}});
  return out;
}

}  // namespace attractor::dashboard
