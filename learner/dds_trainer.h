// The distributed learner (DESIGN.md §3): the in-process trainer's loop
// (learner/trainer.h Train: learners, curriculum, evaluation, run result) with
// actors over DDS as its ExperienceSource.
//
//   Policy        learner -> actors: PolicySnapshot {version, episode config,
//                 actor network, rate limit, run position}; the last one is
//                 flagged final.
//   EpisodePolicy learner -> evaluator: the snapshot at the end of every
//                 episode (kept for a late evaluator), then one flagged final.
//   Trajectory    actors -> learner: finished rollouts, policy_version set;
//                 rejected by the reader (and counted) if of another system or
//                 with wrong sizes, non-finite values or |action| > bound.
//   EvalReport    learner -> anyone: only if this process evaluates
//                 (config.evaluate); normally attractor-evaluator publishes it.
// Published versions carry the learner's incarnation (restarts with --resume)
// in bits 40 and up, so they keep increasing across a restart; trajectories of
// an earlier incarnation are stale.
//
// CEM: version v is published; the first N trajectories of version v (and of
// the current stage) are the episode's batch; other versions are stale
// (counted, not used). Each actor is asked to publish at most ceil(N / actors)
// trajectories per version.
// DDPG (Ape-X-DPG style): one ingested trajectory = one episode. Its
// transitions enter the replay buffer and the rate limiter applies
// updates_per_step updates per ingested environment step (credit carried
// over); the actor is published every publish_every updates. Actors publish
// at most max_trajectories_per_version trajectories per version before waiting
// for a newer one, and only some actors publish under a snapshot: the
// budget, trajectories per publication, grows by one when nothing is queued
// at a publication and shrinks by one when more is queued than the learner
// consumes between two publications; it goes to as few actors as it takes
// (at least max_trajectories_per_version each), the least recently used,
// and the snapshot pauses the others (paused_actors). So production follows
// consumption whatever the number of actors: when an episode
// published nothing and nothing is queued, or the learner finds nothing to
// learn from, it publishes the same version again ("go on"). Staleness of a
// trajectory = the number of publications newer than its policy version;
// beyond max_staleness plus its actor's link lag it is dropped (counted
// stale). The link lag: of those publications, the ones made before the
// trajectory arrived in this process, the fewest among the actor's last 16
// trajectories (what its round trip costs one made at once; ~0 on loopback,
// RTT / publication interval over a slow link).
//
// Thread safety: TrainOverDds runs on the calling thread; DDS threads only
// queue samples (common/dds/topics.h).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>

#include "common/channels.h"
#include "common/dds/participant.h"
#include "learner/trainer.h"

namespace attractor::learner {

struct DdsRunOptions {
  dds::ParticipantOptions participant;   // domain, run id (partition), profile
  double idle_timeout = 30.0;            // seconds without any trajectory: error
  int publish_every = 50;                // ddpg: updates between publications, > 0
  int max_staleness = 4;                 // ddpg: publications behind, beyond the link lag,
                                         // before a drop; < 0: never
  int max_trajectories_per_version = 1;  // ddpg: per producing actor, at least; 0 = no limit
  // > 0: the first publication waits until this many actors' Trajectory
  // writers have matched (at most idle_timeout seconds, then an error).
  int min_actors = 0;
  // Not empty: dds.json written there while the run goes ("running": true),
  // at most once per stats_interval seconds, after an episode.
  std::string stats_path;
  double stats_interval = 1.0;
};

// Throws InputError naming the field.
void Validate(const DdsRunOptions& options);

struct DdsTrainResult {
  TrainResult train;
  DdsRunStats stats;
};

// Thrown when another learner of a later incarnation (a --resume of this
// run) publishes the same run: this learner stops at once, without a
// checkpoint (the other one owns checkpoint.pb now) and without the final
// snapshot (the actors belong to the other one).
struct SupersededError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Runs the curriculum with actors over DDS and publishes a final snapshot at
// the end (also when it throws). progress gets Train's episode lines, a
// "[dds] ..." line every 10 episodes, and a line when an actor's first
// trajectory is used or its trajectories are used again after a gap of more
// than 3 s (a restarted actor, a link that came back). Another learner
// publishing the same run: of a later incarnation, SupersededError; of the
// same one (two learners started for one run), std::runtime_error; of an
// earlier one, a warning (that one stops when it sees ours). Throws std::runtime_error when no
// trajectory arrives for idle_timeout seconds, InputError on bad options.
DdsTrainResult TrainOverDds(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                            GroundTruthLabeler& truth, const TrainerConfig& config,
                            const DdsRunOptions& options, std::ostream* progress,
                            const std::atomic<bool>* stop = nullptr);

// What the distributed learner talks to: the topics above, and the clock.
// TrainOverDds builds them over DDS; unit tests use the fakes of tests/fakes.
struct LearnerChannels {
  Outbox<pb::PolicySnapshot>& policies;          // Policy
  Outbox<pb::PolicySnapshot>& episode_policies;  // EpisodePolicy
  Outbox<pb::EvalReport>& reports;               // EvalReport
  Inbox<pb::Trajectory>& trajectories;           // Trajectory, validated
  Inbox<pb::PolicySnapshot>& other_learners;     // Policy of this run, read back
  const Clock& clock;
  std::function<void()> after_final;  // after the final snapshots (may be empty)
};

// TrainOverDds over any channels (options.participant unused).
DdsTrainResult TrainOverChannels(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                                 GroundTruthLabeler& truth, const TrainerConfig& config,
                                 const DdsRunOptions& options, const LearnerChannels& channels,
                                 std::ostream* progress, const std::atomic<bool>* stop = nullptr);

// The distributed learner's end-of-run table: per stage episodes and
// environment steps, then the run's DDS figures (no success rates: those are
// the evaluator's).
std::string LearnerTable(const TrainerConfig& config, const DdsTrainResult& result);

}  // namespace attractor::learner
