// The evaluator process of the distributed runtime (`attractor-evaluator run`):
// subscribes to EpisodePolicy (the learner's policy at the end of every
// episode), evaluates each one (common/rollout/evaluation.h: the
// deterministic policy from EvalConfig's initial states, success and verified
// success), publishes an EvalReport per evaluation and appends it to the run
// directory's eval.csv. When it falls behind it evaluates the newest policy of
// the current stage and records the versions it skipped; the last policy of
// every stage is always evaluated (it is the stage's result). At the learner's
// final snapshot it writes summary.json, the stage policies
// (policy-F<bound>.pb), evaluator.json (skipped versions, rejections) and the
// report (report.md, learning_curve.png, switch.png; evaluator/run_report.h).
//
// A learner restarted with --resume (a higher incarnation) rewinds the run to
// its checkpoint: the evaluations of the lost episodes move from eval.csv to
// eval-rewound.csv and the curve continues from the checkpoint.
//
// Every received snapshot is appended to pending-policies.pb until it is
// evaluated (or skipped). A stopped evaluator with every_episode first waits
// (stop_grace, or 0.1 s without a policy) for the learner's final snapshot,
// which follows every episode's on the reliable topic. EvaluatorOptions::resume (`run --resume`) reopens the run directory:
// eval.csv's rows (and evaluator.json's counts) are the start, eval.csv is
// appended to, pending-policies.pb is evaluated first, and snapshots already
// evaluated (the learner's transient-local history sends them again) are
// dropped, so no episode is written twice.
//
// Thread safety: RunEvaluator runs on the calling thread; DDS threads only
// queue samples (common/dds/topics.h).
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "attractor.pb.h"
#include "common/basins/basin_classifier.h"
#include "common/basins/reward_basins.h"
#include "common/channels.h"
#include "common/config.h"
#include "common/dds/participant.h"
#include "common/labeler.h"
#include "common/rollout/evaluation.h"
#include "common/run/run_dir.h"

namespace attractor {

struct EvaluatorOptions {
  dds::ParticipantOptions participant;  // domain, run id, profile
  std::string run_dir;                  // eval.csv, summary.json, report; must not hold a run
  EvalConfig eval;
  double idle_timeout = 60.0;  // seconds without a learner snapshot: error
  bool every_episode = false;  // never skip: evaluate every episode's policy, however far behind
  bool report = true;          // figures and report.md at the end (needs gnuplot)
  std::string gnuplot = "gnuplot";
  SystemConfig system;      // the system (for the report's replayed switches)
  std::string basin_model;  // the reward basin model file (report); empty: cached
  // Continue the run of run_dir (its eval.csv) instead of starting one.
  bool resume = false;
  // Seconds a stopped evaluator waits, at most, for the learner's final
  // snapshot (it stops waiting after 0.1 s without a policy).
  double stop_grace = 5.0;
};

// Throws InputError naming the field.
void Validate(const EvaluatorOptions& options);

// The counters (evaluator.json), and what was evaluated.
struct EvaluatorResult : EvaluatorCounts {
  RunConfig run;     // what the snapshots said: algo, direction, seed, bounds
  RunResult result;  // the evaluated curve and the stage summaries
};

// Which of the pending snapshots (in arrival order) to evaluate next: of the
// live ones, the newest of the leading run of the same stage, so that
// falling behind skips within a stage but never a stage's last policy.
// Snapshots of an older incarnation are dead from the episode a later pending
// one of a newer incarnation resumed at (the learner restarted from its
// checkpoint), and so is their final; the episodes before the checkpoint stay
// live. pending must be non-empty. every_episode: the oldest live one
// instead (nothing is skipped but dead snapshots).
size_t NextToEvaluate(const std::deque<pb::PolicySnapshot>& pending, bool every_episode = false);

// --resume's checks of run_dir, before any DDS entity exists: eval.csv is
// there and reads, summary.json (if any) is not of a completed run,
// evaluator.json (if any) is of this --run-id and --eval-rollouts,
// config.toml (if any) has eval.csv's bounds and episodes. Throws InputError
// (one line, naming the file).
void CheckResumableEvaluations(const EvaluatorOptions& options);

// Runs until the learner's final snapshot has been evaluated, *stop (may be
// null) is set, or idle_timeout passes without a snapshot (std::runtime_error,
// after writing what was evaluated). progress (may be null) gets one line per
// evaluation.
// basins: the reward classifiers (each snapshot's reward setting picks one,
// common/basins/reward_basins.h) and the ground truth.
EvaluatorResult RunEvaluator(SystemPtr system, RewardBasins& basins,
                             const EvaluatorOptions& options, std::ostream* progress,
                             const std::atomic<bool>* stop = nullptr);
// The evaluator's loop over any transport and clock: what RunEvaluator runs
// over DDS (options.participant unused but for Validate); unit tests run it
// on the fakes of tests/fakes.
EvaluatorResult RunEvaluatorLoop(SystemPtr system, RewardBasins& basins,
                                 const EvaluatorOptions& options,
                                 Inbox<pb::PolicySnapshot>& snapshots,
                                 Outbox<pb::EvalReport>& reports, const Clock& clock,
                                 std::ostream* progress, const std::atomic<bool>* stop = nullptr);

}  // namespace attractor
