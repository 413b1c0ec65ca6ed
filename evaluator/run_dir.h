// Reading a training run directory (as written by attractor-learner: eval.csv,
// config.toml, policy-F<bound>.pb) and replaying a saved policy in one
// controlled switch; shared by `attractor-evaluator report` and
// `attractor-evaluator reproduction`. Implemented in run_report.cc.
// Units: time in the system's time units; env_steps in control steps.
// Thread safety: stateless functions; SimulateSwitch uses the classifier it is
// given (not shared with other threads during the call).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/basin_classifier.h"
#include "common/config.h"
#include "common/episode.h"
#include "common/integrator.h"
#include "common/systems.h"
#include "learner/mlp_policy.h"

namespace attractor {

// One row of eval.csv (learner/trainer.h EvalCsvHeader).
struct CurveRow {
  int stage = 0, episode = 0, global_episode = 0;
  double bound = 0, env_steps = 0, success = 0, verified = 0, ret = 0, ret_std = 0, time = 0,
         impulse = 0, wall = 0;
  int line = 0;  // line number in the file (header = 1)
};
// Reads an eval.csv: exactly the trainer's header and 13 finite numbers per
// line, every line ending in a newline (a cut last line is truncation).
// Throws InputError naming the file and line; an empty curve is refused.
std::vector<CurveRow> ReadCurve(const std::string& path);

// The [run] table of a run's config.toml.
struct RunConfig {
  std::string algo, from, to;
  std::string variant = "paper";  // [run] variant; absent: "paper"
  std::string reward;             // [run] reward setting (learner/basin_source.h); absent: ""
  uint64_t seed = 0;
  int episodes = 0;            // per bound
  std::vector<double> bounds;  // the curriculum, non-empty
};
// Throws InputError naming the file (and the line of a syntax error, or the
// missing or mistyped key).
RunConfig ReadRunConfig(const std::string& path);

// File name of a stage's final policy: "policy-F<bound>.pb" (bound printed
// as the trainer prints it: 4, 2, 0.5).
std::string PolicyFileName(double bound);
// Loads a policy-F<bound>.pb (pb::NetworkParams). Throws InputError.
learner::MlpPolicy LoadPolicy(const std::string& path, const Domain& domain);

// A controlled switch, finely sampled (every 0.05 time units outside control,
// 5 samples per control step).
struct SwitchSample {
  double t, x, v, phi, action;
  int phase;  // 1 = uncontrolled Phase 1, 2 = control, 3 = free afterwards
};
struct SwitchTrace {
  std::vector<SwitchSample> samples;
  bool reached = false;                       // the classifier said the target basin was reached
  double control_start = 0, control_end = 0;  // time span of Phase 2
};
// s0 and Phase-1 duration exactly as an episode with this seed draws them.
struct SwitchStart {
  std::vector<double> s0;  // x, v, phi
  double phase1 = 0.0;
};
SwitchStart DrawSwitchStart(SystemPtr system, BasinClassifier& basins, const EpisodeConfig& ep,
                            uint64_t seed, const IntegratorOptions& integ);
// From start (at time t0): Phase 1 (free, start.phase1 long), control by
// policy (action clipped to [-F, F]) until the classifier says ep.to or T2
// has passed, then free_time of free motion.
SwitchTrace SimulateSwitch(SystemPtr system, BasinClassifier& basins,
                           const learner::MlpPolicy& policy, const EpisodeConfig& ep,
                           const SwitchStart& start, const IntegratorOptions& integ,
                           double t0 = 0.0, double free_time = 40.0);

// The switch of an episode with this seed (DrawSwitchStart, then the above).
std::vector<SwitchSample> SimulateSwitch(SystemPtr system, BasinClassifier& basins,
                                         const learner::MlpPolicy& policy, const EpisodeConfig& ep,
                                         uint64_t seed, const IntegratorOptions& integ);

}  // namespace attractor
