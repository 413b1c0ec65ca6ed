// The run directory: one module for every file a run leaves (DESIGN.md §5).
//
//   config.toml        the run's configuration (RunConfig; --resume requires the same text)
//   eval.csv           one row per evaluated episode (EvalRow)
//   summary.json       the stage results (RunResult)
//   policy-F<b>.pb     each stage's final policy (pb::NetworkParams)
//   dds.json           the distributed learner's figures (DdsRunStats)
//   evaluator.json     the evaluator process's counters (EvaluatorCounts)
//   eval-rewound.csv   evaluations of episodes a resumed learner redid
//   pending-policies.pb episode policies the evaluator received, not yet evaluated
//   checkpoint.pb      the learner's checkpoint (learner/checkpoint.h owns its format)
//   trajectories.pb    the training trajectories (--record-trajectories; TrajectoryLog)
//
// Who writes what: the in-process learner all of the run files; the
// distributed learner config.toml, checkpoint.pb and dds.json; the evaluator
// process eval.csv, summary.json, policy files, evaluator.json and the report.
// A fresh run refuses a directory where its writer's files exist
// (CreateRunDirectory), and nothing already saved is overwritten.
// Files are written atomically (common/atomic_file.h), JSON through
// nlohmann-json (non-finite numbers are null, strings escaped, doubles
// round-trip). Readers throw InputError naming the file and the line or key.
// Stateless functions; safe from any thread.
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "attractor.pb.h"
#include "common/episode.h"
#include "common/policy/mlp_policy.h"
#include "common/rollout/evaluation.h"
#include "common/rollout/noise.h"

namespace attractor {

// ---- config.toml ----------------------------------------------------------

// The one run-config type: what config.toml holds, what the learner runs and
// what the evaluator learns from the learner's snapshots.
struct RunConfig {
  std::string algo = "ddpg";  // cem or ddpg
  std::string from = "SA";
  std::string to = "LA";
  uint64_t seed = 1;
  int episodes = 100;                            // per bound
  std::vector<double> bounds = {4.0, 2.0, 1.0};  // the curriculum
  int eval_rollouts = 100;
  double updates_per_step = 1.0;
  std::string reward;   // reward setting (common/basins/reward_basins.h); "": the model's
  std::string variant;  // a label of a variant of the paper's settings; "": the paper's
  NoiseConfig noise;
  // Variant settings, written only when set, so that a paper-settings run
  // keeps the config.toml (and the --resume check) it always had.
  double ddpg_preact_penalty = 0.0;
  // Where evaluation episodes start (learner TrainerConfig::eval_start);
  // written only when not "basin".
  std::string eval_start = "basin";
  // Episode lengths, written only when not the defaults (common/episode.h).
  double t1 = EpisodeConfig{}.t1;
  double t2 = EpisodeConfig{}.t2;
  // The reward for reaching the target basin, written only when not the
  // default (common/episode.h).
  double success_reward = EpisodeConfig{}.success_reward;
  // Warm-start files (attractor-learner --init-policy, --init-critic), as
  // given; written only when set.
  std::string init_policy, init_critic;
  struct Cem {
    double elite_fraction = 0.0;
    int archive_episodes = 0;
    std::string target;
    // The ablation switches (learner/cem.h), each written only when not the
    // default shown here.
    std::string elite = "pairs";
    double rho = 0.0;
    std::string adam = "carry";
    std::string no_success = "skip";
    std::string start = "basin";
  };
  std::optional<Cem> cem;  // the [cem] table
  std::string system_name = "duffing";
  // The episode constraints (common/constraints.h): a [constraints] table,
  // written only when one is set (a run without keeps its config.toml).
  Constraints constraints;
  // Domain randomization (common/randomization.h): a [randomize] table with
  // the absolute ranges, written only when set.
  std::vector<ParamRange> randomize;

