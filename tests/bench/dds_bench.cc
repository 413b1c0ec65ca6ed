// attractor-dds-bench: throughput of the distributed runtime on local DDS.
// The bench plays the learner: it publishes one PolicySnapshot (a freshly
// initialised DDPG actor network, Duffing, SA->LA at F = 4, no per-version
// limit), spawns 1 and then 2 real attractor-actor processes per --envs value
// and reads their trajectories:
//   - environment steps and trajectories per second over a window after a
//     warm-up, and the scaling efficiency rate(2 actors) / (2 rate(1 actor));
//   - learner ingest: every trajectory the reader takes is checked against
//     its sender's sequence (header.sequence_number, per actor); a gap is a
//     lost trajectory and fails the bench (exit 1).
//   - start-up: per actor, the seconds from its spawn to its first trajectory
//     received (an upper bound of spawn -> first policy), and the actor's own
//     "first policy ... s after joining" (from its log);
// Then a final snapshot ends the actors; any still running after a bounded
// wait is killed, as is every actor on error or interruption.
// Last, policy broadcast latency: the snapshot (a DDPG actor) published
// --latency-samples times by the bench's participant until a second
// participant of this process pops it (validated, parsed), p50 and p99, and
// how long the two took to match. Fast DDS's intra-process delivery is off
// (unless --intraprocess), so the snapshot goes through the UDP loopback
// transport as it does to actor processes (BM_PolicyBroadcastLatency keeps
// intra-process delivery, which a secured participant does not use).
// Participants are the default loopback-only ones (common/dds/participant.h);
// the domain id comes from the pid, the run id is unique per run.
// --dds-security DIR (deploy/security init DIR --actors 2): every participant
// is secured (the bench as "learner", the actors as actor-K, the latency
// reader as "actor"), to compare with the same bench unsecured
// (tests/bench/dds_security_bench.sh runs both, interleaved).
//
// Run: build/bin/attractor-dds-bench --actor build/bin/attractor-actor
//        --basin-model FILE [--envs 1,15] [--warmup-seconds 2] [--seconds 10]
//        [--latency-samples 200] [--dds-security DIR] [--json]
// Figures and the machine they came from are recorded in README.
#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fastrtps/attributes/LibrarySettingsAttributes.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "attractor.pb.h"
#include "common/basins/build.h"
#include "common/basins/reward_basins.h"
#include "common/cli/system_flags.h"
#include "common/config.h"
#include "common/dds/participant.h"
#include "common/dds/topics.h"
#include "common/episode.h"
#include "common/errors.h"
#include "common/policy/mlp_policy.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
#include "learner/ddpg.h"

namespace attractor {
namespace {

constexpr char kProgram[] = "attractor-dds-bench";
using Clock = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) {
  if (g_stop.exchange(true)) std::_Exit(130);  // actors die with us (PR_SET_PDEATHSIG)
}

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Options {
  std::string actor;
  std::string basin_model;
  std::string envs = "1,15";
  double warmup = 2.0;
  double seconds = 10.0;
  double start_timeout = 60.0;  // for the first trajectory of every actor
  double exit_timeout = 10.0;   // for actors to exit after the final snapshot
  std::string algo = "ddpg";
  uint64_t seed = 1;
  int domain = -1;  // -1: from the pid
  bool json = false;
  std::string security;       // credentials folder; empty: unsecured
  int latency_samples = 200;  // 0: no latency phase
  bool intraprocess = false;  // keep Fast DDS's intra-process delivery
};

std::vector<int> ParseEnvs(const std::string& text) {
  std::vector<int> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || v < 1 || v > 100000)
      throw InputError("--envs: '" + item + "' is not an integer in 1..100000 (in '" + text + "')");
    out.push_back(v);
  }
  if (out.empty()) throw InputError("--envs: empty list");
  return out;
}

