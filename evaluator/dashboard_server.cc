#include "evaluator/dashboard_server.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <sstream>
#include <thread>

#include "common/dds/topics.h"
#include "common/errors.h"
#include "common/run/run_dir.h"
#include "evaluator/dashboard.h"
#include "evaluator/web_assets.h"

// Last: it includes <resolv.h>, whose _res macro breaks Eigen's headers.
#include <httplib.h>

namespace attractor::dashboard {
namespace {

namespace fs = std::filesystem;
using SteadyTime = std::chrono::steady_clock::time_point;

SteadyTime Now() { return std::chrono::steady_clock::now(); }
double SecondsBetween(SteadyTime a, SteadyTime b) {
  return std::chrono::duration<double>(b - a).count();
}

// A file's identity for change detection: existence, size, modification time.
struct Stamp {
  bool exists = false;
  uintmax_t size = 0;
  fs::file_time_type mtime{};
  bool operator==(const Stamp&) const = default;
};
Stamp StampOf(const fs::path& p) {
  std::error_code ec;
  Stamp s;
  const auto status = fs::status(p, ec);
  if (ec || !fs::is_regular_file(status)) return s;
  s.exists = true;
  s.size = fs::file_size(p, ec);
  s.mtime = fs::last_write_time(p, ec);
  return s;
}

// One run the page shows: a run directory, DDS, or both.
struct Run {
  std::string name;
  std::string dir;  // empty: DDS only
  bool dds = false;
  std::vector<CurveRow> curve;
  std::optional<RunConfig> config;
  std::optional<DdsRunStats> stats;
  SteadyTime stats_time{};
  std::map<uint32_t, double> rates;
  std::optional<EvaluatorCounts> evaluator;
  std::optional<RunSummary> summary;
  bool switch_png = false;
  std::map<std::string, Stamp> stamps;       // by file name
  std::optional<SteadyTime> eval_cut_since;  // eval.csv's last line cut since then
  SteadyTime last_change = Now();
  std::map<std::string, std::string> errors;  // file -> why it does not read
  std::map<std::string, PeerState> peers;     // DDS, by GUID prefix
  std::deque<Json> events;                    // peer events, newest last
  SteadyTime dds_start = Now();
  Status status;
};

// The state of every run and the SSE event log, under one mutex.
class Dashboard {
 public:
  explicit Dashboard(const ServeOptions& o) : o_(o) {
    std::map<std::string, int> used;
    for (const std::string& dir : o.run_dirs) {
      Run r;
      r.dir = dir;
      std::string name = fs::path(dir).lexically_normal().filename().string();
      if (name.empty() || name == ".")
        name = fs::path(dir).lexically_normal().parent_path().filename().string();
      if (name.empty()) name = "run";
      if (int n = ++used[name]; n > 1) name += "-" + std::to_string(n);
      r.name = name;
      runs_.push_back(std::move(r));
    }
    if (!o.participant.run_id.empty()) {
      // DDS attaches to the one run directory, or the one named like the run id.
      for (size_t i = 0; i < runs_.size(); ++i)
        if (runs_[i].name == o.participant.run_id) dds_run_ = i;
      if (dds_run_ == kNone && runs_.size() == 1) dds_run_ = 0;
      if (dds_run_ == kNone) {
        Run r;
        r.name = o.participant.run_id;
        runs_.push_back(std::move(r));
        dds_run_ = runs_.size() - 1;
      }
      runs_[dds_run_].dds = true;
    }
  }

  // Joins the run's DDS domain (loopback-only default participant, or the
  // flags' profile / discovery server).
  void StartDds() {
    if (dds_run_ == kNone) return;
    dds::ParticipantOptions p = o_.participant;
    p.name = "attractor-dashboard";
    participant_ = dds::MakeParticipant(p);
    dds::ReaderOptions ro;
    ro.log = [](const std::string&) {};  // counted, shown on the page
    reports_ = std::make_unique<dds::EnvelopeReader>(participant_, pb::PAYLOAD_KIND_EVAL_REPORT,
                                                     std::move(ro));
    std::lock_guard<std::mutex> lock(mu_);
    runs_[dds_run_].dds_start = Now();
  }

