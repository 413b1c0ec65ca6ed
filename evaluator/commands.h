// The attractor-evaluator subcommands as plain functions, so that they run and
// are tested without the command-line front end (main.cc). Each validates its
// inputs and throws InputError with a one-line message on bad input.
#pragma once

#include <atomic>
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "common/basins/build.h"
#include "common/config.h"
#include "common/episode.h"
#include "evaluator/attractor_sweep.h"

namespace attractor {

// `attractors`: discovers the attractors and prints each one's name, period,
// stroboscopic points, max|x| and basin fraction (with its 95% Wilson
// interval), the undecided count and the wall time; as one JSON object when
// json is set.
//
// With sweep ("NAME=LO:HI:N", evaluator/attractor_sweep.h): the same
// discovery (samples, seed) at each of the N values of parameter NAME (the
// other parameters as given; NAME's own value replaced), the attractors
// matched across values and named by the rules of attractor_sweep.h (match
// tolerance match_tol); prints per value each attractor's name, period,
// max |value| per variable and basin fraction with its interval, and the
// branches (one JSON object when json); with figure, also a PNG (gnuplot):
// max |first variable| per branch against the parameter above, the basin
// fractions with their intervals below. One progress line per value on
// progress (if not null).
struct AttractorsCommand {
  SystemConfig system;
  int samples = 200;
  uint64_t seed = 1;
  bool json = false;
  std::string sweep;  // empty: no sweep
  double match_tol = kDefaultMatchTol;
  std::string figure;               // PNG path (a sweep only); empty: none
  std::string gnuplot = "gnuplot";  // program, looked up on PATH
};
// Throws InputError (one line) on bad options: samples, a malformed sweep, an
// unknown sweep parameter (naming the known ones), a parameter value the
// system refuses, match_tol not finite and > 0, a figure without a sweep, a
// missing gnuplot or an unwritable figure directory; std::runtime_error when
// gnuplot fails. Nothing is written under the figure's name unless it is
// complete.
void RunAttractors(const AttractorsCommand& command, std::ostream& out,
                   std::ostream* progress = nullptr);

// `label`: discovers the attractors (default discovery options), reads
// observations "x v phi" one per line from in (blank lines and lines starting
// with '#' skipped) and prints "NAME TIME" per observation (NAME the
// attractor's name or "undecided", TIME the simulated time until the
// decision); one JSON object when json is set. A malformed line is an
// InputError naming its line number.
struct LabelCommand {
  SystemConfig system;
  double horizon = 1000.0;  // LabelerOptions::horizon
  bool json = false;
};
void RunLabel(const LabelCommand& command, std::istream& in, std::ostream& out);

// `episode`: one paper episode from attractor `from` to `to` with the
// ground-truth labeler as the target-basin test and the constant action
// `action` (clipped to [-bound, bound] by the environment). Prints the CSV
// header "step,t,x,v,phi,action,reward", row 0 = the Phase-2 start
// observation (t = 0, action and reward empty), one row per control step
// (t = time since Phase 2 began), then "# s0=x,v,phi phase1=T1" and
// "# reached=0|1 steps=N return=R".
struct EpisodeCommand {
  SystemConfig system;
  std::string from = "SA";
  std::string to = "LA";
  EpisodeConfig episode;  // from/to are set from the names
  uint64_t seed = 1;
  double action = 0.0;
};
void RunEpisode(const EpisodeCommand& command, std::ostream& out);

// `basins build`: BuildBasinModel (common/basins/build.h).

// `basins check`: loads a model (refused when made for another system than
// command.system), prints its accuracy against the ground truth on samples
// fresh uniform random states and on as many near-boundary states, and the
// mean latency of a one-observation query in ns; one JSON object when json.
struct BasinsCheckCommand {
  SystemConfig system;
  std::string path;
  int samples = 2000;
  uint64_t seed = 1;
  int threads = 2;
  bool json = false;
};
void RunBasinsCheck(const BasinsCheckCommand& command, std::ostream& out);

// `basins info`: what a model file holds, without simulating: classifier,
// dimension, attractors, labels used (grid points plus refined points, or the
// adaptive model's labeled simulations), the accuracy the model estimates
// for itself (adaptive: on its held-out states; otherwise the random-state
// accuracy measured when it was built) with its 95% interval, and the
// build-time accuracy and latency figures. Any system's model (no system
// check).
struct BasinsInfoCommand {
  std::string path;
  bool json = false;
};
void RunBasinsInfo(const BasinsInfoCommand& command, std::ostream& out);

// `basins classify`: loads a model, reads observations "x v phi" from in (as
// `label` does) and prints the attractor name (or "undecided") per line.
struct BasinsClassifyCommand {
  SystemConfig system;
  std::string path;
};
void RunBasinsClassify(const BasinsClassifyCommand& command, std::istream& in, std::ostream& out);

// `export`: writes policy file path (a policy-F<b>.pb of command.system,
// loaded by LoadPolicyFor, common/run/run_dir.h) as format "onnx" or
// "c-header" (evaluator/policy_export.h) to out_path, atomically, with the
// bound given or, when not, the one in the file name. Prints one line "wrote
// FILE: FORMAT, N parameters, obs [x,v,phi], F=B, T ms". Throws InputError
// (nothing written): an unknown format, a missing or unparsable file, a
// policy of another system or observation width, no bound (neither given nor
// in the name) or one not finite and > 0, out_path existing without force,
// an unwritable out_path.
struct ExportCommand {
  SystemConfig system;
  std::string path;
  std::string format;  // onnx or c-header
  std::string out_path;
  std::optional<double> bound;  // default: PolicyFileBound(path)
  bool force = false;
};
void RunExport(const ExportCommand& command, std::ostream& out);

}  // namespace attractor