// CPU seconds (user + system) of a live process, from /proc; -1 if gone.
double ProcessCpuSeconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto close = stat.rfind(')');
  if (close == std::string::npos) return -1.0;
  std::istringstream fields(stat.substr(close + 2));
  std::string skip;
  for (int i = 0; i < 11; ++i) fields >> skip;  // fields 3..13
  double utime = 0, stime = 0;                  // fields 14, 15
  if (!(fields >> utime >> stime)) return -1.0;
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// Busy CPU seconds of the whole machine (all cores), from /proc/stat.
double MachineBusySeconds() {
  std::ifstream f("/proc/stat");
  std::string cpu;
  double user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0, steal = 0;
  if (!(f >> cpu >> user >> nice >> system >> idle >> iowait >> irq >> softirq >> steal) ||
      cpu != "cpu")
    return 0.0;
  return (user + nice + system + irq + softirq + steal) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double SelfCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string Tail(const std::string& path, int lines) {
  std::ifstream f(path);
  std::vector<std::string> all;
  for (std::string line; std::getline(f, line);) all.push_back(line);
  std::string out;
  for (std::size_t i = all.size() > static_cast<std::size_t>(lines) ? all.size() - lines : 0;
       i < all.size(); ++i)
    out += "  " + all[i] + "\n";
  return out;
}

// The actor processes of one run. Each is forked and exec'd with stdout and
// stderr into its log file and PR_SET_PDEATHSIG = SIGKILL, so none outlives
// the bench; the destructor kills and reaps whatever still runs.
class Actors {
 public:
  struct Child {
    pid_t pid = -1;
    std::string log;
    int status = 0;  // waitpid status once reaped
    bool reaped = false;
    bool killed = false;  // by us
  };

  ~Actors() { KillAll(); }

  void Spawn(const std::vector<std::string>& args, const std::string& log) {
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw std::runtime_error("cannot create " + log);
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid == 0) {  // child: async-signal-safe calls only
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(fd);
    if (pid < 0) throw std::runtime_error("fork failed");
    children_.push_back({pid, log});
  }

  // Reaps exited children; returns the index of one that exited, or -1.
  int Poll() {
    int exited = -1;
    for (std::size_t i = 0; i < children_.size(); ++i) {
      Child& c = children_[i];
      if (!c.reaped && waitpid(c.pid, &c.status, WNOHANG) == c.pid) {
        c.reaped = true;
        exited = static_cast<int>(i);
      }
    }
    return exited;
  }
  bool AllExited() {
    Poll();
    for (const Child& c : children_)
      if (!c.reaped) return false;
    return true;
  }
  void KillAll() {
    for (Child& c : children_) {
      if (c.reaped) continue;
      kill(c.pid, SIGKILL);
      waitpid(c.pid, &c.status, 0);
      c.reaped = c.killed = true;
    }
  }
  double CpuSeconds() const {
    double sum = 0;
    for (const Child& c : children_)
      if (!c.reaped) sum += std::max(0.0, ProcessCpuSeconds(c.pid));
    return sum;
  }
  const std::vector<Child>& children() const { return children_; }

  std::string Logs() const {
    std::string out;
    for (const Child& c : children_) out += "--- " + c.log + "\n" + Tail(c.log, 10);
    return out;
  }

 private:
  std::vector<Child> children_;
};

std::string Describe(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "killed by signal " + std::to_string(WTERMSIG(status));
  return "ended with status " + std::to_string(status);
}

// Everything one run needs from the setup.
struct Setup {
  Options options;
  std::string model_path;
  std::string log_dir;
  uint32_t domain = 0;
  pb::PolicySnapshot snapshot;  // version 0, not final
};

struct RunResult {
  int envs = 0;
  int actors = 0;
  double window = 0;  // measured seconds
  int64_t trajectories = 0;
  int64_t steps = 0;
  int64_t ingested = 0;                  // trajectories taken over the whole run
  int64_t lost = 0;                      // sequence gaps over the whole run
  int64_t out_of_order = 0;              // sequence not above the previous one
  int64_t rejected = 0;                  // invalid samples (envelope checks)
  int64_t unknown_sender = 0;            // sender id not one of our actors
  int64_t missed_at_start = 0;           // first sequence > 0 (before the match)
  std::size_t backlog = 0;               // samples queued, unvalidated, at the window's end
  std::vector<double> first_trajectory;  // per actor: spawn -> first trajectory taken, s
  std::vector<double> first_policy;      // per actor: its log's "first policy" after joining, s
  double actor_cpu = 0;                  // cores the actors used in the window
  double bench_cpu = 0;                  // cores this process used in the window
  double other_cpu = 0;                  // cores everything else on the machine used in the window
  double TrajectoryRate() const { return window > 0 ? trajectories / window : 0.0; }
  double StepRate() const { return window > 0 ? steps / window : 0.0; }
};

// Per-sender sequence bookkeeping.
struct Sequences {
  std::map<uint32_t, uint64_t> next;  // expected next sequence per sender
  RunResult* r;
  int actors;
  std::vector<Clock::time_point> spawned;  // per actor
  void Take(const dds::Received& got) {
    const uint32_t sender = got.envelope.header().sender_id();
    const uint64_t seq = got.envelope.header().sequence_number();
    ++r->ingested;
    if (sender >= static_cast<uint32_t>(actors) || got.As<pb::Trajectory>().actor_id() != sender) {
      ++r->unknown_sender;
      return;
    }
    auto it = next.find(sender);
    if (it == next.end()) {
      r->missed_at_start += static_cast<int64_t>(seq);
      next[sender] = seq + 1;
      r->first_trajectory[sender] = Since(spawned[sender]);
      return;
    }
    if (seq > it->second) r->lost += static_cast<int64_t>(seq - it->second);
    if (seq < it->second) {
      ++r->out_of_order;
      return;
    }
    it->second = seq + 1;
  }
};

RunResult RunOnce(const Setup& setup, int envs, int actors) {
  const Options& o = setup.options;
  RunResult r;
  r.envs = envs;
  r.actors = actors;
  dds::ParticipantOptions po;
  po.domain_id = setup.domain;
  po.run_id = "dds-bench-" + std::to_string(getpid()) + "-" +
              std::to_string(std::chrono::system_clock::now().time_since_epoch().count()) + "-e" +
              std::to_string(envs) + "-a" + std::to_string(actors);
  po.name = kProgram;
  po.security_dir = o.security;
  po.identity = "learner";
  auto participant = dds::MakeParticipant(po);
  dds::EnvelopeWriter policy(participant, pb::PAYLOAD_KIND_POLICY);
  dds::EnvelopeReader reader(participant, pb::PAYLOAD_KIND_TRAJECTORY);
  if (!policy.Publish(setup.snapshot.version(), setup.snapshot))
    throw std::runtime_error("DDS refused the policy snapshot");

  Actors procs;
  // Actors leave after idle_timeout without a new version: longer than the run.
  const double idle = o.start_timeout + o.warmup + o.seconds + o.exit_timeout + 30.0;
  Sequences seqs{{}, &r, actors, {}};
  r.first_trajectory.assign(actors, -1.0);
  r.first_policy.assign(actors, -1.0);
  for (int k = 0; k < actors; ++k) {
    const std::string log = setup.log_dir + "/actor-e" + std::to_string(envs) + "-a" +
                            std::to_string(actors) + "-" + std::to_string(k) + ".log";
    std::vector<std::string> args = {o.actor,
                                     "--basin-model",
                                     setup.model_path,
                                     "--run-id",
                                     po.run_id,
                                     "--dds-domain",
                                     std::to_string(setup.domain),
                                     "--actor-id",
                                     std::to_string(k),
                                     "--envs",
                                     std::to_string(envs),
                                     "--seed",
                                     std::to_string(o.seed),
                                     "--idle-timeout",
                                     cli::Str(idle)};
    if (!o.security.empty()) args.insert(args.end(), {"--dds-security", o.security});
    seqs.spawned.push_back(Clock::now());
    procs.Spawn(args, log);
  }
  auto fail = [&](const std::string& what) {
    procs.KillAll();
    throw std::runtime_error(what + " (envs " + std::to_string(envs) + ", " +
                             std::to_string(actors) + " actor(s))\n" + procs.Logs());
  };
  auto interrupted = [&] {
    procs.KillAll();
    throw std::runtime_error("interrupted");
  };
  auto check_alive = [&] {
    if (g_stop) interrupted();
    if (const int k = procs.Poll(); k >= 0)
      fail("actor " + std::to_string(k) + " " + Describe(procs.children()[k].status) +
           " before the final snapshot");
  };

  // Start: every actor has delivered a trajectory.
  const auto t_start = Clock::now();
  while (static_cast<int>(seqs.next.size()) < actors) {
    check_alive();
    if (Since(t_start) > o.start_timeout)
      fail("only " + std::to_string(seqs.next.size()) + " of " + std::to_string(actors) +
           " actors delivered a trajectory within " + cli::Str(o.start_timeout) + " s");
    if (auto got = reader.WaitPop(std::chrono::milliseconds(100))) seqs.Take(*got);
  }
  // Warm-up, then the window.
  const auto t_warm = Clock::now();
  while (Since(t_warm) < o.warmup) {
    check_alive();
    if (auto got = reader.WaitPop(std::chrono::milliseconds(20))) seqs.Take(*got);
  }
  const auto t0 = Clock::now();
  const double cpu0 = procs.CpuSeconds(), self0 = SelfCpuSeconds(), machine0 = MachineBusySeconds();
  while (Since(t0) < o.seconds) {
    check_alive();
    if (auto got = reader.WaitPop(std::chrono::milliseconds(20))) {
      seqs.Take(*got);
      ++r.trajectories;
      r.steps += got->As<pb::Trajectory>().steps_size();
    }
  }
  r.window = Since(t0);
  r.actor_cpu = (procs.CpuSeconds() - cpu0) / r.window;
  r.bench_cpu = (SelfCpuSeconds() - self0) / r.window;
  r.other_cpu =
      std::max(0.0, (MachineBusySeconds() - machine0) / r.window - r.actor_cpu - r.bench_cpu);
  r.backlog = reader.Queued();

  // The final snapshot; keep taking (and checking) trajectories until the
  // actors have gone, at most exit_timeout seconds.
  pb::PolicySnapshot last = setup.snapshot;
  last.set_version(setup.snapshot.version() + 1);
  last.set_final(true);
  if (!policy.Publish(last.version(), last)) fail("DDS refused the final snapshot");
  const auto t_end = Clock::now();
  while (!procs.AllExited() && Since(t_end) < o.exit_timeout) {
    if (g_stop) interrupted();
    if (auto got = reader.WaitPop(std::chrono::milliseconds(20))) seqs.Take(*got);
  }
  procs.KillAll();
  while (auto got = reader.TryPop()) seqs.Take(*got);
  r.rejected = static_cast<int64_t>(reader.RejectedTotal());
  for (std::size_t k = 0; k < procs.children().size(); ++k) {
    // "[actor K] first policy: version V, 0.123 s after joining"
    std::ifstream log(procs.children()[k].log);
    for (std::string line; std::getline(log, line);)
      if (const auto at = line.find("first policy: version "); at != std::string::npos) {
        const auto comma = line.find(", ", at);
        if (comma != std::string::npos) r.first_policy[k] = std::atof(line.c_str() + comma + 2);
        break;
      }
  }
  for (std::size_t k = 0; k < procs.children().size(); ++k) {
    const Actors::Child& c = procs.children()[k];
    if (c.killed)
      throw std::runtime_error("actor " + std::to_string(k) + " still ran " +
                               cli::Str(o.exit_timeout) + " s after the final snapshot: killed\n" +
                               procs.Logs());
    if (!WIFEXITED(c.status) || WEXITSTATUS(c.status) != 0)
      throw std::runtime_error("actor " + std::to_string(k) + " " + Describe(c.status) +
                               " after the final snapshot\n" + procs.Logs());
  }
  return r;
}

struct Latency {
  int samples = 0;
  double match_seconds = 0;  // both participants made -> writer and reader matched
  double p50_us = 0, p99_us = 0, max_us = 0;
  std::size_t body_bytes = 0;
};

// Policy broadcast latency between two participants of this process (the
// bench's Policy writer, a reader as an actor would have it).
Latency MeasureLatency(const Setup& setup) {
  const Options& o = setup.options;
  Latency l;
  dds::ParticipantOptions po;
  po.domain_id = setup.domain;
  po.run_id = "dds-bench-latency-" + std::to_string(getpid()) + "-" +
              std::to_string(std::chrono::system_clock::now().time_since_epoch().count());
  po.security_dir = o.security;
  po.name = kProgram;
  po.identity = "learner";
  const auto t0 = Clock::now();
  auto wp = dds::MakeParticipant(po);
  po.name = std::string(kProgram) + "-reader";
  po.identity = "actor";
  auto rp = dds::MakeParticipant(po);
  dds::EnvelopeWriter writer(wp, pb::PAYLOAD_KIND_POLICY);
  dds::EnvelopeReader reader(rp, pb::PAYLOAD_KIND_POLICY);
  if (!writer.WaitForReaders(1, std::chrono::seconds(60)) ||
      !reader.WaitForWriters(1, std::chrono::seconds(60)))
    throw std::runtime_error("latency: the policy writer and reader did not match in 60 s");
  l.match_seconds = Since(t0);
  pb::PolicySnapshot policy = setup.snapshot;
  l.body_bytes = policy.ByteSizeLong();
  std::vector<double> us;
  for (int i = 0; i < o.latency_samples && !g_stop; ++i) {
    const uint64_t version = static_cast<uint64_t>(i) + 1;
    policy.set_version(version);
    const auto t1 = Clock::now();
    if (!writer.Publish(version, policy)) throw std::runtime_error("latency: publish failed");
    std::optional<dds::Received> got;
    // KEEP_LAST(1): an older sample may still be queued; wait for this one.
    while ((got = reader.WaitPop(std::chrono::seconds(5))) &&
           got->As<pb::PolicySnapshot>().version() != version) {
    }
    if (!got)
      throw std::runtime_error("latency: policy version " + std::to_string(version) +
                               " not received within 5 s");
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t1).count());
  }
  if (g_stop) throw std::runtime_error("interrupted");
  std::sort(us.begin(), us.end());
  l.samples = static_cast<int>(us.size());
  auto pct = [&](double q) { return us[static_cast<std::size_t>(q * (us.size() - 1))]; };
  l.p50_us = pct(0.50);
  l.p99_us = pct(0.99);
  l.max_us = us.back();
  return l;
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