  // variant, or "paper" when empty.
  std::string VariantName() const { return variant.empty() ? "paper" : variant; }
};

// config.toml's text (exact: --resume compares it).
std::string ConfigTomlText(const RunConfig& config);
// Reads a config.toml's [run] table (algo, from, to, seed, episodes, bounds
// required; variant and reward optional), its [system] name and its
// [constraints] (syntax only; Validate(Constraints) needs the system). Throws
// InputError naming the file (and the line of a syntax error, or the missing
// or mistyped key).
RunConfig ReadRunConfig(const std::string& path);

// ---- eval.csv, summary.json, policy files ---------------------------------

struct EvalRow {
  int stage = 0;
  double bound = 0.0;
  int episode = 0;         // within the stage, from 1
  int global_episode = 0;  // across stages, from 1
  long env_steps = 0;      // training environment steps so far (not evaluation)
  uint64_t policy_version = 0;
  bool evaluated = false;  // eval holds this episode's evaluation
  EvalResult eval;
  double wall_seconds = 0.0;
};

struct StageSummary {
  double bound = 0.0;
  int episodes = 0;
  long env_steps = 0;             // in this stage
  double success = 0.0;           // final evaluation
  double verified_success = 0.0;  // final evaluation
  int episodes_to_90 = -1;        // first episode with verified success >= 0.9
  long env_steps_to_90 = -1;
  EvalResult final_eval;
  pb::NetworkParams policy;  // the policy at the end of the stage
};

// What summary.json and the policy files hold.
struct RunResult {
  std::vector<EvalRow> curve;
  std::vector<StageSummary> stages;
  double wall_seconds = 0.0;
  int64_t rejected = 0;  // malformed trajectories or transitions
  int64_t refused_updates = 0;
  // How the run ended (summary.json "status", "reason"): kCompleted,
  // kInterrupted (a signal stopped it) or kFailed, with the reason when not
  // completed.
  std::string status;
  std::string reason;
  static constexpr char kCompleted[] = "completed";
  static constexpr char kInterrupted[] = "interrupted";
  static constexpr char kFailed[] = "failed";
};

// The columns: stage, bound, episode, global_episode, env_steps,
// policy_version, success, verified_success, mean_return, std_return,
// mean_control_time, mean_impulse, wall_seconds (the first 13, in this order
// since the first version), then max_impulse, limit_violation_fraction and
// max_abs_<var> for each state-limited variable (EvalResult::limited_variables).
std::string EvalCsvHeader(const std::vector<std::string>& limited_variables = {});
// One line of an evaluated row (10 significant digits).
std::string EvalCsvLine(const EvalRow& row);
// The header (of the first evaluated row's limited variables) and a line per
// evaluated row.
std::string EvalCsvText(const std::vector<EvalRow>& rows);

// One row of eval.csv as read back.
struct CurveRow {
  int stage = 0, episode = 0, global_episode = 0;
  double bound = 0, env_steps = 0, success = 0, verified = 0, ret = 0, ret_std = 0, time = 0,
         impulse = 0, wall = 0;
  double max_impulse = 0, limit_violation_fraction = 0;  // 0 in files without the columns
  std::vector<std::pair<std::string, double>> max_abs;   // (variable, max |value|)
  uint64_t policy_version = 0;                           // exact (a whole number in the file)
  int line = 0;                                          // line number in the file (header = 1)
};
// Reads an eval.csv, columns by name: the header must hold the first 13
// columns of EvalCsvHeader() (the later ones are optional, so files of older
// runs read), each line as many finite numbers as the header has names and
// a newline (a cut last line is truncation). Throws InputError naming the
// file and line; an empty curve is refused.
std::vector<CurveRow> ReadCurve(const std::string& path);
// eval.csv read back as the evaluator wrote it, for a resumed evaluator: as
// ReadCurve (the same errors), but a header without rows is zero rows, and the
// rows must be in the order they were written (global_episode increasing,
// stage never decreasing; InputError naming the line otherwise). eval.rollouts
// is not in the file (0).
std::vector<EvalRow> ReadEvalRows(const std::string& path);

// summary.json's text.
std::string SummaryJson(const RunConfig& config, const RunResult& result);
// summary.json as read back (the dashboard, evaluator/dashboard.h).
struct SummaryStage {
  double bound = 0.0, success = 0.0, verified_success = 0.0;
  int episodes = 0;
  long env_steps = 0;
  int episodes_to_90 = -1;
  long env_steps_to_90 = -1;
  double mean_return = 0.0, mean_control_time = 0.0, mean_impulse = 0.0;  // NaN when null
};
struct RunSummary {
  std::string algo, from, to;
  uint64_t seed = 0;
  int eval_rollouts = 0;
  double wall_seconds = 0.0;
  int64_t rejected = 0, refused_updates = 0;
  std::vector<SummaryStage> stages;
  // How the run ended, when the file says (`status`, `reason`); empty otherwise.
  std::string status, reason;
};
// Reads a summary.json. Throws InputError naming the file and the missing or
// mistyped key (or that it does not parse).
RunSummary ReadSummary(const std::string& path);
// File name of a stage's final policy: "policy-F<bound>.pb" (4, 2, 0.5).
std::string PolicyFileName(double bound);
// The bound b of a policy file named policy-F<b>.pb (any directory; the
// inverse of PolicyFileName); nullopt for any other name or a b that is not
// a finite number.
std::optional<double> PolicyFileBound(const std::string& path);
// Loads a policy-F<bound>.pb (pb::NetworkParams) as a policy acting on
// domain. Throws InputError naming the file.
MlpPolicy LoadPolicy(const std::string& path, const Domain& domain);
// LoadPolicy for system, observations scaled by domain (the system's
// DefaultDomain() unless the run used other intervals). Requires domain to
// have system.ObsDim() intervals. Throws InputError, one line naming the file:
// when a config.toml next to the file names another system ("policy file P
// was trained on system X (its run's config.toml), not Y"; a system file
// there counts as its [system] name if it can be read, else as its file
// name without .toml), when that config.toml does not read, or when the
// network's input width differs from system.ObsDim(); and as LoadPolicy.
MlpPolicy LoadPolicyFor(const std::string& path, const DynamicalSystem& system,
                        const Domain& domain);
// eval.csv, summary.json and the stage policies of result into dir (a stage
// whose policy is not known, no layer sizes, gets no policy file).
void WriteResults(const std::string& dir, const RunConfig& config, const RunResult& result);

// The progress line of an episode (no newline): "[F=4 episode 12] success
// 0.95 verified 0.93 return ... env steps N (R/s)  T s"; without evaluation
// the policy version instead of the success figures.
std::string ProgressLine(const EvalRow& row, long steps_per_second);
// The success table printed at the end of a run.
std::string SuccessTable(const RunConfig& config, const RunResult& result);

// ---- robustness.csv, robustness.json ---------------------------------------

// One row of `attractor-evaluator robustness`: a stage's final policy
// replayed under one perturbation (evaluator/robustness.h).
struct RobustnessRow {
  double bound = 0.0;  // the stage's bound F
  // "nominal", "parameter" (one system parameter scaled: the plant), "obs_noise"
  // (sensor noise, sigma as a fraction of each variable's domain width),
  // "action_delay" (control steps) or "actuator_gain".
  std::string perturbation;
  std::string parameter;     // "parameter": its name; else empty
  double value = 0.0;        // the scale factor, sigma fraction, steps or gain; nominal 1
  double plant_value = 0.0;  // "parameter": the plant's value of it; else 0
  int rollouts = 0;
  double success = 0.0;                         // by the reward classifier (the model's)
  double verified_success = 0.0;                // ground truth on the plant
  double verified_lo = 0.0, verified_hi = 0.0;  // its 95% Wilson interval
  double mean_control_time = 0.0;
  double mean_impulse = 0.0;
  // What the perturbed plant changed about the switch, if anything: "plant
  // has no attractor like <target>" (verified 0), "plant's <initial> and
  // <target> are one attractor", "plant has no attractor like <initial>"
  // (verified measured, but no switch needed). Empty otherwise.
  std::string note;
};

struct RobustnessReport {
  std::string system, algo, from, to;
  int rollouts = 0;
  uint64_t seed = 0;  // base seed of the initial states
  double wall_seconds = 0.0;
  std::vector<RobustnessRow> rows;
};

// robustness.csv: bound,perturbation,parameter,value,plant_value,rollouts,
// success,verified_success,verified_ci95_lo,verified_ci95_hi,
// mean_control_time,mean_impulse,note (10 significant digits; the note
// quoted when not empty).
std::string RobustnessCsvText(const std::vector<RobustnessRow>& rows);
// robustness.json: the report's fields and "rows" (the CSV's columns by name).
std::string RobustnessJson(const RobustnessReport& report);
// Refuses (InputError "RUN_DIR already holds robustness.csv; move it away to
// measure again") when dir holds robustness.csv or robustness.json, so that
// a measurement is never replaced; call before measuring.
void CheckNoRobustness(const std::string& dir);
// Writes both files into dir (atomically; CheckNoRobustness first).
void WriteRobustness(const std::string& dir, const RobustnessReport& report);

// ---- trajectories.pb -------------------------------------------------------

// The run's trajectories as length-delimited pb::Trajectory records
// (varint size, then the message), appended as they come. Not thread-safe.
class TrajectoryLog {
 public:
  // Opens path: a fresh log refuses an existing file (InputError "already
  // holds a run"); append (a resumed run) continues it.
  TrajectoryLog(const std::string& path, bool append);
  // Appends one record; throws std::runtime_error if the write fails.
  void Write(const pb::Trajectory& trajectory);
  // Flushes to the file (after each episode).
  void Flush();
  int64_t written() const { return written_; }

