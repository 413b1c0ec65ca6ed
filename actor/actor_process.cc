#include "actor/actor_process.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <ostream>
#include <string>

#include "common/dds/channels.h"
#include "common/errors.h"
#include "common/policy/mlp_policy.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
#include "common/rollout/rollout.h"

namespace attractor {
namespace {

bool SameEpisode(const pb::EpisodeConfig& a, const pb::EpisodeConfig& b) {
  return a.bound() == b.bound() && a.dt() == b.dt() && a.t1() == b.t1() && a.t2() == b.t2() &&
         a.success_reward() == b.success_reward() && a.from_attractor() == b.from_attractor() &&
         a.to_attractor() == b.to_attractor() && a.reward() == b.reward() &&
         SameConstraints(a, b) && SameRandomization(a, b);
}

class Actor {
 public:
  Actor(SystemPtr system, RewardBasins& basins, const ActorOptions& options,
        Inbox<pb::PolicySnapshot>& policies, Outbox<pb::Trajectory>& trajectories,
        const Clock& clock, std::ostream* log, ActorStats* stats)
      : system_(std::move(system)),
        basins_(basins),
        options_(options),
        log_(log),
        stats_(stats),
        expected_system_(ToProto(*system_, system_->DefaultDomain())),
        policy_reader_(policies),
        writer_(trajectories),
        clock_(clock) {}

  ActorExit Run(const std::atomic<bool>* stop) {
    auto stopped = [&] { return stop && stop->load(); };
    last_new_version_ = joined_ = clock_.Now();  // the transport exists: discovery runs
    Log("waiting for a policy (domain " + std::to_string(options_.participant.domain_id) +
        ", run " + options_.participant.run_id + ")");
    double last_status = clock_.Now();
    while (!stopped()) {
      while (auto r = policy_reader_.TryPop())
        if (Apply(*r)) return ActorExit::kFinal;
      if (Since(last_new_version_) > options_.idle_timeout) {
        std::string rejected;
        if (policy_reader_.Rejected() > 0)
          rejected = "; " + std::to_string(policy_reader_.Rejected()) +
                     " policy samples rejected, the last " + policy_reader_.LastRejection();
        Log("no new policy for " + std::to_string(options_.idle_timeout) + " s: exiting (" +
            policy_reader_.Status() + rejected + ")");
        return policy_ ? ActorExit::kIdle : ActorExit::kNoLearner;
      }
      // No Trajectory reader matched (the learner is not discovered yet, or
      // gone): a trajectory published now would reach nobody (the topic is
      // volatile), so wait as for a policy.
      if (!policy_ || AtLimit() || writer_.Peers() == 0) {
        // Wait for a (newer) policy without spinning.
        if (auto r = policy_reader_.WaitPop(0.1)) {
          if (Apply(*r)) return ActorExit::kFinal;
        } else if (policy_ && Since(limit_reached_) > options_.throttle_wait) {
          per_version_ = 0;  // the learner wants more of this version
          producer_ = true;  // (the ones it waits for may be gone)
        }
        continue;
      }
      const bool was_at_limit = AtLimit();
      std::vector<pb::Trajectory> done;
      if (algorithm_ == "cem") {
        done = worker_->RunEpisodes(*policy_, version_);
      } else {
        done = worker_->Step(*policy_, version_, nullptr);
      }
      stats_->env_steps = worker_->env_steps() + steps_before_worker_;
      for (const auto& t : done) {
        if (writer_.Publish(static_cast<uint64_t>(stats_->trajectories), t)) {
          ++stats_->trajectories;
          if (options_.log_published)
            Log("published trajectory " + std::to_string(stats_->trajectories - 1) + " (" +
                std::to_string(stats_->trajectories) + " in all)");
        } else {
          ++stats_->publish_failures;
        }
        ++per_version_;
      }
      worker_->Recycle(std::move(done));
      if (!was_at_limit && AtLimit()) limit_reached_ = clock_.Now();
      if (Since(last_status) > 5.0) {
        last_status = clock_.Now();
        Log("status: version " + std::to_string(version_) + ", " +
            std::to_string(stats_->versions) + " versions received, " +
            std::to_string(stats_->trajectories) + " trajectories, " +
            std::to_string(stats_->env_steps) + " env steps");
      }
    }
    return ActorExit::kStopped;
  }

