// Conversions between the core's types and the protobuf messages of
// idl/attractor.proto (the schema of every payload and file).
#pragma once

#include <cstdint>
#include <limits>
#include <span>

#include "attractor.pb.h"
#include "common/attractors.h"
#include "common/dynamical_system.h"
#include "common/episode.h"
#include "common/rollout/noise.h"

namespace attractor {

// Schema version written into SystemSpec; readers refuse other versions.
inline constexpr uint32_t kSystemSpecSchema = 1;

pb::SystemSpec ToProto(const DynamicalSystem& system, const Domain& domain);
// Rebuilds the system a spec describes: from its definition (a file-defined
// system, SystemFromDefinition with the spec's parameters) or by name (a
// built-in). Throws InputError naming what is wrong: another schema version,
// an unknown system or parameter, a bad definition, a bad domain.
SystemPtr SystemFromProto(const pb::SystemSpec& spec, Domain* domain = nullptr);
// Throws InputError naming the first parameter that differs, or "another
// system definition (equations differ)" (for files and samples made for
// another system, other parameters or other equations).
void CheckSameSystem(const pb::SystemSpec& expected, const pb::SystemSpec& got);

pb::EpisodeConfig ToProto(const EpisodeConfig& config, const AttractorSet& attractors);
// The inverse, with the attractors looked up by name and the given domain.
// Throws InputError for an attractor the set does not know.
EpisodeConfig FromProto(const pb::EpisodeConfig& episode, const AttractorSet& attractors,
                        const Domain& domain);

pb::NoiseSpec ToProto(const NoiseConfig& noise);
// The inverse (unchecked: Validate(NoiseConfig)).
NoiseConfig NoiseFromProto(const pb::NoiseSpec& noise);

// The constraints of an episode config (unchecked: Validate(Constraints)).
Constraints ConstraintsFromProto(const pb::EpisodeConfig& episode);
// The randomized parameter ranges of an episode config (unchecked).
std::vector<ParamRange> RangesFromProto(const pb::EpisodeConfig& e);
// Whether two episode configs randomize the same ranges.
bool SameRandomization(const pb::EpisodeConfig& a, const pb::EpisodeConfig& b);
// Whether two episode configs carry the same constraints (the actor's and
// the learner's test for "same stage" beyond bound, direction and reward).
bool SameConstraints(const pb::EpisodeConfig& a, const pb::EpisodeConfig& b);

// Records env i of an EnvBatch as a Trajectory: Begin after Reset, Add once per
// Step (before the env moves on to the next step), End when done.
class TrajectoryRecorder {
 public:
  TrajectoryRecorder(const pb::SystemSpec& system, const pb::EpisodeConfig& episode);
  void Begin(const EnvBatch& envs, int i, uint64_t seed);
  // observation: the one the action was chosen from; unclipped: the action
  // before clipping and projection (recorded if finite).
  void Add(std::span<const double> observation, const EnvBatch& envs, int i,
           double unclipped = std::numeric_limits<double>::quiet_NaN());
  // Returns the finished trajectory and starts afresh.
  pb::Trajectory End(const EnvBatch& envs, int i);
  // A spent trajectory whose memory (steps, observations) the next Begin
  // reuses instead of allocating it anew; its contents are discarded.
  void Reuse(pb::Trajectory&& spent) { t_ = std::move(spent); }

 private:
  pb::Trajectory t_;
  pb::SystemSpec system_;
  pb::EpisodeConfig episode_;
};

}  // namespace attractor
