// `attractor-evaluator robustness RUN_DIR`: how a run's policies behave when
// the plant, its sensor or its actuator differs from the model they were
// trained on (issue #17 item 2, README "Robustness"). Each stage's final
// policy (policy-F<bound>.pb) is replayed, deterministically, from the same
// seeded initial states as the run's own evaluation, under
//   nominal           the model itself (equals the run's final evaluation
//                     when --rollouts is the run's eval_rollouts);
//   parameter         each system parameter scaled by 0.8, 0.9, 1.1, 1.2,
//                     one at a time: the plant is that other system, whose
//                     attractors are found again and matched to the
//                     model's (MatchAttractor); the reward classifier (the
//                     controller's idea of "arrived") stays the model's,
//                     the verification is the plant's ground truth;
//   obs_noise         Gaussian sensor noise, sigma = 1%, 5%, 10% of each
//                     variable's domain width (common/episode.h Perturbation);
//   action_delay      the action chosen one control step earlier;
//   actuator_gain     the plant receives 0.8 or 1.2 times the action.
// A row's note says when the plant lost the target attractor (verified 0),
// merged it with the initial one, or lost the initial one (verified is then
// measured but no switch is needed).
// Writes robustness.csv and robustness.json (common/run/run_dir.h) and
// robustness.png into the run directory, prints the table (or, --json, the
// JSON). A directory that already holds the files is refused (nothing saved
// is replaced).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "common/attractors.h"
#include "common/config.h"
#include "common/dynamical_system.h"
#include "common/episode.h"
#include "common/run/run_dir.h"

namespace attractor {

struct RobustnessCommand {
  SystemConfig system;
  std::string run_dir;
  std::string basin_model;  // empty: the cached model of the system
  int rollouts = 200;       // per stage and condition, >= 1
  uint64_t seed = 424242;   // base seed of the initial states (the run's evaluation's)
  bool json = false;
  std::string gnuplot = "gnuplot";
  // The factors of the "parameter" conditions (finite, > 0).
  std::vector<double> param_scales = {0.8, 0.9, 1.1, 1.2};
};

// One perturbation to replay under (a row of the table per stage).
struct RobustnessCondition {
  std::string perturbation;   // as RobustnessRow::perturbation
  std::string parameter;      // "parameter" only
  double value = 1.0;         // factor, sigma fraction, steps or gain
  std::string Label() const;  // "nominal", "delta x0.8", "obs noise 5%", ...
};

// The conditions for a system with these parameters, in table order:
// nominal; each parameter x each scale (0.8, 0.9, 1.1, 1.2 by default); obs
// noise 1%, 5%, 10%; action delay 1; actuator gain 0.8, 1.2.
std::vector<RobustnessCondition> RobustnessConditions(const std::vector<Param>& params,
                                                      const std::vector<double>& scales = {
                                                          0.8, 0.9, 1.1, 1.2});

// The episode options of a sensor or actuator condition (nominal and
// "parameter" leave the episode as it is).
EpisodeConfig PerturbedEpisode(const EpisodeConfig& episode, const RobustnessCondition& c);

// The index in plant of the attractor that continues a (an attractor of the
// model): the nearest by the symmetric Hausdorff distance between their
// points (evaluator/attractor_sweep.h AttractorDistance) among those of the
// same kind (autonomous: fixed point or limit cycle; forced: any period),
// within match_tol x max(1, |max_abs(a)|, |max_abs(b)|); -1 if none is.
int MatchAttractor(const Attractor& a, const AttractorSet& plant, double match_tol = 0.5);

// Throws InputError (one line) for a missing or malformed run directory, a
// directory that already holds robustness.csv / .json, no policy file, a
// policy of another system, bad --rollouts; std::runtime_error if gnuplot
// fails.
void RunRobustness(const RobustnessCommand& command, std::ostream& out, std::ostream* progress);

}  // namespace attractor
