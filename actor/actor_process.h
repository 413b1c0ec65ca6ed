// The attractor-actor process body (DESIGN.md §3): subscribes to the learner's
// Policy topic, rolls out with the newest snapshot through a RolloutWorker and
// publishes every finished Trajectory (policy_version and actor_id set).
//
// - A newer snapshot replaces the policy between rollout steps (DDPG,
//   continuous mode) or between batches (CEM: a batch of `envs` episodes is
//   one version); a snapshot with another episode config (a new curriculum
//   stage) rebuilds the RolloutWorker, with episode seeds
//   seed + actor_id + 1000 * stage_changes.
// - Rate limit: after snapshot.max_trajectories_per_version trajectories under
//   one version the actor waits for a newer one, at most throttle_wait
//   seconds, then goes on (a learner that waits for more never deadlocks);
//   the same version published again also lets it go on. DDPG: an actor in
//   a snapshot's paused_actors publishes nothing under it and waits the same
//   way.
// - Publishes only while a Trajectory reader is matched (Outbox::Peers): the
//   topic is volatile, so a trajectory written with none would reach nobody
//   (a new actor whose writer the learner has not matched yet, a learner
//   gone); it waits as for a policy meanwhile.
// - Ends on a snapshot flagged final, on *stop, or after idle_timeout seconds
//   without a new policy version.
//
// Thread safety: RunActor runs on the calling thread; DDS threads only queue.
#pragma once

#include <atomic>
#include <cstdint>
#include <iosfwd>
#include <memory>

#include "attractor.pb.h"
#include "common/basins/basin_classifier.h"
#include "common/basins/reward_basins.h"
#include "common/channels.h"
#include "common/dds/participant.h"
#include "common/dynamical_system.h"
#include "common/integrator.h"
#include "common/rollout/noise.h"

namespace attractor {

// Environments of one actor step as one batch: limited (memory; deploy/train
// with --envs 100000000 restarted its actors 259 times).
inline constexpr int kMaxEnvs = 100000;

struct ActorOptions {
  dds::ParticipantOptions participant;  // domain, run id, profile
  uint32_t actor_id = 0;
  int envs = 1;       // environments stepped together, 1..kMaxEnvs
  uint64_t seed = 1;  // base seed; episode seeds use seed + actor_id
  NoiseConfig noise;  // exploration
  IntegratorOptions integrator;
  double idle_timeout = 30.0;  // seconds without a new policy version: exit
  double throttle_wait = 1.0;  // seconds, see the rate limit above
  // Log "published trajectory N (N+1 in all)" after each trajectory DDS
  // accepted (N: its envelope sequence number): what a SIGKILLed actor had
  // published is then in its log (the chaos soak's accounting).
  bool log_published = false;
};

// kIdle: no new version for idle_timeout after at least one; kNoLearner: no
// policy at all within idle_timeout (the executable exits 1).
enum class ActorExit { kFinal, kIdle, kNoLearner, kStopped };

struct ActorStats {
  int64_t versions = 0;  // distinct policy versions received
  uint64_t first_version = 0;
  uint64_t last_version = 0;
  int64_t trajectories = 0;  // published
  int64_t publish_failures = 0;
  long env_steps = 0;
  int stage_changes = 0;
};

// Throws InputError on bad options or a snapshot for another system (the
// learner and this actor disagree on --param), std::runtime_error from DDS.
// basins: the reward classifiers; each stage uses basins.For(the snapshot's
// reward setting).
ActorExit RunActor(SystemPtr system, RewardBasins& basins, const ActorOptions& options,
                   std::ostream* log, ActorStats* stats, const std::atomic<bool>* stop);

// Throws InputError on bad options.
void Validate(const ActorOptions& options);

// The actor's loop over any transport and clock: what RunActor runs over DDS
// (options.participant unused here); unit tests run it on the fakes of
// tests/fakes. The references must outlive the call.
ActorExit RunActorLoop(SystemPtr system, RewardBasins& basins, const ActorOptions& options,
                       Inbox<pb::PolicySnapshot>& policies, Outbox<pb::Trajectory>& trajectories,
                       const Clock& clock, std::ostream* log, ActorStats* stats,
                       const std::atomic<bool>* stop);

}  // namespace attractor
