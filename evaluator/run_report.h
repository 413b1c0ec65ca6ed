// `attractor-evaluator report RUN_DIR`: the figures and the report of a
// training run directory (written by attractor-learner):
//   learning_curve.png - success (classifier and verified) and mean return
//                        (+- std) against episode and against training
//                        samples, like the paper's learning-curve figure;
//   switch.png         - one controlled switch per stage's final policy:
//                        x(t) through Phase 1, the control segment (shaded)
//                        and 40 time units of free motion after it, with the
//                        action below, like the paper's CEM/DDPG figures;
//   switch.csv         - the data of switch.png (stage,bound,t,x,v,action,phase);
//   report.md          - the success table and the figures.
// The switch is simulated again from the run's policy files with the reward
// basin model, so the figure shows exactly the saved policies.
// Thread safety: none needed (one call at a time).
#pragma once

#include <iosfwd>
#include <string>

#include "common/config.h"

namespace attractor {

struct ReportCommand {
  SystemConfig system;
  std::string run_dir;
  std::string basin_model;  // empty: the cached model of the system
  uint64_t seed = 1;        // initial state of the plotted switches
  std::string gnuplot = "gnuplot";
  // The run's algorithm and direction; if algo is empty they come from the
  // run directory's config.toml.
  std::string algo, from, to;
  std::string reward;  // the run's reward setting (common/basins/reward_basins.h); with algo
};
// Throws InputError for a missing or malformed run directory (naming the
// file and line) or a missing gnuplot.
void RunReport(const ReportCommand& command, std::ostream& out);

}  // namespace attractor
