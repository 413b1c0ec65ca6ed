// Learner checkpoints (pb::Checkpoint): everything needed to resume a run —
// networks, target networks, optimizer state, replay buffer, the learner's RNG
// state and counters — written atomically (temp file, fsync, rename) with a
// content hash. A checkpoint of another system or parameters, another
// algorithm or schema version, or a truncated or corrupted file is refused
// with an InputError that says which.
// Stateless functions; the learners passed in are read or written in place.
#pragma once

#include <cstdint>
#include <string>

#include "attractor.pb.h"
#include "learner/cem.h"
#include "learner/ddpg.h"

namespace attractor::learner {

inline constexpr uint32_t kCheckpointSchema = 1;

// Where the run stands; stored with the learner's state.
struct RunPosition {
  uint32_t stage = 0;
  uint32_t episode = 0;  // episodes done in the stage
  uint64_t env_steps = 0;
  uint32_t incarnation = 0;  // learner restarts (--resume) so far
};

pb::Checkpoint MakeCheckpoint(CemLearner& cem, const pb::SystemSpec& system, const RunPosition& at);
pb::Checkpoint MakeCheckpoint(DdpgLearner& ddpg, const pb::SystemSpec& system,
                              const RunPosition& at);
// Throws InputError if the checkpoint is for the other algorithm or its
// networks do not fit the learner's.
RunPosition Restore(const pb::Checkpoint& checkpoint, CemLearner* cem);
RunPosition Restore(const pb::Checkpoint& checkpoint, DdpgLearner* ddpg);

void SaveCheckpoint(const std::string& path, pb::Checkpoint checkpoint);
// expected: the system the caller runs; algorithm: "cem" or "ddpg".
pb::Checkpoint LoadCheckpoint(const std::string& path, const pb::SystemSpec& expected,
                              const std::string& algorithm);

// Warm start of a fresh run (--init-policy, --init-critic; README
// "Transfer"): policy_file, a pb::NetworkParams file (a run's
// policy-F<bound>.pb), goes into CEM's policy or DDPG's actor and target
// actor; critic_checkpoint, a DDPG checkpoint.pb (the critic is saved only
// there), gives its critic to the critic and the target critic. The
// checkpoint may be of another system (the point of a transfer) as long as
// the networks fit. Optimizers, replay buffer and counters stay fresh. An
// empty path is skipped. Throws InputError, one line naming the flag and the
// file, when it cannot be read, does not parse, is no DDPG checkpoint (or is
// corrupted), or its network does not fit the learner's (kind, shape,
// activations); the learner is unchanged then.
void WarmStart(const std::string& policy_file, const std::string& critic_checkpoint,
               CemLearner* cem, DdpgLearner* ddpg);

}  // namespace attractor::learner