 private:
  std::string path_;
  std::ofstream out_;
  int64_t written_ = 0;
};
// Throws TrajectoryLog's InputError if path exists (a fresh run checks
// before it starts).
void CheckNoTrajectoryLog(const std::string& path);
// Reads every record of a trajectories.pb. Throws InputError naming the file
// and the record that does not parse (a cut last record too).
std::vector<pb::Trajectory> ReadTrajectories(const std::string& path);

// ---- pending-policies.pb ----------------------------------------------------

// The episode policies the evaluator process received and has not evaluated
// yet, as length-delimited pb::PolicySnapshot records: appended as they
// arrive, rewritten with what is still pending (atomically), removed when
// nothing is; a resumed evaluator evaluates them first.
void AppendPendingPolicy(const std::string& path, const pb::PolicySnapshot& snapshot);
void WritePendingPolicies(const std::string& path, const std::vector<pb::PolicySnapshot>& pending);
// The records of path (none when it does not exist). A cut last record (the
// evaluator was killed while appending it) is dropped and counted in *cut.
// Throws InputError naming the file and the record for any other damage.
std::vector<pb::PolicySnapshot> ReadPendingPolicies(const std::string& path, int* cut = nullptr);

// ---- dds.json, evaluator.json ---------------------------------------------

// The distributed learner's figures, measured over the whole run.
struct DdsRunStats {
  int64_t trajectories = 0;  // received and valid (used or stale)
  int64_t used = 0;          // learned from
  int64_t stale = 0;         // other version (cem), other stage, or too old (ddpg)
  // Of them: of another stage (produced before the learner's stage changed;
  // the rest are of another version, or too many publications behind).
  int64_t stale_other_stage = 0;
  int64_t rejected = 0;  // refused by the reader (other run/system/schema, bad body)
  int64_t used_env_steps = 0;
  int64_t updates = 0;  // ddpg: applied updates
  int64_t publications = 0;
  double mean_staleness = 0.0;  // ddpg: publications behind, over used trajectories
  int max_staleness = 0;
  double mean_staleness_updates = 0.0;  // ddpg: updates behind, over used trajectories
  // ddpg: of the publications behind, those made before the trajectory
  // arrived (its round trip), over used trajectories.
  double mean_link_lag = 0.0;
  int max_actors = 0;  // most actors' trajectory writers matched at once
  // Trajectory writers of other participants (not named as actors:
  // dds::IsActorParticipantName): the most matched at once, and each one's
  // name with the trajectories received from it (valid or rejected; 0 for a
  // writer that matched and sent nothing).
  int max_foreign_writers = 0;
  std::map<std::string, int64_t> foreign_writers;
  int64_t lost = 0;  // trajectories the transport reports lost on the way
  // Received by DDS but not yet taken when written (at the end: never
  // looked at; neither used, stale nor rejected).
  int64_t queued = 0;
  // Every Trajectory writer's taken samples (one entry per writer process:
  // an actor restarted is another), valid or rejected, with the lowest and
  // highest envelope sequence number seen: an actor numbers its trajectories
  // 0, 1, ..., so last - first + 1 - received were never taken, and first
  // (> 0) were published before this learner took any (README "Chaos soak").
  // They add up to used + stale + rejected (+ the foreign writers'). At most
  // kMaxTrackedWriters (the first ones).
  struct Writer {
    std::string writer;  // participant GUID prefix
    std::string name;    // participant name
    uint32_t sender_id = 0;
    int64_t received = 0;
    uint64_t first_sequence = 0, last_sequence = 0;
  };
  std::vector<Writer> writers;
  static constexpr std::size_t kMaxTrackedWriters = 1024;
  int64_t go_on = 0;  // ddpg: same version published again (actors go on)
  // Used trajectories per actor id (the id an actor puts in its trajectories;
  // at most kMaxTrackedActors ids, later ones are counted under "other").
  std::map<uint32_t, int64_t> used_per_actor;
  int64_t used_other_actors = 0;
  // The most recent rejection, naming the peer and the reason (the reader's
  // LastRejection); empty when nothing was rejected.
  std::string last_rejection;
  // Rejected trajectories by reason (the reader's ReasonName: "body does not
  // parse", "rejected by validator", ...), the reasons that occurred; they add
  // up to rejected.
  std::map<std::string, int64_t> rejected_by_reason;
  // Written while the run goes (the learner rewrites dds.json about once a
  // second, "running": true); false in the file of the run's end.
  bool running = false;
  static constexpr std::size_t kMaxTrackedActors = 256;
  double UpdatesPerEnvStep() const {
    return used_env_steps > 0 ? static_cast<double>(updates) / used_env_steps : 0.0;
  }
};
std::string DdsJson(const DdsRunStats& stats);
// Reads a dds.json (DdsJson's keys; "running" optional). Throws InputError
// naming the file and the key.
DdsRunStats ReadDdsJson(const std::string& path);

// The evaluator process's counters.
struct EvaluatorCounts {
  int64_t received = 0;  // valid episode snapshots
  int64_t evaluated = 0;
  int64_t rejected = 0;  // refused by the reader (other run, system, schema; bad body)
  std::vector<uint64_t> skipped_versions;  // received, not evaluated
  int rewinds = 0;                         // learner restarts seen
  int64_t rewound_rows = 0;                // evaluations moved to eval-rewound.csv
  bool finished = false;                   // the learner's final snapshot arrived
  // Evaluator restarts (--resume), snapshots received again that were
  // already evaluated (dropped), and episodes never received with
  // --every-episode (gaps: the learner's history no longer held them).
  int resumes = 0;
  int64_t already_evaluated = 0;
  int64_t missed_episodes = 0;
  // The run these counts are of, as the evaluator learned it (a resumed
  // evaluator checks its learner against it); empty/0 in older files.
  std::string run_id, algo, from, to;
  uint64_t seed = 0;
  int episodes = 0;       // per stage
  int eval_rollouts = 0;  // per evaluation
  bool every_episode = false;
};
std::string EvaluatorJson(const EvaluatorCounts& counts);
// Reads an evaluator.json (the keys after "finished" optional: older files).
// Throws InputError naming the file and the key.
EvaluatorCounts ReadEvaluatorJson(const std::string& path);

// ---- the directory ----------------------------------------------------------

// Who writes into a run directory; each owns its files (above).
enum class RunWriter { kInProcessLearner, kLearner, kEvaluator };
// The files whose presence means that writer's run is already there.
std::vector<std::string> OwnedFiles(RunWriter writer);
// Throws InputError if dir holds one of writer's files ("already holds a run
// (FILE); choose another --run-dir").
void CheckNoRun(const std::string& dir, RunWriter writer);
// Throws InputError "run directory 'DIR' is not writable: cannot write to
// directory 'D': reason" unless a file can be created in dir or, when dir does
// not exist yet, in its nearest existing parent (D; checked by creating and
// removing one; nothing else is created). For before any work starts.
void CheckRunDirectoryWritable(const std::string& dir);
// CheckNoRun, then creates dir (and parents) and checks that it is writable.
void CreateRunDirectory(const std::string& dir, RunWriter writer);
// --resume of the distributed learner: dir must hold config.toml and
// checkpoint.pb, config.toml must be config_toml exactly, and dir writable.
// Throws InputError.
void CheckResumable(const std::string& dir, const std::string& config_toml);
// dir / name.
std::string RunFile(const std::string& dir, const std::string& name);

}  // namespace attractor
