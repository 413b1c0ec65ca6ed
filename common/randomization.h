// Domain randomization (README "Domain randomization", DESIGN.md §2): an
// episode option that draws system parameters per episode, uniformly from
// ranges, from the episode's own seed, so a run stays repeatable for a seed.
// The episode runs on the drawn system: its initial state is sampled in the
// drawn system's basin of the initial attractor, and its reward and end use
// the drawn system's ground truth (common/labeler.h), with the model's
// attractors carried to the drawn parameters by continuation (free
// simulation from each attractor's points; no discovery, no basin model per
// draw). Measured (README "Domain randomization"): ~1.1 ms per randomized
// control step (labeling, with the episode's continuation and s0 sampling)
// against ~100 s per basin model, so the ground truth is the affordable
// choice.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/attractors.h"
#include "common/dynamical_system.h"
#include "common/labeler.h"

namespace attractor {

// One randomized parameter: drawn uniformly from [lo, hi] (absolute values;
// lo == hi is a constant, lo < hi a range).
struct ParamRange {
  std::string name;
  double lo = 0.0;
  double hi = 0.0;
  bool operator==(const ParamRange&) const = default;
};

struct Randomization {
  std::vector<ParamRange> ranges;  // empty: the nominal system
  // The ground truth's settings (the basin model's labeler, set by the
  // learner and the actor from the model they load; not on the wire).
  LabelerOptions labeler;
  bool Any() const { return !ranges.empty(); }
};

// Parses one --randomize item against the nominal system: "NAME=LO:HI"
// (absolute values) or "NAME=*LO:HI" (factors of NAME's nominal value).
// Throws InputError, one line quoting the item: empty item, no '=', an
// unknown parameter (with the nearest name), a bound that is not a finite
// number, LO > HI.
ParamRange ParseParamRange(const std::string& text, const DynamicalSystem& nominal);
// The same without a system: absolute "NAME=LO:HI" only (config.toml).
ParamRange ParseAbsoluteParamRange(const std::string& text);
// "NAME=LO:HI", numbers in their shortest round-trip text.
std::string FormatParamRange(const ParamRange& range);

// Throws InputError naming the flag: an unknown or repeated name, LO > HI or
// a non-finite bound, a value the system refuses, or a corner of the ranges
// (every combination of the bounds, up to 10 parameters) where one of
// attractors does not persist (merges with another, or its continuation is
// not finite).
void Validate(const std::vector<ParamRange>& ranges, const SystemPtr& nominal,
              const AttractorSet& attractors, const LabelerOptions& labeler);

// The draw of an episode with seed `seed`: one Uniform(lo, hi) per range, in
// order, from Rng(seed ^ kRandomizeSalt) (lo == hi gives lo exactly).
inline constexpr uint64_t kRandomizeSalt = 0x72616e646f6dULL;  // "random"
std::vector<Param> DrawParams(const std::vector<ParamRange>& ranges, uint64_t seed);

// The nominal system with these parameter values (the others nominal): a
// built-in by name, a file system from its Definition(). Throws InputError
// if the system refuses a value.
SystemPtr WithParams(const DynamicalSystem& nominal, const std::vector<Param>& values);

// The attractors of `nominal` carried to `drawn`: each point integrated
// freely for `periods` sampling periods of the drawn system (a stable
// attractor's continuation attracts the nominal point for small changes).
// Names and order are kept. Throws std::runtime_error when a continuation is
// not finite or two attractors end closer than a tenth of their nominal
// distance (the attractor did not persist).
AttractorSet ContinueAttractors(const SystemPtr& drawn, const AttractorSet& nominal,
                                const IntegratorOptions& integrator, int periods = 200);

// An episode's drawn system and its ground truth.
struct DrawnSystem {
  std::vector<Param> params;  // the draw, in the ranges' order
  SystemPtr system;
  std::shared_ptr<GroundTruthLabeler> truth;  // with the continued attractors
};

// The drawn system of an episode with seed `seed` (DrawParams, WithParams,
// ContinueAttractors, its labeler with randomization.labeler).
DrawnSystem MakeDrawnSystem(const SystemPtr& nominal, const AttractorSet& attractors,
                            const Randomization& randomization, uint64_t seed);
// The drawn system of given parameter values.
DrawnSystem MakeDrawnSystem(const SystemPtr& nominal, const AttractorSet& attractors,
                            const LabelerOptions& labeler, std::vector<Param> params);

}  // namespace attractor
