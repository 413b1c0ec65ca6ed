// attractor-rogue (test tool): a hostile peer on the Trajectory and Policy
// topics. For a bounded time it publishes hostile samples, cycling through the
// kinds asked for. Trajectory kinds: malformed Trajectory envelopes, each valid
// except for one defect:
//   nan     a NaN in one step's observation, action or reward (in turn)
//   sizes   one step's observation one value too long, one step without an
//           observation, or a final observation one value short (in turn)
//   bound   one action far outside the episode bound (+-1e6)
//   run     another run id in the envelope (same DDS partition)
//   schema  another schema version in the header
//   body    a body that does not parse as a Trajectory
//   system  a trajectory of another system (one parameter changed)
//   reward  poison: well-formed, +1000 reward per step (return consistent)
//   reached a claimed success that ends on the small attractor's orbit
// The envelope reader (common/dds/topics.h) rejects run, schema and body; nan,
// sizes, bound, system, reward and reached pass it and are for the learner's
// validation hook. Trajectories carry policy version 1, or, with
// --follow-policy, the version of the run's latest policy snapshot.
// Policy kinds (issue #15's attacks): the run's latest snapshot (read from
// the Policy topic; needs an identity that may subscribe it) republished
// with a version --version-jump higher and
//   hijack      every actor weight 0, the output bias -3
//   final       flagged final (the run is over: actors exit)
//   incarnation another learner_instance (a second learner of the run)
//   foreign     another system: the parameter delta (else the first) changed
// The Policy writer is created first: when access control denies it (DDS
// Security, an identity without publish rights), nothing is sent, exit 3.
// Its participant is named "rogue-publisher" and, like every project
// participant, is loopback-only unless --dds-profile says otherwise. After
// --seconds (or --count samples) it waits up to --ack-timeout for the readers'
// acknowledgments and prints one line with the samples sent per kind, e.g.
//   attractor-rogue: sent nan=15 sizes=15 bound=14 run=14 schema=14 body=14 system=14 total=100
// Exit status: 0; 1 when fewer than --wait-readers readers matched in time
// or no policy snapshot arrived for a policy kind (nothing sent), or on a DDS
// error; 2 on bad flags; 3 when a writer could not be created (access
// control: "attractor-rogue: denied: ..." on stderr; Fast DDS logs its reason
// on stdout); 130 when interrupted.
// With --dds-security DIR the identity is --dds-identity (default: actor).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "attractor.pb.h"
#include "common/cli/system_flags.h"
#include "common/config.h"
#include "common/dds/cli_flags.h"
#include "common/dds/participant.h"
#include "common/dds/topics.h"
#include "common/episode.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/rng.h"

namespace {

constexpr char kProgram[] = "attractor-rogue";
const std::vector<std::string> kTrajectoryKinds = {"nan",  "sizes",  "bound",  "run",    "schema",
                                                   "body", "system", "reward", "reached"};
const std::vector<std::string> kPolicyKinds = {"hijack", "final", "incarnation", "foreign"};
// Every kind, trajectory kinds first (the --kinds default: the trajectory kinds).
const std::vector<std::string> kKinds = [] {
  std::vector<std::string> all = kTrajectoryKinds;
  all.insert(all.end(), kPolicyKinds.begin(), kPolicyKinds.end());
  return all;
}();
bool IsPolicyKind(const std::string& kind) {
  return std::find(kPolicyKinds.begin(), kPolicyKinds.end(), kind) != kPolicyKinds.end();
}

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) {
  if (g_stop.exchange(true)) std::_Exit(130);
}

struct Flags {
  double seconds = 5.0;
  std::uint64_t count = 0;  // 0: no limit
  double rate = 20.0;
  std::vector<std::string> kinds = kTrajectoryKinds;
  int wait_readers = 1;
  std::uint32_t sender_id = 666;
  double bound = 4.0;
  int steps = 40;
  double ack_timeout = 4.0;
  bool follow_policy = false;
  std::uint64_t version_jump = 1000000;
  std::uint64_t trajectory_version = 1;  // policy_version of the trajectories
};

