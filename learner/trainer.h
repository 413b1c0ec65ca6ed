// The trainer: the curriculum F = 4 -> 2 -> 1 (each stage warm-started from
// the previous one), the CEM or DDPG learner, evaluation after every episode
// and the run directory. Where experience comes from is an ExperienceSource:
// RolloutWorkers in this thread (the in-process run, below) or actors over DDS
// (learner/dds_trainer.h); everything else is the same code.
//
// Per episode (the paper's tables):
//   cem : one batch of N trajectories of policy version v (plus noise), the
//         elite fit, then evaluation;
//   ddpg: one trajectory; after every control step the transition enters the
//         replay buffer and `updates_per_step` updates are applied (the paper:
//         1), the actor acting with the newest weights; then evaluation.
// At a stage change DDPG clears its replay buffer (rewards and a / F mean
// something else under another bound) and keeps its networks and optimizers.
//
// Checkpoints (learner/checkpoint.h) go to checkpoint_path, if set, every
// checkpoint_every episodes (later while they would take more than
// checkpoint_time_share of the wall time), at the end of every stage and when
// the run stops early; with resume the run continues from that file (its learners, position
// and counters; incarnation + 1). The distributed learner sets evaluate =
// false: a separate evaluator process evaluates the policies it publishes.
//
// Not thread-safe; runs on the calling thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "common/basins/basin_classifier.h"
#include "common/episode.h"
#include "common/labeler.h"
#include "common/policy/network_proto.h"
#include "common/rollout/evaluation.h"
#include "common/rollout/noise.h"
#include "common/run/run_dir.h"
#include "learner/cem.h"
#include "learner/checkpoint.h"
#include "learner/ddpg.h"

