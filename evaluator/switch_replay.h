// Replaying a saved policy in one controlled switch, finely sampled: the
// switch figures of `attractor-evaluator report` and `reproduction`.
// Implemented in run_report.cc. Units: time in the system's time units.
// Thread safety: stateless functions; SimulateSwitch uses the classifier it is
// given (not shared with other threads during the call).
#pragma once

#include <cstdint>
#include <vector>

#include "common/basins/basin_classifier.h"
#include "common/episode.h"
#include "common/integrator.h"
#include "common/policy/mlp_policy.h"

namespace attractor {

// A controlled switch, finely sampled (every 0.05 time units outside control,
// 5 samples per control step).
struct SwitchSample {
  double t;
  std::vector<double> obs;  // the observation: [x..., phi] (forced) or [x...]
  double action;
  int phase;  // 1 = uncontrolled Phase 1, 2 = control, 3 = free afterwards
  double x() const { return obs[0]; }  // the first state variable
};
struct SwitchTrace {
  std::vector<SwitchSample> samples;
  bool reached = false;                       // the classifier said the target basin was reached
  double control_start = 0, control_end = 0;  // time span of Phase 2
};
// s0 and Phase-1 duration exactly as an episode with this seed draws them.
struct SwitchStart {
  std::vector<double> s0;  // the observation [x..., phi] or [x...]
  double phase1 = 0.0;
};
SwitchStart DrawSwitchStart(SystemPtr system, BasinClassifier& basins, const EpisodeConfig& ep,
                            uint64_t seed, const IntegratorOptions& integ);
// From start (at time t0): Phase 1 (free, start.phase1 long), control by
// policy (action projected onto ep's constraints as an episode does, the clip
// to [-F, F] without them) until the classifier says ep.to, a state limit is
// left or T2 has passed, then free_time of free motion.
SwitchTrace SimulateSwitch(SystemPtr system, BasinClassifier& basins, const MlpPolicy& policy,
                           const EpisodeConfig& ep, const SwitchStart& start,
                           const IntegratorOptions& integ, double t0 = 0.0,
                           double free_time = 40.0);

// The switch of an episode with this seed (DrawSwitchStart, then the above).
std::vector<SwitchSample> SimulateSwitch(SystemPtr system, BasinClassifier& basins,
                                         const MlpPolicy& policy, const EpisodeConfig& ep,
                                         uint64_t seed, const IntegratorOptions& integ);

}  // namespace attractor
