// attractor-rogue (test tool): a hostile peer on the Trajectory topic. For a
// bounded time it publishes malformed Trajectory envelopes, each valid except
// for one defect, cycling through the kinds asked for:
//   nan     a NaN in one step's observation, action or reward (in turn)
//   sizes   one step's observation one value too long, one step without an
//           observation, or a final observation one value short (in turn)
//   bound   one action far outside the episode bound (+-1e6)
//   run     another run id in the envelope (same DDS partition)
//   schema  another schema version in the header
//   body    a body that does not parse as a Trajectory
//   system  a trajectory of another system (one parameter changed)
// The envelope reader (common/dds/topics.h) rejects run, schema and body; nan,
// sizes, bound and system pass it and are for the learner's validation hook.
// Its participant is named "rogue-publisher" and, like every project
// participant, is loopback-only unless --dds-profile says otherwise. After
// --seconds (or --count samples) it waits up to --ack-timeout for the readers'
// acknowledgments and prints one line with the samples sent per kind, e.g.
//   attractor-rogue: sent nan=15 sizes=15 bound=14 run=14 schema=14 body=14 system=14 total=100
// Exit status: 0; 1 when fewer than --wait-readers readers matched in time
// (nothing sent) or on a DDS error; 2 on bad flags; 130 when interrupted.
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
const std::vector<std::string> kKinds = {"nan",    "sizes",  "bound",  "run",    "schema",
                                         "body",   "system", "reward", "reached"};

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) {
  if (g_stop.exchange(true)) std::_Exit(130);
}

struct Flags {
  double seconds = 5.0;
  std::uint64_t count = 0;  // 0: no limit
  double rate = 20.0;
  std::vector<std::string> kinds = kKinds;
  int wait_readers = 1;
  std::uint32_t sender_id = 666;
  double bound = 4.0;
  int steps = 40;
  double ack_timeout = 4.0;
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
  t.set_policy_version(1);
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
                 "defects, in turn: nan,sizes,bound,run,schema,body,system,reward,reached")
      ->delimiter(',')
      ->check(CLI::IsMember(kKinds))
      ->default_str("all");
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

    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    const auto deadline =
        Clock::now() + std::chrono::microseconds(static_cast<std::int64_t>(f.seconds * 1e6));
    auto p = dds::MakeParticipant(participant);
    dds::EnvelopeWriter writer(p, pb::PAYLOAD_KIND_TRAJECTORY, {.sender_id = f.sender_id});
    while (writer.MatchedReaders() < f.wait_readers && Clock::now() < deadline && !g_stop)
      writer.WaitForReaders(f.wait_readers, std::chrono::milliseconds(50));
    if (writer.MatchedReaders() < f.wait_readers) {
      std::cerr << kProgram << ": error: " << writer.MatchedReaders() << " of " << f.wait_readers
                << " readers matched on run '" << participant.run_id << "' (DDS domain "
                << participant.domain_id << ") within --seconds; nothing sent" << std::endl;
      return 1;
    }

    std::map<std::string, std::uint64_t> sent, per_kind;
    std::uint64_t total = 0, failed = 0;
    const auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / f.rate));
    auto next = Clock::now();
    while (!g_stop && Clock::now() < deadline && (f.count == 0 || total + failed < f.count)) {
      const std::string& kind = f.kinds[(total + failed) % f.kinds.size()];
      const std::uint64_t sequence = total + failed + 1;
      const dds::Envelope env =
          Rogue(kind, per_kind[kind]++, spec, domain, f, participant.run_id, sequence);
      if (writer.PublishRaw(env)) {
        ++sent[kind];
        ++total;
      } else {
        ++failed;
      }
      next += period;
      std::this_thread::sleep_until(std::min(next, deadline));
    }
    // Acknowledgments come with the writer's next heartbeat (Fast DDS: every 3 s).
    const bool acked =
        f.ack_timeout <= 0.0 || writer.WaitForAcknowledgments(std::chrono::milliseconds(
                                    static_cast<std::int64_t>(f.ack_timeout * 1000.0)));

    std::ostringstream line;
    line << kProgram << ": sent";
    for (const std::string& kind : kKinds)
      if (std::find(f.kinds.begin(), f.kinds.end(), kind) != f.kinds.end())
        line << ' ' << kind << '=' << sent[kind];
    line << " total=" << total;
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