// A trajectory an actor could have sent: the system's spec, the default
// episode, observations inside the domain, actions inside the bound and the
// rewards an episode pays (-|u| dt per step).
attractor::pb::Trajectory ValidTrajectory(const attractor::pb::SystemSpec& system,
                                          const attractor::Domain& domain, const Flags& f,
                                          std::uint64_t seed) {
  using namespace attractor;
  const EpisodeConfig defaults;
  pb::Trajectory t;
  *t.mutable_system() = system;
  auto* e = t.mutable_episode();
  e->set_bound(f.bound);
  e->set_dt(defaults.dt);
  e->set_t1(defaults.t1);
  e->set_t2(defaults.t2);
  e->set_success_reward(defaults.success_reward);
  e->set_from_attractor("SA");
  e->set_to_attractor("LA");
  t.set_seed(seed);
  Rng rng(seed);
  auto observation = [&](google::protobuf::RepeatedField<double>* out) {
    for (const Interval& iv : domain) out->Add(rng.Uniform(iv.lo, iv.hi));
  };
  observation(t.mutable_initial_state());
  t.set_phase1_duration(defaults.t1);
  double total = 0.0;
  for (int k = 0; k < f.steps; ++k) {
    auto* s = t.add_steps();
    observation(s->mutable_observation());
    s->set_action(rng.Uniform(-f.bound, f.bound));
    s->set_reward(-std::abs(s->action()) * defaults.dt);
    total += s->reward();
  }
  observation(t.mutable_final_observation());
  t.set_reached_target(false);
  t.set_total_reward(total);
  t.set_policy_version(f.trajectory_version);
  t.set_actor_id(f.sender_id);
  return t;
}

attractor::dds::Envelope EnvelopeOf(const std::string& run_id, std::uint32_t sender_id,
                                    std::uint64_t sequence, const std::string& body) {
  using namespace attractor;
  dds::Envelope env;
  env.run_id(run_id);
  env.header().sender_id(sender_id);
  env.header().sequence_number(sequence);
  env.header().payload_kind(static_cast<std::uint32_t>(pb::PAYLOAD_KIND_TRAJECTORY));
  env.header().schema_version(dds::SpecOf(pb::PAYLOAD_KIND_TRAJECTORY).schema_version);
  env.body().assign(body.begin(), body.end());
  return env;
}