  // One look at every source; pushes what changed.
  void Poll() {
    std::lock_guard<std::mutex> lock(mu_);
    for (Run& r : runs_) {
      if (!r.dir.empty()) PollFiles(r);
      if (r.dds) PollDds(r);
      UpdateStatus(r);
    }
  }

  void Stop() {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
    cv_.notify_all();
  }

  void Routes(httplib::Server& server) {
    for (const WebAsset& a : WebAssets()) {
      const WebAsset asset = a;
      server.Get(asset.url, [asset](const httplib::Request&, httplib::Response& res) {
        res.set_content(reinterpret_cast<const char*>(asset.data), asset.size, asset.type);
        res.set_header("Cache-Control", "no-cache");
      });
    }
    server.Get("/api/runs", [this](const httplib::Request&, httplib::Response& res) {
      Json list = Json::array();
      {
        std::lock_guard<std::mutex> lock(mu_);
        for (const Run& r : runs_) list.push_back(RunEntry(r));
      }
      SendJson(res, list);
    });
    server.Get(R"(/api/runs/([^/]+)/eval)",
               [this](const httplib::Request& req, httplib::Response& res) {
                 size_t from = 0;
                 if (req.has_param("from")) {
                   try {
                     from = std::stoul(req.get_param_value("from"));
                   } catch (const std::exception&) {
                     res.status = 400;
                     return;
                   }
                 }
                 WithRun(req, res, [&](const Run& r) {
                   Json j = CurveJson(r.curve, std::min(from, r.curve.size()));
                   j["run"] = r.name;
                   return j;
                 });
               });
    server.Get(R"(/api/runs/([^/]+)/dds)",
               [this](const httplib::Request& req, httplib::Response& res) {
                 WithRun(req, res, [&](const Run& r) { return DdsPayload(r); });
               });
    server.Get(R"(/api/runs/([^/]+)/status)",
               [this](const httplib::Request& req, httplib::Response& res) {
                 WithRun(req, res, [&](const Run& r) { return StatusPayload(r); });
               });
    server.Get(R"(/api/runs/([^/]+)/switch.png)",
               [this](const httplib::Request& req, httplib::Response& res) {
                 std::string path;
                 {
                   std::lock_guard<std::mutex> lock(mu_);
                   const Run* r = Find(req.matches[1]);
                   if (r && !r->dir.empty()) path = RunFile(r->dir, "switch.png");
                 }
                 std::ifstream in(path, std::ios::binary);
                 if (path.empty() || !in) {
                   res.status = 404;
                   return;
                 }
                 std::stringstream bytes;
                 bytes << in.rdbuf();
                 res.set_content(bytes.str(), "image/png");
                 res.set_header("Cache-Control", "no-cache");
               });
    server.Get("/api/events", [this](const httplib::Request&, httplib::Response& res) {
      res.set_header("Cache-Control", "no-cache");
      uint64_t next = 0;
      {
        std::lock_guard<std::mutex> lock(mu_);
        next = next_id_;
      }
      auto last_write = std::make_shared<SteadyTime>(Now());
      res.set_chunked_content_provider(
          "text/event-stream",
          [this, next, last_write, first = true](size_t, httplib::DataSink& sink) mutable {
            std::string out;
            if (first) {
              out = "retry: 1000\n" + SseComment("attractor-evaluator serve");
              first = false;
            }
            {
              std::unique_lock<std::mutex> lock(mu_);
              cv_.wait_for(lock, std::chrono::seconds(1),
                           [&] { return stopping_ || next_id_ > next || !out.empty(); });
              if (stopping_) {
                sink.done();
                return true;
              }
              for (const auto& [id, text] : log_)
                if (id >= next) out += text;
              next = next_id_;
            }
            if (out.empty() && SecondsBetween(*last_write, Now()) > 10) out = SseComment("alive");
            if (out.empty()) return true;
            *last_write = Now();
            return sink.write(out.data(), out.size());
          });
    });
  }

 private:
  static constexpr size_t kNone = static_cast<size_t>(-1);
  static constexpr size_t kLogSize = 2000;  // SSE messages kept
  static constexpr size_t kPeerEvents = 200;