namespace attractor::learner {

// Upper limits of the run's size flags, protecting memory and time (README
// "Bad input"): --updates-per-step 1e9 made one 3-step episode take 12 s.
inline constexpr int kMaxEpisodes = 1000000;          // per bound
inline constexpr double kMaxUpdatesPerStep = 1000.0;  // ddpg

struct TrainerConfig {
  std::string algo = "ddpg";  // cem or ddpg
  std::string from = "SA";
  std::string to = "LA";
  std::vector<double> bounds = {4.0, 2.0, 1.0};  // the curriculum, non-empty
  int episodes = 100;                            // per bound
  uint64_t seed = 1;
  EpisodeConfig episode;  // bound, from and to are set per stage
  NoiseConfig noise;
  EvalConfig eval;
  // Where the in-process evaluation's episodes start (a diagnostic of the CEM
  // ablation, README): "basin" (the paper's: anywhere in the initial
  // attractor's basin) or "attractor" (its stroboscopic point at phi = 0,
  // as CemOptions::start "attractor" trains).
  std::string eval_start = "basin";
  CemOptions cem;
  DdpgLearnerOptions ddpg;
  double updates_per_step = 1.0;  // ddpg: learner updates per environment step
  IntegratorOptions integrator;
  bool evaluate = true;         // evaluate after every episode (in this process)
  std::string checkpoint_path;  // empty: no checkpoints
  int checkpoint_every = 10;    // episodes between checkpoints, >= 1
  // In (0, 1): checkpoints take at most this share of the wall time: one due
  // every checkpoint_every episodes waits until (1 / share - 1) times the
  // last one's duration has passed since it ended (a DDPG checkpoint holds
  // the replay buffer: 36 MB and ~0.2 s with 10^6 transitions). 0: every
  // checkpoint_every episodes exactly. Stage ends, the run's end and a stop
  // always write one.
  double checkpoint_time_share = 0.0;
  bool resume = false;  // continue from checkpoint_path
  std::string variant;  // a label for reproductions ("" = the paper's settings)
  // Where the training trajectories go (common/run TrajectoryLog); empty:
  // nowhere. A fresh run refuses an existing file, a resumed one appends.
  std::string trajectories_path;
  // Warm start of a fresh run (learner/checkpoint.h WarmStart): a policy
  // file for the policy / actor, a DDPG checkpoint for the critic; empty:
  // none. A resumed run ignores them (its checkpoint holds the networks).
  std::string init_policy;
  std::string init_critic;
};

// The initial state of CEM's start "attractor" (learner/cem.h): the
// attractor's first stroboscopic point, with phi = 0 for a forced system.
std::vector<double> AttractorStart(const DynamicalSystem& system, const AttractorSet& attractors,
                                   int attractor);

// Throws InputError naming the offending field (empty curriculum, bound <= 0,
// unknown algorithm or attractor, ...).
void Validate(const TrainerConfig& config, const AttractorSet& attractors);
// Reads and checks config's warm-start files against the learner it would
// train, on the observation domain (one line naming the flag and file, as
// WarmStart); a command line calls it before its run directory exists.
void CheckWarmStart(const TrainerConfig& config, const Domain& domain);

// The run's curve and stage results (common/run/run_dir.h), and how it ended.
struct TrainResult : RunResult {
  bool stopped = false;          // interrupted before the last episode
  RunPosition start;             // where the run began (a resumed run: the checkpoint's position)
  int checkpoints = 0;           // checkpoints written
  int checkpoints_deferred = 0;  // due ones not written (checkpoint_time_share)
};

// The learner of a run: exactly one of the two is set.
struct Learners {
  CemLearner* cem = nullptr;
  DdpgLearner* ddpg = nullptr;
  const Mlp& policy() const { return cem ? cem->policy() : ddpg->policy(); }
  uint64_t version() const { return cem ? cem->version() : ddpg->version(); }
};

// Where the experience of one episode comes from: the in-process rollout
// workers or, in the distributed runtime (learner/dds_trainer.h), actors over
// DDS. Train() owns the learners, the curriculum, evaluation and the result;
// a source collects one episode of the current stage and lets the learner
// learn from it. Called on Train's thread only.
class ExperienceSource {
 public:
  virtual ~ExperienceSource() = default;
  // Once, before the first stage: where the run begins (0 unless resumed).
  virtual void Start(const RunPosition& at) { (void)at; }
  // Stage `stage` (bound ep.bound) begins; the learners hold its warm start
  // (DDPG's replay buffer is already cleared).
  virtual void BeginStage(int stage, const EpisodeConfig& ep, Learners learners) = 0;
  // Collects one episode and learns from it. Returns the environment steps
  // the learner used, or -1 if it stopped first (*stop set); throws on failure.
  virtual long RunEpisode(Learners learners) = 0;
  // After each episode (and its evaluation, if the trainer evaluates).
  virtual void EpisodeDone(const EvalRow& row, Learners learners) { (void)row, (void)learners; }
};

// The log of config.trajectories_path (fresh, or appending when resuming),
// or null when it is empty. Throws InputError for a fresh run over a log.
std::unique_ptr<TrajectoryLog> OpenTrajectoryLog(const TrainerConfig& config);

// progress (may be null) gets one line per episode. When *stop (may be null)
// becomes true the run ends after the current episode (result.stopped).
TrainResult Train(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                  GroundTruthLabeler& truth, const TrainerConfig& config, ExperienceSource& source,
                  std::ostream* progress, const std::atomic<bool>* stop = nullptr);
// The in-process run: Train with RolloutWorkers in this thread as the source.
TrainResult Train(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                  GroundTruthLabeler& truth, const TrainerConfig& config, std::ostream* progress,
                  const std::atomic<bool>* stop = nullptr);

// The run-directory view of config (common/run/run_dir.h, DESIGN.md §5): what config.toml
// holds, with CEM's [cem] table when one of its settings is not the paper's
// and ddpg_preact_penalty when set.
RunConfig RunConfigOf(const TrainerConfig& config, const std::string& system_name);
// The in-process run's files: refuses (InputError) a directory that already
// holds a run, then writes config.toml, eval.csv, summary.json and the policies.
void WriteRun(const std::string& dir, const TrainerConfig& config, const std::string& system_name,
              const TrainResult& result);

}  // namespace attractor::learner