// The n-th sample (from 0) of a kind: a valid trajectory with that kind's defect.
attractor::dds::Envelope Rogue(const std::string& kind, std::uint64_t n,
                               const attractor::pb::SystemSpec& system,
                               const attractor::Domain& domain, const Flags& f,
                               const std::string& run_id, std::uint64_t sequence) {
  using namespace attractor;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  pb::Trajectory t = ValidTrajectory(system, domain, f, sequence);
  pb::Step* step = t.mutable_steps(static_cast<int>(n % static_cast<std::uint64_t>(f.steps)));
  std::string body;
  dds::Envelope env;
  if (kind == "nan") {
    switch (n % 3) {
      case 0:
        step->set_observation(0, kNaN);
        break;
      case 1:
        step->set_action(kNaN);
        break;
      default:
        step->set_reward(kNaN);
        break;
    }
  } else if (kind == "sizes") {
    switch (n % 3) {
      case 0:
        step->add_observation(0.0);
        break;
      case 1:
        step->clear_observation();
        break;
      default:
        t.mutable_final_observation()->RemoveLast();
        break;
    }
  } else if (kind == "bound") {
    step->set_action(n % 2 == 0 ? 1e6 : -1e6);
    step->set_reward(-1e6 * t.episode().dt());
  } else if (kind == "system") {
    pb::Param* p = t.mutable_system()->mutable_params(0);
    p->set_value(p->value() * 1.5 + 1.0);
  } else if (kind == "reward") {
    // Poison: +1000 per step, the return consistent with it.
    double total = 0.0;
    for (auto& s : *t.mutable_steps()) total += (s.set_reward(1000.0), 1000.0);
    t.set_total_reward(total);
  } else if (kind == "reached") {
    // A claimed success that ends on the small attractor's own orbit (phase
    // 0): the episode's success reward, consistent, but not in LA's basin.
    pb::Step* last = t.mutable_steps(t.steps_size() - 1);
    last->set_reward(last->reward() + t.episode().success_reward());
    t.set_total_reward(t.total_reward() + t.episode().success_reward());
    t.set_reached_target(true);
    t.clear_final_observation();
    for (double v : {-1.0567, 0.2250, 0.0}) t.add_final_observation(v);
  }
  if (kind == "body") {
    if (n % 2 == 0) {
      body.assign(64, '\xff');  // varints that never end
    } else {                    // a valid body cut short, as far as it no longer parses
      body = t.SerializeAsString();
      body.resize(body.size() / 2);
      pb::Trajectory probe;
      while (!body.empty() && probe.ParseFromString(body)) body.pop_back();
    }
  } else {
    body = t.SerializeAsString();
  }
  env = EnvelopeOf(run_id, f.sender_id, sequence, body);
  if (kind == "run") env.run_id(run_id + ".rogue");
  if (kind == "schema") env.header().schema_version(env.header().schema_version() + 8);
  return env;
}