  // Adds an SSE message (mu_ held).
  void Push(const std::string& event, Json data) {
    log_.emplace_back(
        next_id_,
        SseMessage(event, data.dump(-1, ' ', false, Json::error_handler_t::replace), next_id_));
    ++next_id_;
    while (log_.size() > kLogSize) log_.pop_front();
    cv_.notify_all();
  }

  static void SendJson(httplib::Response& res, const Json& j) {
    res.set_content(j.dump(-1, ' ', false, Json::error_handler_t::replace), "application/json");
    res.set_header("Cache-Control", "no-cache");
  }

  const Run* Find(const std::string& name) const {
    for (const Run& r : runs_)
      if (r.name == name) return &r;
    return nullptr;
  }

  template <class F>
  void WithRun(const httplib::Request& req, httplib::Response& res, F&& f) {
    Json j;
    {
      std::lock_guard<std::mutex> lock(mu_);
      const Run* r = Find(req.matches[1]);
      if (!r) {
        res.status = 404;
        SendJson(res, {{"error", "no run named '" + std::string(req.matches[1]) + "'"}});
        return;
      }
      j = f(*r);
    }
    SendJson(res, j);
  }

  // Reads a run file through common/run when it changed; records why not.
  template <class Read>
  bool Reread(Run& r, const std::string& file, Read&& read) {
    const Stamp now = StampOf(fs::path(r.dir) / file);
    Stamp& before = r.stamps[file];
    if (now == before) return false;
    before = now;
    r.last_change = Now();
    r.errors.erase(file);
    if (!now.exists) return read(nullptr), true;
    try {
      const std::string path = RunFile(r.dir, file);
      read(&path);
    } catch (const std::exception& e) {
      r.errors[file] = e.what();
    }
    return true;
  }

  void PollFiles(Run& r) {
    Reread(r, "eval.csv", [&](const std::string* path) {
      std::vector<CurveRow> curve;
      if (path) {
        try {
          curve = ReadCurve(*path);
          r.eval_cut_since.reset();
        } catch (const InputError& e) {
          const std::string why = e.what();
          // A header alone (no evaluation yet) is no data, not an error.
          if (why.find("has no episodes") != std::string::npos) {
            curve.clear();
          } else if (why.find("truncated") != std::string::npos &&
                     (!r.eval_cut_since || SecondsBetween(*r.eval_cut_since, Now()) < 2.0)) {
            // A line being appended: read again at the next look; an error
            // only if it stays cut for 2 s (a writer that died mid-line).
            if (!r.eval_cut_since) r.eval_cut_since = Now();
            r.stamps["eval.csv"] = Stamp{};
            return;
          } else {
            throw;
          }
        }
      }
      // The rows are the old ones and more, or a rewound curve (sent whole).
      size_t from = curve.size() >= r.curve.size() ? r.curve.size() : 0;
      for (size_t i = 0; i < std::min(from, curve.size()); ++i)
        if (curve[i].global_episode != r.curve[i].global_episode) from = 0;
      r.curve = std::move(curve);
      if (from == r.curve.size() && from > 0) return;
      Json j = CurveJson(r.curve, from);
      j["run"] = r.name;
      Push("eval", std::move(j));
    });
    const bool stats = Reread(r, "dds.json", [&](const std::string* path) {
      if (!path) return r.stats.reset();
      DdsRunStats s = ReadDdsJson(*path);
      const SteadyTime t = Now();
      if (r.stats) r.rates = ActorRates(*r.stats, s, SecondsBetween(r.stats_time, t));
      r.stats = s;
      r.stats_time = t;
    });
    const bool ev = Reread(r, "evaluator.json", [&](const std::string* path) {
      if (path)
        r.evaluator = ReadEvaluatorJson(*path);
      else
        r.evaluator.reset();
    });
    if (stats || ev) Push("dds", DdsPayload(r));
    bool changed = Reread(r, "summary.json", [&](const std::string* path) {
      if (path)
        r.summary = ReadSummary(*path);
      else
        r.summary.reset();
    });
    changed |= Reread(r, "config.toml", [&](const std::string* path) {
      if (path)
        r.config = ReadRunConfig(*path);
      else
        r.config.reset();
    });
    changed |=
        Reread(r, "switch.png", [&](const std::string* path) { r.switch_png = path != nullptr; });
    if (changed) Push("status", StatusPayload(r));
  }