int Run(const Options& o) {
  const std::vector<int> envs_list = ParseEnvs(o.envs);
  if (!(o.seconds > 0) || !std::isfinite(o.seconds)) throw InputError("--seconds must be > 0");
  if (!(o.warmup >= 0) || !std::isfinite(o.warmup))
    throw InputError("--warmup-seconds must be >= 0");
  if (access(o.actor.c_str(), X_OK) != 0)
    throw InputError("--actor '" + o.actor + "' is not an executable file");
  if (!o.security.empty()) {
    // Every identity the bench uses, checked before any DDS entity exists.
    dds::ParticipantOptions check;
    check.run_id = "check";
    check.security_dir = o.security;
    for (const std::string& id : {std::string("learner"), std::string("actor"),
                                  std::string("actor-0"), std::string("actor-1")}) {
      check.identity = id;
      dds::CheckSecurityFiles(check);
    }
  }

  Setup setup;
  setup.options = o;
  setup.domain =
      o.domain >= 0 ? static_cast<uint32_t>(o.domain) : static_cast<uint32_t>(getpid() % 200 + 10);
  // The learner's snapshot (learner/dds_trainer.cc, BeginStage and Publish).
  const SystemConfig system_config;
  SystemPtr system = BuildSystem(system_config);
  const Domain domain = ResolveDomain(*system, system_config);
  RewardBasins basins = PrepareRewardBasins(system_config, o.basin_model);
  setup.model_path = basins.path;
  const AttractorSet& attractors = basins.classifier->attractors();
  EpisodeConfig ep;
  ep.bound = 4.0;
  ep.from = attractors.Find("SA");
  ep.to = attractors.Find("LA");
  ep.domain = domain;
  if (ep.from < 0 || ep.to < 0)
    throw InputError("the basin model has no SA or LA attractor (" + attractors.Names() + ")");
  Validate(ep, *system, attractors);
  // A freshly initialised DDPG actor, as DdpgLearner builds it.
  const ObservationScaler scaler(domain);
  learner::DdpgOptions ddpg = learner::DdpgLearnerOptions{}.ddpg;
  ddpg.state_dim = scaler.dim();
  ddpg.seed = o.seed;
  const learner::Ddpg networks(ddpg);
  setup.snapshot.set_version(0);
  setup.snapshot.set_algorithm(o.algo);
  *setup.snapshot.mutable_system() = ToProto(*system, domain);
  *setup.snapshot.mutable_episode() = ToProto(ep, attractors);
  *setup.snapshot.mutable_actor() = ToProto(networks.actor());
  setup.snapshot.set_final(false);
  setup.snapshot.set_max_trajectories_per_version(0);

  char tmpl[] = "/tmp/attractor-dds-bench.XXXXXX";
  if (!mkdtemp(tmpl)) throw std::runtime_error("cannot create a temporary directory");
  setup.log_dir = tmpl;
  struct RemoveDir {
    std::string dir;
    ~RemoveDir() {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
  } remove_logs{setup.log_dir};

  double load[3] = {-1, -1, -1};
  if (getloadavg(load, 3) != 3) load[0] = load[1] = load[2] = -1;
  const unsigned cores = std::thread::hardware_concurrency();

  std::vector<RunResult> results;
  for (int envs : envs_list)
    for (int actors = 1; actors <= 2; ++actors) results.push_back(RunOnce(setup, envs, actors));
  std::optional<Latency> latency;
  if (o.latency_samples > 0) latency = MeasureLatency(setup);

  int64_t lost = 0;
  for (const RunResult& r : results)
    lost += r.lost + r.out_of_order + r.rejected + r.unknown_sender;
  auto efficiency = [&](std::size_t i) {
    const double one = results[i - 1].StepRate();
    return one > 0 ? results[i].StepRate() / (2.0 * one) : 0.0;
  };

  if (o.json) {
    using Json = nlohmann::ordered_json;
    Json runs = Json::array();
    for (std::size_t i = 0; i < results.size(); ++i) {
      const RunResult& r = results[i];
      Json run = {{"envs", r.envs},
                  {"actors", r.actors},
                  {"window_seconds", r.window},
                  {"trajectories", r.trajectories},
                  {"env_steps", r.steps},
                  {"trajectories_per_second", r.TrajectoryRate()},
                  {"env_steps_per_second", r.StepRate()}};
      if (r.actors == 2) run["efficiency"] = efficiency(i);
      run["actor_cpu"] = r.actor_cpu;
      run["bench_cpu"] = r.bench_cpu;
      run["other_cpu"] = r.other_cpu;
      run["ingested"] = r.ingested;
      run["lost"] = r.lost;
      run["out_of_order"] = r.out_of_order;
      run["rejected"] = r.rejected;
      run["unknown_sender"] = r.unknown_sender;
      run["missed_at_start"] = r.missed_at_start;
      run["backlog"] = r.backlog;
      run["first_trajectory_after_spawn"] = r.first_trajectory;
      run["first_policy_after_joining"] = r.first_policy;
      runs.push_back(run);
    }
    const Json js = {{"cores", cores},
                     {"load_average", {load[0], load[1], load[2]}},
                     {"algorithm", o.algo},
                     {"bound", 4},
                     {"from", "SA"},
                     {"to", "LA"},
                     {"warmup_seconds", o.warmup},
                     {"seconds", o.seconds},
                     {"security", !o.security.empty()},
                     {"intraprocess", o.intraprocess},
                     {"runs", runs},
                     {"lost", lost}};
    Json out = js;
    if (latency)
      out["latency"] = {{"samples", latency->samples},
                        {"body_bytes", latency->body_bytes},
                        {"match_seconds", latency->match_seconds},
                        {"p50_us", latency->p50_us},
                        {"p99_us", latency->p99_us},
                        {"max_us", latency->max_us}};
    std::cout << out.dump(-1, ' ', false, Json::error_handler_t::replace) << "\n";
  } else {
    std::printf(
        "%s: %u cores, load average %.2f %.2f %.2f at start; %s snapshot, SA->LA, F = 4; "
        "warm-up %s s, window %s s; %s\n",
        kProgram, cores, load[0], load[1], load[2], o.algo.c_str(), cli::Str(o.warmup).c_str(),
        cli::Str(o.seconds).c_str(),
        o.security.empty() ? "unsecured" : ("DDS Security: " + o.security).c_str());
    std::printf("%10s %6s %14s %12s %10s %9s %9s %9s\n", "envs/actor", "actors", "trajectories/s",
                "env steps/s", "efficiency", "actor cpu", "bench cpu", "other cpu");
    for (std::size_t i = 0; i < results.size(); ++i) {
      const RunResult& r = results[i];
      std::printf("%10d %6d %14.1f %12.0f %10s %9.2f %9.2f %9.2f\n", r.envs, r.actors,
                  r.TrajectoryRate(), r.StepRate(),
                  r.actors == 2 ? Fixed(efficiency(i), 2).c_str() : "-", r.actor_cpu, r.bench_cpu,
                  r.other_cpu);
    }
    std::printf("learner ingest, 2 actors, no limit (lost = sequence gaps over the whole run)\n");
    std::printf("%10s %14s %9s %5s %7s\n", "envs/actor", "trajectories/s", "ingested", "lost",
                "backlog");
    for (const RunResult& r : results)
      if (r.actors == 2)
        std::printf("%10d %14.1f %9lld %5lld %7zu\n", r.envs, r.TrajectoryRate(),
                    static_cast<long long>(r.ingested),
                    static_cast<long long>(r.lost + r.out_of_order + r.rejected + r.unknown_sender),
                    r.backlog);
    std::printf(
        "start-up (s): spawn -> first trajectory taken; the actor's first policy after "
        "joining (its log)\n");
    std::printf("%10s %6s %s\n", "envs/actor", "actors", "per actor");
    for (const RunResult& r : results) {
      std::string cells;
      for (int k = 0; k < r.actors; ++k)
        cells += (k ? ", " : "") + Fixed(r.first_trajectory[k], 2) + " (" +
                 Fixed(r.first_policy[k], 3) + ")";
      std::printf("%10d %6d %s\n", r.envs, r.actors, cells.c_str());
    }
    if (latency)
      std::printf(
          "policy broadcast latency, %zu B snapshot, publish -> popped and parsed by "
          "another participant of this process (intra-process delivery %s): p50 %.0f us, "
          "p99 %.0f us, max %.0f us (%d samples; matched %.2f s after the participants "
          "were made)\n",
          latency->body_bytes, o.intraprocess ? "on" : "off", latency->p50_us, latency->p99_us,
          latency->max_us, latency->samples, latency->match_seconds);
    std::fflush(stdout);
  }
  for (const RunResult& r : results)
    if (r.missed_at_start > 0)
      std::cerr << kProgram << ": note: envs " << r.envs << ", " << r.actors
                << " actor(s): " << r.missed_at_start
                << " trajectories published before the reader matched\n";
  if (lost > 0) {
    std::cout << "FAIL: " << lost << " trajectories lost (sequence gaps, out of order, rejected "
              << "or from an unknown sender)" << std::endl;
    return 1;
  }
  return 0;
}

}  // namespace
}  // namespace attractor