 private:
  double Since(double t0) const { return clock_.Now() - t0; }
  // Waits for the next publication: it has published its trajectories under
  // this one, or this one paused it.
  bool AtLimit() const { return !producer_ || (limit_ > 0 && per_version_ >= limit_); }

  void Log(const std::string& line) {
    if (log_) *log_ << "[actor " << options_.actor_id << "] " << line << std::endl;
  }

  // Takes a snapshot in; returns true if it is final.
  bool Apply(const pb::PolicySnapshot& s) {
    if (s.final()) {
      Log("final policy (version " + std::to_string(s.version()) + "): exiting after " +
          std::to_string(stats_->trajectories) + " trajectories");
      return true;
    }
    const bool new_stage = !policy_ || !SameEpisode(s.episode(), episode_);
    limit_ = static_cast<int64_t>(s.max_trajectories_per_version());
    if (!new_stage && s.version() < version_) return false;  // old
    // Paused by this publication (idl/attractor.proto, paused_actors)?
    producer_ = std::find(s.paused_actors().begin(), s.paused_actors().end(), options_.actor_id) ==
                s.paused_actors().end();
    if (!producer_) limit_reached_ = clock_.Now();
    if (!new_stage && s.version() == version_) {
      per_version_ = 0;  // republished: the learner wants more of this version
      return false;
    }
    CheckSameSystem(expected_system_, s.system());
    Domain domain;
    SystemFromProto(s.system(), &domain);
    const Mlp net = MlpFromProto(s.actor());
    if (policy_ && policy_->network().sizes() == net.sizes() && !new_stage &&
        s.algorithm() == algorithm_) {
      policy_->Assign(net);
    } else {
      policy_.emplace(net, ObservationScaler(domain));
    }
    algorithm_ = s.algorithm();
    if (new_stage) {
      const AttractorSet& attractors = basins_.classifier->attractors();
      EpisodeConfig ep = FromProto(s.episode(), attractors, domain);
      ep.randomization.labeler = basins_.labeler;  // the ground truth the learner checks with
      Validate(ep, *system_, attractors);
      RolloutConfig rc;
      rc.envs = options_.envs;
      rc.noise = s.has_noise() ? NoiseFromProto(s.noise()) : options_.noise;
      rc.seed = options_.seed + options_.actor_id + 1000 * static_cast<uint64_t>(stages_);
      rc.actor_id = options_.actor_id;
      if (worker_) steps_before_worker_ += worker_->env_steps();
      worker_ = std::make_unique<RolloutWorker>(system_, basins_.For(ep.reward), ep, rc,
                                                options_.integrator);
      episode_ = s.episode();
      stats_->stage_changes = stages_++;
      Log("policy version " + std::to_string(s.version()) + " (" + s.algorithm() +
          ", F=" + std::to_string(ep.bound) + ", " + s.episode().from_attractor() + "->" +
          s.episode().to_attractor() + ", noise " + rc.noise.kind +
          "): new stage, rollout worker rebuilt");
    }
    if (stats_->versions == 0) {
      stats_->first_version = s.version();
      char after[64];
      std::snprintf(after, sizeof after, ", %.3f s after joining", Since(joined_));
      Log("first policy: version " + std::to_string(s.version()) + after);
    }
    ++stats_->versions;
    stats_->last_version = s.version();
    version_ = s.version();
    per_version_ = 0;
    last_new_version_ = clock_.Now();
    return false;
  }