  void PollDds(Run& r) {
    // Evaluation reports make the curve of a run without a directory.
    bool grew = false;
    const size_t from = r.curve.size();
    while (auto got = reports_->TryPop()) {
      if (!r.dir.empty()) continue;
      const auto& rep = got->As<pb::EvalReport>();
      CurveRow row;
      row.bound = rep.episode().bound();
      row.stage = r.curve.empty() ? 0 : r.curve.back().stage + (r.curve.back().bound != row.bound);
      row.global_episode = static_cast<int>(rep.episode_index());
      row.env_steps = static_cast<double>(rep.env_steps());
      row.success = rep.success();
      row.verified = rep.verified_success();
      row.ret = rep.mean_return();
      row.ret_std = rep.std_return();
      row.wall = SecondsBetween(r.dds_start, Now());
      r.curve.push_back(row);
      grew = true;
    }
    if (grew) {
      Json j = CurveJson(r.curve, from);
      j["run"] = r.name;
      Push("eval", std::move(j));
    }
    const auto events = UpdatePeers(r.peers, participant_->Peers(), participant_->guid_prefix());
    for (const PeerEvent& e : events) {
      r.events.push_back({{"seconds", SecondsBetween(r.dds_start, Now())},
                          {"kind", e.kind},
                          {"role", PeerRole(e.name)},
                          {"name", e.name},
                          {"guid", e.guid}});
      if (r.events.size() > kPeerEvents) r.events.pop_front();
    }
    if (!events.empty()) Push("dds", DdsPayload(r));
  }

  StatusInputs InputsOf(const Run& r) const {
    StatusInputs in;
    in.has_dir = !r.dir.empty();
    in.points = r.curve.size();
    in.dds_running = r.stats && r.stats->running;
    in.summary = r.summary;
    in.evaluator = r.evaluator;
    in.seconds_since_change = SecondsBetween(r.last_change, Now());
    in.stale_after = o_.stale_after;
    for (const auto& [guid, p] : r.peers) {
      if (PeerRole(p.name) != "learner") continue;
      in.learner_seen = true;
      in.learner_alive |= p.alive;
    }
    return in;
  }

  void UpdateStatus(Run& r) {
    const Status s = DeriveStatus(InputsOf(r));
    if (s.state == r.status.state && s.reason == r.status.reason) return;
    r.status = s;
    Push("status", StatusPayload(r));
  }

  Json RunEntry(const Run& r) const {
    return {{"name", r.name},
            {"dir", r.dir},
            {"dds", r.dds},
            {"state", r.status.state},
            {"reason", r.status.reason},
            {"points", r.curve.size()}};
  }

  Json DdsPayload(const Run& r) const {
    Json rates = Json::object();
    for (const auto& [id, v] : r.rates) rates[std::to_string(id)] = v;
    Json events = Json::array();
    for (const Json& e : r.events) events.push_back(e);
    return {{"run", r.name},
            {"stats", r.stats ? DdsStatsJson(*r.stats) : Json(nullptr)},
            {"actor_rates", rates},
            {"evaluator", r.evaluator ? EvaluatorCountsJson(*r.evaluator) : Json(nullptr)},
            {"dds", r.dds},
            {"peers", PeersJson(r.peers)},
            {"events", events}};
  }