int main(int argc, char** argv) {
  using namespace attractor;
  CLI::App app{"Throughput of actors and learner ingest over local DDS (spawns attractor-actor).",
               kProgram};
  Options o;
  app.add_option("--actor", o.actor, "the attractor-actor executable")
      ->type_name("PATH")
      ->required();
  app.add_option("--basin-model", o.basin_model,
                 "basin model for the reward (default: the cached model of this system)")
      ->type_name("FILE");
  app.add_option("--envs", o.envs,
                 "environments per actor, comma separated (1: DDPG layout, 15: CEM layout)")
      ->capture_default_str();
  app.add_option("--warmup-seconds", o.warmup, "warm-up before each window")->capture_default_str();
  app.add_option("--seconds", o.seconds, "measurement window per run")->capture_default_str();
  app.add_option("--algo", o.algo,
                 "algorithm named in the snapshot (actor: ddpg steps "
                 "continuously, cem rolls out batches)")
      ->check(CLI::IsMember({"ddpg", "cem"}))
      ->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the actor network and the actors")
      ->check(cli::kNonNegative)
      ->capture_default_str();
  app.add_option("--dds-domain", o.domain, "DDS domain id (default: from the pid)")
      ->check(CLI::Range(0, 232));
  app.add_option("--latency-samples", o.latency_samples,
                 "policy broadcast latency: snapshots published and timed (0: skip)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  app.add_option("--dds-security", o.security,
                 "secure every participant with these credentials (deploy/security init DIR): "
                 "the bench as learner, actors as actor-K, the latency reader as actor")
      ->type_name("DIR");
  app.add_flag("--intraprocess", o.intraprocess,
               "keep Fast DDS's intra-process delivery for the latency phase (default: off, "
               "through the UDP loopback transport as to actor processes)");
  app.add_flag("--json", o.json, "print one JSON object instead of the tables");
  if (const int status = cli::Parse(app, argc, argv, kProgram); status >= 0) return status;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  if (!o.intraprocess) {  // before any participant exists
    eprosima::fastrtps::LibrarySettingsAttributes library;
    library.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(library);
  }
  try {
    return Run(o);
  } catch (const InputError& e) {
    return cli::Fail(kProgram, e.what());
  } catch (const std::exception& e) {
    // The first line is the error; actor logs may follow.
    const std::string what = e.what();
    const auto nl = what.find('\n');
    std::cerr << kProgram << ": error: " << what.substr(0, nl) << std::endl;
    if (nl != std::string::npos) std::cerr << what.substr(nl + 1);
    return g_stop ? 130 : 1;
  }
}
