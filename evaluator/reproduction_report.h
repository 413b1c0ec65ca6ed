// `attractor-evaluator reproduction REPRO_DIR`: the report of a reproduction
// of the paper. REPRO_DIR holds one training run directory per (algorithm,
// direction, seed[, variant]) as attractor-learner writes it (eval.csv,
// config.toml, policy-F<bound>.pb); runs are the immediate subdirectories
// holding both eval.csv and config.toml (sorted by name; others are ignored).
// [run] variant in config.toml names the variant (absent: "paper").
//
// Written into REPRO_DIR, each file atomically:
//   table.csv   - one row per (variant, algo, from, to, bound), header
//                 kReproductionTableHeader (below);
//   report.md   - the table (mean ± std over seeds), the figures, coverage;
//   learning_curves.png         - (a) CEM / (b) DDPG success rate (verified
//                 and classifier), (c) CEM / (d) DDPG mean return ± std,
//                 against episode, both directions, mean over seeds with a
//                 min..max band, stage boundaries marked;
//   learning_curves_samples.png - the same against environment samples;
//   switch_<algo>.png (+ .csv)  - per bound F one continuous x(t): an SA->LA
//                 switch by the SA->LA run's policy-F.pb, then LA->SA by the
//                 LA->SA run's, continuing from where the first ended
//                 (or from a fresh LA state when the first did not end in
//                 LA's basin); control shaded, the action on the right axis;
//   basins.png                  - the basin model's x-x' slices (basins plot).
// The figures above are those of the "paper" variant (else the first variant
// by name); every other variant V gets its own set, named
// learning_curves-V.png, learning_curves_samples-V.png, switch_<algo>-V.png
// (+ .csv). The switches use the lowest seed of each direction. Every simulation uses the
// basin model (--basin-model, else the system's cached model).
// Units: time in the system's time units; samples in control steps.
// Thread safety: none needed (one call at a time).
#pragma once

#include <iosfwd>
#include <string>

#include "common/config.h"

namespace attractor {

// table.csv's header. Per row, over the seeds (runs) of the group that reached
// the bound's stage; means and stds over seeds, std the sample standard
// deviation (n - 1; 0 with one seed):
//   seeds               runs in the row;
//   success_*           classifier success of the stage's final evaluation;
//   verified_*          verified (ground truth) success of it; _min over seeds;
//   episodes_to_90_*    first episode of the stage (from 1) with verified
//                       success >= 0.9, over the seeds that reached it (-1
//                       when none did); never_90 = seeds that did not;
//   samples_to_90_*     env_steps at that episode minus env_steps at the end
//                       of the previous stage (control steps), same seeds;
//   control_time_mean   mean control time of the final evaluation (time units);
//   impulse_mean        mean impulse sum |a| dt of the final evaluation;
//   wall_seconds_mean   the run's wall time (last row of eval.csv), seconds.
inline constexpr char kReproductionTableHeader[] =
    "variant,algo,from,to,bound,seeds,success_mean,success_std,verified_mean,verified_std,"
    "verified_min,episodes_to_90_mean,episodes_to_90_std,never_90,samples_to_90_mean,"
    "samples_to_90_std,control_time_mean,impulse_mean,wall_seconds_mean";

struct ReproductionCommand {
  SystemConfig system;
  std::string repro_dir;
  std::string basin_model;  // empty: the cached model of the system
  std::string gnuplot = "gnuplot";
};
// Prints one line naming the files written. Throws InputError for a missing
// REPRO_DIR, one without runs, a malformed eval.csv or config.toml (naming
// the file and line), two runs of the same (variant, algo, direction, seed),
// a policy file that does not load, or a missing gnuplot.
void RunReproduction(const ReproductionCommand& command, std::ostream& out);

}  // namespace attractor