  Json StatusPayload(const Run& r) const {
    Json config = nullptr;
    if (r.config)
      config = {{"algo", r.config->algo},
                {"from", r.config->from},
                {"to", r.config->to},
                {"seed", r.config->seed},
                {"bounds", r.config->bounds},
                {"episodes", r.config->episodes},
                {"system", r.config->system_name}};
    Json current = nullptr;
    if (!r.curve.empty()) {
      const CurveRow& last = r.curve.back();
      current = {{"stage", last.stage},
                 {"bound", last.bound},
                 {"episode", last.episode},
                 {"global_episode", last.global_episode}};
    }
    Json summary = nullptr;
    if (r.summary)
      summary = {{"wall_seconds", r.summary->wall_seconds},
                 {"rejected", r.summary->rejected},
                 {"refused_updates", r.summary->refused_updates},
                 {"stages", SuccessTableJson(*r.summary)}};
    Json errors = Json::object();
    for (const auto& [file, why] : r.errors) errors[file] = why;
    return {{"run", r.name},
            {"dir", r.dir},
            {"state", r.status.state},
            {"reason", r.status.reason},
            {"points", r.curve.size()},
            {"config", config},
            {"current", current},
            {"summary", summary},
            {"switch_png", r.switch_png},
            {"errors", errors}};
  }

  const ServeOptions& o_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::vector<Run> runs_;
  size_t dds_run_ = kNone;
  std::deque<std::pair<uint64_t, std::string>> log_;  // (id, SSE message)
  uint64_t next_id_ = 1;
  std::shared_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::EnvelopeReader> reports_;
};

// Each run directory must be a readable directory.
void CheckRunDirs(const std::vector<std::string>& dirs) {
  for (const std::string& dir : dirs) {
    std::error_code ec;
    const auto st = fs::status(dir, ec);
    if (ec || !fs::exists(st)) throw InputError("run directory '" + dir + "' does not exist");
    if (!fs::is_directory(st)) throw InputError("run directory '" + dir + "' is not a directory");
    fs::directory_iterator it(dir, ec);
    if (ec) throw InputError("cannot read run directory '" + dir + "': " + ec.message());
  }
}

// Only SO_REUSEADDR (cpp-httplib's default adds SO_REUSEPORT, which would let
// a second server share a port in use).
void SocketOptions(int sock) {
  int yes = 1;
  setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
}

// Binds a socket as the server will, to name the reason a bind fails.
void ProbeBind(const ListenAddress& a, const std::string& spec) {
  const int sock = socket(AF_INET, SOCK_STREAM, 0);
  if (sock < 0) return;
  SocketOptions(sock);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(a.port);
  inet_pton(AF_INET, a.host.c_str(), &addr.sin_addr);
  const int rc = bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  const int err = errno;
  close(sock);
  if (rc != 0) throw InputError("cannot listen on " + spec + ": " + std::strerror(err));
}

}  // namespace

int RunServe(const ServeOptions& o, std::ostream& out, std::ostream& err,
             const std::atomic<bool>* stop) {
  if (o.run_dirs.empty() && o.participant.run_id.empty())
    throw InputError("serve needs a RUN_DIR or --run-id");
  const ListenAddress listen = ParseListen(o.listen);
  CheckRunDirs(o.run_dirs);
  if (!listen.loopback)
    err << "attractor-evaluator serve: WARNING: listening on " << listen.host
        << ", not loopback: the page has no authentication; anyone who reaches this address "
           "sees the runs\n"
        << std::flush;
  const std::string spec = listen.host + ":" + std::to_string(listen.port);
  ProbeBind(listen, spec);

  Dashboard dash(o);
  httplib::Server server;
  server.set_socket_options(SocketOptions);
  server.new_task_queue = [] { return new httplib::ThreadPool(16); };
  dash.Routes(server);
  int port = listen.port;
  if (listen.port == 0) {
    port = server.bind_to_any_port(listen.host);
    if (port < 0) throw InputError("cannot listen on " + spec);
  } else if (!server.bind_to_port(listen.host, listen.port)) {
    throw InputError("cannot listen on " + spec);
  }
  dash.StartDds();
  dash.Poll();
  std::thread http([&] { server.listen_after_bind(); });
  out << "serving http://" << listen.host << ":" << port << "/ (" << o.run_dirs.size()
      << " run directories"
      << (o.participant.run_id.empty() ? "" : ", DDS run '" + o.participant.run_id + "'") << ")\n"
      << std::flush;
  const auto period = std::chrono::duration<double>(o.poll_seconds);
  while (!(stop && stop->load())) {
    std::this_thread::sleep_for(period);
    dash.Poll();
  }
  dash.Stop();
  server.stop();
  http.join();
  return 0;
}

}  // namespace attractor::dashboard