  SystemPtr system_;
  RewardBasins& basins_;
  ActorOptions options_;
  std::ostream* log_;
  ActorStats* stats_;
  pb::SystemSpec expected_system_;
  Inbox<pb::PolicySnapshot>& policy_reader_;
  Outbox<pb::Trajectory>& writer_;
  const Clock& clock_;
  std::optional<MlpPolicy> policy_;
  std::string algorithm_;
  pb::EpisodeConfig episode_;
  std::unique_ptr<RolloutWorker> worker_;
  uint64_t version_ = 0;
  int stages_ = 0;
  long steps_before_worker_ = 0;
  int64_t limit_ = 0;           // trajectories per version, 0 = none
  int64_t per_version_ = 0;     // published under version_
  bool producer_ = true;        // not paused by the last publication
  double limit_reached_ = 0.0;  // clock_ times
  double last_new_version_ = 0.0;
  double joined_ = 0.0;
};

}  // namespace

void Validate(const ActorOptions& options) {
  if (options.envs < 1 || options.envs > kMaxEnvs)
    throw InputError("--envs must be in [1, " + std::to_string(kMaxEnvs) + "], got " +
                     std::to_string(options.envs));
  if (!(options.idle_timeout > 0.0) || !std::isfinite(options.idle_timeout))
    throw InputError("--idle-timeout must be > 0 seconds");
  Validate(options.noise);
}

ActorExit RunActorLoop(SystemPtr system, RewardBasins& basins, const ActorOptions& options,
                       Inbox<pb::PolicySnapshot>& policies, Outbox<pb::Trajectory>& trajectories,
                       const Clock& clock, std::ostream* log, ActorStats* stats,
                       const std::atomic<bool>* stop) {
  Validate(options);
  ActorStats local;
  Actor actor(std::move(system), basins, options, policies, trajectories, clock, log,
              stats ? stats : &local);
  return actor.Run(stop);
}

// Why an actor cannot act with a snapshot ("" if it can): another system or
// parameters, a network it cannot load (sizes, non-finite weights) or of
// another observation width, an episode it cannot run; final snapshots too
// (the learner's final is its last snapshot, flagged). The Policy reader
// rejects and counts such samples, so a forged or foreign one is ignored
// instead of ending the actor.
std::string CheckSnapshot(const pb::PolicySnapshot& s, const DynamicalSystem& system,
                          const pb::SystemSpec& expected, const AttractorSet& attractors) {
  try {
    CheckSameSystem(expected, s.system());
    Domain domain;
    SystemFromProto(s.system(), &domain);
    const Mlp net = MlpFromProto(s.actor());
    if (net.input_size() != system.ObsDim() || net.output_size() != 1)
      return "policy network " + network_params::SizesText(net.sizes()) + " does not take " +
             std::to_string(system.ObsDim()) + " observations to 1 action";
    Validate(FromProto(s.episode(), attractors, domain), system, attractors);
    if (s.has_noise()) Validate(NoiseFromProto(s.noise()), system);
  } catch (const InputError& e) {
    return std::string("policy: ") + e.what();
  }
  return "";
}

ActorExit RunActor(SystemPtr system, RewardBasins& basins, const ActorOptions& options,
                   std::ostream* log, ActorStats* stats, const std::atomic<bool>* stop) {
  Validate(options);
  auto participant = dds::MakeParticipant(options.participant);
  dds::ReaderOptions checks;
  checks.validate = [&system = *system, expected = ToProto(*system, system->DefaultDomain()),
                     &attractors = basins.classifier->attractors()](
                        const dds::Envelope&, const google::protobuf::Message& body,
                        std::string* why) {
    const std::string bad =
        CheckSnapshot(static_cast<const pb::PolicySnapshot&>(body), system, expected, attractors);
    if (!bad.empty() && why) *why = bad;
    return bad.empty();
  };
  dds::DdsInbox<pb::PolicySnapshot> policies(participant, pb::PAYLOAD_KIND_POLICY,
                                             std::move(checks));
  dds::DdsOutbox<pb::Trajectory> trajectories(participant, pb::PAYLOAD_KIND_TRAJECTORY,
                                              dds::WriterOptions{.sender_id = options.actor_id});
  const SteadyClock clock;
  return RunActorLoop(std::move(system), basins, options, policies, trajectories, clock, log, stats,
                      stop);
}

}  // namespace attractor