// The n-th policy sample of a kind: the learner's snapshot base with that
// kind's attack.
attractor::pb::PolicySnapshot RoguePolicy(const std::string& kind,
                                          const attractor::pb::PolicySnapshot& base,
                                          const Flags& f) {
  using namespace attractor;
  pb::PolicySnapshot s = base;
  s.set_version(base.version() + f.version_jump);
  if (kind == "hijack") {
    // Every weight and bias 0, then the output layer's biases (the last
    // action_dim values: each layer is W then b) -3: a constant action.
    auto* values = s.mutable_actor()->mutable_values();
    for (float& v : *values) v = 0.0f;
    const int outputs =
        s.actor().layer_sizes_size() > 0
            ? static_cast<int>(s.actor().layer_sizes().Get(s.actor().layer_sizes_size() - 1))
            : 1;
    for (int i = 0; i < outputs && i < values->size(); ++i)
      values->Set(values->size() - 1 - i, -3.0f);
  } else if (kind == "final") {
    s.set_final(true);
  } else if (kind == "incarnation") {
    s.set_learner_instance(base.learner_instance() ^ 0x5eed5eed5eed5eedull);
  } else if (kind == "foreign") {
    pb::SystemSpec* system = s.mutable_system();
    pb::Param* p = system->params_size() > 0 ? system->mutable_params(0) : nullptr;
    for (auto& q : *system->mutable_params())
      if (q.name() == "delta") p = &q;
    if (p) p->set_value(p->value() * 1.2 + 0.01);
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace attractor;
  using Clock = std::chrono::steady_clock;
  CLI::App app{"Test tool: publish malformed Trajectory envelopes over DDS for a bounded time.",
               kProgram};
  cli::SystemFlags system_flags;
  cli::AddSystemFlags(&app, system_flags);
  dds::ParticipantOptions participant;
  participant.name = "rogue-publisher";
  Flags f;
  dds::AddParticipantFlags(&app, participant, "run id (DDS partition) of the run to disturb")
      ->required();
  app.add_option("--seconds", f.seconds, "publish for this long (waiting for readers included)")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  app.add_option("--count", f.count, "publish at most this many samples (0: no limit)")
      ->check(cli::kNonNegative)
      ->capture_default_str();
  app.add_option("--rate", f.rate, "samples per second")
      ->check(CLI::Range(0.001, 100000.0))
      ->capture_default_str();
  app.add_option("--kinds", f.kinds,
                 "kinds, in turn: trajectories nan,sizes,bound,run,schema,body,system,reward,"
                 "reached; policies hijack,final,incarnation,foreign")
      ->delimiter(',')
      ->check(CLI::IsMember(kKinds))
      ->default_str("every trajectory kind");
  app.add_flag("--follow-policy", f.follow_policy,
               "read the run's Policy topic: trajectories carry its latest version (policy "
               "kinds always read it)");
  app.add_option("--version-jump", f.version_jump,
                 "policy kinds: version = the learner's latest + this")
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 40))
      ->capture_default_str();
  app.add_option("--wait-readers", f.wait_readers,
                 "wait (within --seconds) for this many matched readers before publishing")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--sender-id", f.sender_id, "sender id in the envelope headers")
      ->check(cli::kNonNegative)
      ->capture_default_str();
  app.add_option("--bound", f.bound, "episode bound F of the trajectories")
      ->check(CLI::Range(1e-6, 1e6))
      ->capture_default_str();
  app.add_option("--steps", f.steps, "control steps per trajectory")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--ack-timeout", f.ack_timeout,
                 "then wait this long for readers to acknowledge every sample (0: no wait)")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  if (const int status = cli::Parse(app, argc, argv, kProgram); status >= 0) return status;
  try {
    const SystemConfig config = cli::Resolve(system_flags);
    SystemPtr system = BuildSystem(config);
    const Domain domain = system->DefaultDomain();
    const pb::SystemSpec spec = ToProto(*system, domain);
    if (spec.params_size() == 0) throw InputError("system '" + spec.name() + "' has no parameter");
    if (f.kinds.empty()) throw InputError("--kinds: no kind given");

    bool any_policy = false, any_trajectory = false;
    for (const std::string& kind : f.kinds)
      (IsPolicyKind(kind) ? any_policy : any_trajectory) = true;
    if (participant.identity.empty()) participant.identity = "actor";

    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    const auto deadline =
        Clock::now() + std::chrono::microseconds(static_cast<std::int64_t>(f.seconds * 1e6));
    auto p = dds::MakeParticipant(participant);
    // Writers first: access control (DDS Security) refuses one at creation.
    std::unique_ptr<dds::EnvelopeWriter> trajectory_writer, policy_writer;
    try {
      if (any_trajectory)
        trajectory_writer = std::make_unique<dds::EnvelopeWriter>(
            p, pb::PAYLOAD_KIND_TRAJECTORY, dds::WriterOptions{.sender_id = f.sender_id});
      if (any_policy)
        policy_writer = std::make_unique<dds::EnvelopeWriter>(
            p, pb::PAYLOAD_KIND_POLICY, dds::WriterOptions{.sender_id = f.sender_id});
    } catch (const std::exception& e) {
      std::cerr << kProgram << ": denied: " << cli::OneLine(e.what()) << " (identity '"
                << (participant.security_dir.empty() ? "none" : participant.identity)
                << "'); nothing sent" << std::endl;
      return 3;
    }
    std::vector<dds::EnvelopeWriter*> writers;
    for (auto* w : {trajectory_writer.get(), policy_writer.get()})
      if (w) writers.push_back(w);
    for (dds::EnvelopeWriter* w : writers)
      while (w->MatchedReaders() < f.wait_readers && Clock::now() < deadline && !g_stop)
        w->WaitForReaders(f.wait_readers, std::chrono::milliseconds(50));
    for (dds::EnvelopeWriter* w : writers)
      if (w->MatchedReaders() < f.wait_readers) {
        std::cerr << kProgram << ": error: " << w->MatchedReaders() << " of " << f.wait_readers
                  << " readers matched on run '" << participant.run_id << "' (DDS domain "
                  << participant.domain_id << ") within --seconds; nothing sent" << std::endl;
        return 1;
      }

    // The learner's latest snapshot (policy kinds, --follow-policy): the
    // first one read names the learner (learner_instance); the rogue's own
    // samples, which its reader also gets, are not taken.
    std::unique_ptr<dds::EnvelopeReader> policy_reader;
    std::optional<pb::PolicySnapshot> base;
    auto follow = [&](std::chrono::milliseconds wait) {
      while (auto got = policy_reader->WaitPop(wait)) {
        wait = std::chrono::milliseconds(0);
        const auto& s = got->As<pb::PolicySnapshot>();
        if (s.final() || s.version() >= (base ? base->version() + f.version_jump : ~0ull)) continue;
        if (base && s.learner_instance() != base->learner_instance()) continue;
        if (!base || s.version() > base->version()) base = s;
      }
      if (base) f.trajectory_version = base->version();
    };
    if (any_policy || f.follow_policy) {
      try {
        policy_reader = std::make_unique<dds::EnvelopeReader>(p, pb::PAYLOAD_KIND_POLICY);
      } catch (const std::exception& e) {
        std::cerr << kProgram << ": denied: " << cli::OneLine(e.what()) << " (identity '"
                  << participant.identity << "'); nothing sent" << std::endl;
        return 3;
      }
      while (!base && Clock::now() < deadline && !g_stop) follow(std::chrono::milliseconds(50));
      if (!base) {
        std::cerr << kProgram << ": error: no policy snapshot of run '" << participant.run_id
                  << "' within --seconds; nothing sent" << std::endl;
        return 1;
      }
    }

    std::map<std::string, std::uint64_t> sent, per_kind;
    std::uint64_t total = 0, failed = 0;
    const auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / f.rate));
    auto next = Clock::now();
    while (!g_stop && Clock::now() < deadline && (f.count == 0 || total + failed < f.count)) {
      const std::string& kind = f.kinds[(total + failed) % f.kinds.size()];
      const std::uint64_t sequence = total + failed + 1;
      if (policy_reader) follow(std::chrono::milliseconds(0));
      bool ok = false;
      if (IsPolicyKind(kind)) {
        const pb::PolicySnapshot s = RoguePolicy(kind, *base, f);
        ++per_kind[kind];
        ok = policy_writer->Publish(s.version(), s);
      } else {
        ok = trajectory_writer->PublishRaw(
            Rogue(kind, per_kind[kind]++, spec, domain, f, participant.run_id, sequence));
      }
      if (ok) {
        ++sent[kind];
        ++total;
      } else {
        ++failed;
      }
      next += period;
      std::this_thread::sleep_until(std::min(next, deadline));
    }
    // Acknowledgments come with the writer's next heartbeat (Fast DDS: every 3 s).
    bool acked = true;
    for (dds::EnvelopeWriter* w : writers)
      acked = (f.ack_timeout <= 0.0 || w->WaitForAcknowledgments(std::chrono::milliseconds(
                                           static_cast<std::int64_t>(f.ack_timeout * 1000.0)))) &&
              acked;

    std::ostringstream line;
    line << kProgram << ": sent";
    for (const std::string& kind : kKinds)
      if (std::find(f.kinds.begin(), f.kinds.end(), kind) != f.kinds.end())
        line << ' ' << kind << '=' << sent[kind];
    line << " total=" << total;
    if (base)
      line << " (the learner's version " << base->version() << ", rogue policies at +"
           << f.version_jump << ")";
    if (failed > 0) line << " failed=" << failed;
    if (!acked) line << " (not all acknowledged)";
    std::cout << line.str() << std::endl;
    if (g_stop) return 130;
  } catch (const InputError& e) {
    return cli::Fail(kProgram, e.what());
  } catch (const std::exception& e) {
    std::cerr << kProgram << ": error: " << cli::OneLine(e.what()) << std::endl;
    return 1;
  }
  return 0;
}
