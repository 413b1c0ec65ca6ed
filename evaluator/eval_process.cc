#include "evaluator/eval_process.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "common/atomic_file.h"
#include "common/dds/channels.h"
#include "common/errors.h"
#include "common/policy/mlp_policy.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
#include "evaluator/run_report.h"

namespace attractor {
namespace fs = std::filesystem;
namespace {

// Snapshots of another system, with an unknown algorithm, a network that does
// not load or an episode this basin model cannot run (or whose constraints
// this system refuses) are rejected (counted).
dds::ReaderOptions SnapshotChecks(SystemPtr dynamics, const pb::SystemSpec& system,
                                  const AttractorSet& attractors) {
  dds::ReaderOptions o;
  o.validate = [dynamics, system, &attractors](
                   const dds::Envelope&, const google::protobuf::Message& body, std::string* why) {
    const auto& s = static_cast<const pb::PolicySnapshot&>(body);
    try {
      CheckSameSystem(system, s.system());
      if (s.algorithm() != "cem" && s.algorithm() != "ddpg")
        throw InputError("unknown algorithm '" + s.algorithm() + "'");
      const double bound = s.episode().bound();
      if (!(bound > 0.0) || !std::isfinite(bound)) throw InputError("bad bound");
      if (attractors.Find(s.episode().from_attractor()) < 0 ||
          attractors.Find(s.episode().to_attractor()) < 0)
        throw InputError("unknown attractor");
      Validate(ConstraintsFromProto(s.episode()), *dynamics);
      MlpFromProto(s.actor());
      return true;
    } catch (const std::exception& e) {
      if (why) *why = std::string("policy snapshot: ") + e.what();
      return false;
    }
  };
  return o;
}

// Per stage: the last evaluation and the first to reach 90% verified.
struct StageTrack {
  StageSummary summary;
  long start_steps = -1;  // env steps when the stage began
};

// One evaluator run: the DDS endpoints, the evaluated curve, the stage results
// and the files of the run directory (which must exist).
class Evaluator {
 public:
  // Reads snapshots from snapshots, publishes reports, starts eval.csv.
  Evaluator(SystemPtr system, RewardBasins& basins, const EvaluatorOptions& o,
            Inbox<pb::PolicySnapshot>& snapshots, Outbox<pb::EvalReport>& reports,
            const Clock& clock, std::ostream* progress);

  // Evaluates snapshots until the final one, *stop or the idle timeout; then Finish().
  EvaluatorResult Run(const std::atomic<bool>* stop);

 private:
  double Since(double t0) const { return clock_.Now() - t0; }
  // Queues one arrived snapshot.
  void Queue(pb::PolicySnapshot s);
  // Throws the idle-timeout error, after writing what was evaluated.
  [[noreturn]] void FailIdle();
  // Evaluates the next pending snapshot (NextToEvaluate) and records the ones skipped.
  void EvaluateNext();
  // The stage summary of row's stage, after row (evaluated with policy).
  void Track(const EvalRow& row, const pb::NetworkParams& policy);
  // Rewinds to the resumed learner's s: lost episodes' evaluations go to eval-rewound.csv.
  void RewindTo(const pb::PolicySnapshot& s);
  // Evaluates s: eval.csv, the curve, the stage, the EvalReport and the progress line.
  void Evaluate(const pb::PolicySnapshot& s);
  // Publishes the EvalReport of s, evaluated as row.
  void Publish(const pb::PolicySnapshot& s, const EvalRow& row);
  // The progress line of row.
  void PrintProgress(const EvalRow& row);
  // Records s as the last evaluated snapshot and what it says about the run.
  void Remember(const pb::PolicySnapshot& s);
  // Writes what was evaluated: summary.json, stage policies, evaluator.json, report.
  void Finish();
  void EndAs(const pb::PolicySnapshot& final);
  // Writes the report of the run directory (figures, report.md).
  void WriteReport();

  const EvaluatorOptions& o_;
  SystemPtr system_;
  RewardBasins& basins_;
  std::ostream* progress_;
  const fs::path dir_;
  const AttractorSet& attractors_;
  const Domain domain_;
  const ObservationScaler scaler_;
  Inbox<pb::PolicySnapshot>& reader_;
  Outbox<pb::EvalReport>& reports_;
  const Clock& clock_;

  EvaluatorResult out_;
  std::map<uint32_t, StageTrack> stages_;
  std::deque<pb::PolicySnapshot> pending_;
  const std::string csv_path_;
  std::ofstream csv_;
  double t0_;  // clock_ times
  double last_arrival_;
  std::optional<double> first_eval_time_;
  long first_eval_steps_ = 0;
  std::optional<pb::PolicySnapshot> last_;  // the last evaluated snapshot
  size_t skipped_reported_ = 0;
};

Evaluator::Evaluator(SystemPtr system, RewardBasins& basins, const EvaluatorOptions& o,
                     Inbox<pb::PolicySnapshot>& snapshots, Outbox<pb::EvalReport>& reports,
                     const Clock& clock, std::ostream* progress)
    : o_(o),
      system_(std::move(system)),
      basins_(basins),
      progress_(progress),
      dir_(o.run_dir),
      attractors_(basins.classifier->attractors()),
      domain_(ResolveDomain(*system_, o.system)),
      scaler_(domain_),
      reader_(snapshots),
      reports_(reports),
      clock_(clock),
      csv_path_((dir_ / "eval.csv").string()) {
  WriteFileAtomically(csv_path_, EvalCsvHeader());
  csv_.open(csv_path_, std::ios::app);
  t0_ = clock_.Now();
  last_arrival_ = clock_.Now();
}

EvaluatorResult Evaluator::Run(const std::atomic<bool>* stop) {
  while (!(stop && stop->load())) {
    while (auto r = reader_.TryPop()) Queue(std::move(*r));
    if (pending_.empty()) {
      if (out_.finished) break;
      if (Since(last_arrival_) > o_.idle_timeout) FailIdle();
      if (auto r = reader_.WaitPop(0.1)) Queue(std::move(*r));
      continue;
    }
    EvaluateNext();
  }
  Finish();
  return std::move(out_);
}

void Evaluator::Queue(pb::PolicySnapshot s) {
  pending_.push_back(std::move(s));
  ++out_.received;
  last_arrival_ = clock_.Now();
}

void Evaluator::FailIdle() {
  std::ostringstream msg;
  msg << "no policy from the learner for " << o_.idle_timeout << " s (" << reader_.Peers()
      << " learners matched; is attractor-learner running with "
      << "the same --dds-domain and --run-id?; " << reader_.Status() << ")";
  if (reader_.Rejected() > 0) msg << "; last rejection: " << reader_.LastRejection();
  out_.result.status = RunResult::kFailed;
  out_.result.reason = "the evaluator heard no learner: " + msg.str();
  Finish();
  throw std::runtime_error(msg.str());
}

void Evaluator::EvaluateNext() {
  const size_t next = NextToEvaluate(pending_, o_.every_episode);
  const pb::PolicySnapshot s = pending_[next];
  // Skipped: passed over, unless it is the chosen policy itself (the final
  // snapshot repeats the last episode's).
  for (size_t i = 0; i < next; ++i)
    if (pending_[i].version() != s.version() || pending_[i].incarnation() != s.incarnation())
      out_.skipped_versions.push_back(pending_[i].version());
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<long>(next) + 1);
  // The final snapshot repeats the last episode's policy: evaluated once.
  const bool repeat = last_ && s.final() && s.version() == last_->version() &&
                      s.global_episode() == last_->global_episode() &&
                      s.incarnation() == last_->incarnation();
  // (A run stopped before its first episode has nothing to evaluate.)
  if (!repeat && !(s.final() && s.global_episode() == 0)) Evaluate(s);
  if (s.final()) {
    out_.finished = true;
    EndAs(s);
  }
}

// The run's status as the learner's final snapshot says it (a learner that
// does not say: completed).
void Evaluator::EndAs(const pb::PolicySnapshot& final) {
  RunResult& r = out_.result;
  r.reason = final.end_reason();
  switch (final.end_status()) {
    case pb::RUN_STATUS_INTERRUPTED:
      r.status = RunResult::kInterrupted;
      if (r.reason.empty()) r.reason = "the learner was interrupted";
      break;
    case pb::RUN_STATUS_FAILED:
      r.status = RunResult::kFailed;
      r.reason = "the learner failed: " + (r.reason.empty() ? "no reason given" : r.reason);
      break;
    default:
      r.status = RunResult::kCompleted;
      r.reason.clear();
  }
}

void Evaluator::Track(const EvalRow& row, const pb::NetworkParams& policy) {
  const uint32_t stage = static_cast<uint32_t>(row.stage);
  StageTrack& t = stages_[stage];
  if (t.start_steps < 0) {
    // The stage began where the previous stage's last evaluation ended.
    t.start_steps = 0;
    if (auto prev = stages_.find(stage - 1); stage > 0 && prev != stages_.end())
      t.start_steps = prev->second.summary.env_steps + std::max(0L, prev->second.start_steps);
  }
  StageSummary& sum = t.summary;
  sum.bound = row.bound;
  sum.episodes = row.episode;
  sum.env_steps = row.env_steps - t.start_steps;
  sum.success = row.eval.success;
  sum.verified_success = row.eval.verified_success;
  sum.final_eval = row.eval;
  sum.policy = policy;
  if (sum.episodes_to_90 < 0 && row.eval.verified_success >= 0.9) {
    sum.episodes_to_90 = row.episode;
    sum.env_steps_to_90 = sum.env_steps;
  }
}

void Evaluator::RewindTo(const pb::PolicySnapshot& s) {
  RunResult& result = out_.result;
  ++out_.rewinds;
  std::vector<EvalRow> kept, lost;
  for (auto& row : result.curve)
    (row.global_episode <= static_cast<int>(s.global_episode()) - 1 ? kept : lost)
        .push_back(std::move(row));
  if (progress_)
    *progress_ << "[evaluator] the learner resumed at episode " << s.global_episode()
               << " (incarnation " << s.incarnation() << "): " << lost.size()
               << " evaluations of lost episodes move to eval-rewound.csv\n";
  std::string moved;
  const fs::path rewound = dir_ / "eval-rewound.csv";
  if (fs::exists(rewound)) moved = ReadWholeFile(rewound.string());
  if (moved.empty())
    moved = EvalCsvHeader(lost.empty() ? std::vector<std::string>{}
                                       : lost.front().eval.limited_variables);
  for (const auto& row : lost) moved += EvalCsvLine(row);
  WriteFileAtomically(rewound.string(), moved);
  out_.rewound_rows += static_cast<int64_t>(lost.size());
  result.curve = std::move(kept);
  csv_.close();
  WriteFileAtomically(csv_path_, EvalCsvText(result.curve));
  csv_.open(csv_path_, std::ios::app);
  // Stage results from the rewind point on are recomputed as evaluations
  // come; the kept evaluations of the rewound stage still count for 90%.
  stages_.erase(stages_.lower_bound(s.stage()), stages_.end());
  for (const auto& row : result.curve)
    if (row.stage == static_cast<int>(s.stage())) Track(row, s.actor());
}

void Evaluator::Evaluate(const pb::PolicySnapshot& s) {
  // A snapshot of a newer incarnation whose episode is not after the last
  // evaluated one: the learner resumed from a checkpoint.
  if (last_ && s.incarnation() > last_->incarnation() &&
      s.global_episode() <= last_->global_episode())
    RewindTo(s);
  const MlpPolicy policy(MlpFromProto(s.actor()), scaler_);
  const EpisodeConfig ep = FromProto(s.episode(), attractors_, domain_);
  EvalRow row;
  row.stage = static_cast<int>(s.stage());
  row.bound = ep.bound;
  row.episode = static_cast<int>(s.stage_episode());
  row.global_episode = static_cast<int>(s.global_episode());
  row.env_steps = static_cast<long>(s.env_steps());
  row.policy_version = s.version();
  row.eval = attractor::Evaluate(policy, system_, basins_.For(ep.reward), *basins_.truth, ep,
                                 o_.eval, o_.system.integrator);
  row.evaluated = true;
  row.wall_seconds = Since(t0_);
  // The header names the state-limited variables of the episode: written
  // again before the first row.
  if (out_.result.curve.empty() && !row.eval.limited_variables.empty()) {
    csv_.close();
    WriteFileAtomically(csv_path_, EvalCsvHeader(row.eval.limited_variables));
    csv_.open(csv_path_, std::ios::app);
  }
  csv_ << EvalCsvLine(row) << std::flush;
  out_.result.curve.push_back(row);
  ++out_.evaluated;

  Track(row, s.actor());
  Publish(s, row);
  PrintProgress(row);
  Remember(s);
}

void Evaluator::Publish(const pb::PolicySnapshot& s, const EvalRow& row) {
  pb::EvalReport r;
  r.set_policy_version(s.version());
  *r.mutable_episode() = s.episode();
  r.set_episode_index(s.global_episode());
  r.set_rollouts(static_cast<uint32_t>(row.eval.rollouts));
  r.set_success(row.eval.success);
  r.set_verified_success(row.eval.verified_success);
  r.set_mean_return(row.eval.mean_return);
  r.set_std_return(row.eval.std_return);
  r.set_env_steps(s.env_steps());
  reports_.Publish(s.global_episode(), r);
}

void Evaluator::PrintProgress(const EvalRow& row) {
  if (!first_eval_time_) {
    first_eval_time_ = clock_.Now();
    first_eval_steps_ = row.env_steps;
  }
  if (!progress_) return;
  const double dt = Since(*first_eval_time_);
  *progress_ << ProgressLine(
      row, dt > 0 ? static_cast<long>((row.env_steps - first_eval_steps_) / dt) : 0L);
  if (out_.skipped_versions.size() > skipped_reported_)
    *progress_ << "  (behind: skipped " << out_.skipped_versions.size() - skipped_reported_ << ")";
  *progress_ << '\n' << std::flush;
  skipped_reported_ = out_.skipped_versions.size();
}

void Evaluator::Remember(const pb::PolicySnapshot& s) {
  last_ = s;
  out_.run.algo = s.algorithm();
  out_.run.from = s.episode().from_attractor();
  out_.run.to = s.episode().to_attractor();
  out_.run.seed = s.seed();
  out_.run.episodes = static_cast<int>(s.episodes_per_stage());
  out_.run.reward = s.episode().reward();
}

void Evaluator::Finish() {
  RunResult& result = out_.result;
  if (result.status.empty()) {  // neither the learner's end nor an idle timeout: stopped here
    result.status = RunResult::kInterrupted;
    result.reason = "the evaluator was stopped before the learner's final policy";
  }
  csv_.close();
  result.stages.clear();
  out_.run.bounds.clear();
  for (const auto& [stage, t] : stages_) {
    result.stages.push_back(t.summary);
    out_.run.bounds.push_back(t.summary.bound);
  }
  result.wall_seconds = Since(t0_);
  out_.rejected = static_cast<int64_t>(reader_.Rejected());
  out_.run.eval_rollouts = o_.eval.rollouts;
  if (!result.curve.empty()) WriteResults(o_.run_dir, out_.run, result);
  WriteFileAtomically((dir_ / "evaluator.json").string(), EvaluatorJson(out_));
  if (o_.report && !result.curve.empty()) WriteReport();
}

void Evaluator::WriteReport() {
  ReportCommand command;
  command.system = o_.system;
  command.run_dir = o_.run_dir;
  command.basin_model = o_.basin_model;
  command.seed = out_.run.seed;
  command.gnuplot = o_.gnuplot;
  command.algo = out_.run.algo;
  command.from = out_.run.from;
  command.to = out_.run.to;
  command.reward = out_.run.reward;
  std::ostringstream said;
  RunReport(command, said);
  if (progress_) *progress_ << "[evaluator] " << said.str() << std::flush;
}

}  // namespace

void Validate(const EvaluatorOptions& o) {
  if (o.run_dir.empty()) throw InputError("the evaluator needs a run directory");
  Validate(o.eval);
  if (!(o.idle_timeout > 0.0) || !std::isfinite(o.idle_timeout))
    throw InputError("idle timeout must be > 0 seconds");
  if (o.participant.run_id.empty()) throw InputError("the evaluator needs a --run-id");
}

size_t NextToEvaluate(const std::deque<pb::PolicySnapshot>& pending, bool every_episode) {
  uint32_t newest_incarnation = 0;
  for (const auto& s : pending) newest_incarnation = std::max(newest_incarnation, s.incarnation());
  size_t first = 0;  // the first snapshot of the newest incarnation
  while (pending[first].incarnation() < newest_incarnation) ++first;
  if (every_episode) return first;
  size_t i = first;
  while (i + 1 < pending.size() && pending[i + 1].stage() == pending[first].stage() &&
         !pending[i].final())
    ++i;
  return i;
}

EvaluatorResult RunEvaluatorLoop(SystemPtr system, RewardBasins& basins, const EvaluatorOptions& o,
                                 Inbox<pb::PolicySnapshot>& snapshots,
                                 Outbox<pb::EvalReport>& reports, const Clock& clock,
                                 std::ostream* progress, const std::atomic<bool>* stop) {
  Validate(o);
  CreateRunDirectory(o.run_dir, RunWriter::kEvaluator);
  Evaluator evaluator(std::move(system), basins, o, snapshots, reports, clock, progress);
  return evaluator.Run(stop);
}

EvaluatorResult RunEvaluator(SystemPtr system, RewardBasins& basins, const EvaluatorOptions& o,
                             std::ostream* progress, const std::atomic<bool>* stop) {
  Validate(o);
  CreateRunDirectory(o.run_dir, RunWriter::kEvaluator);  // refused before any DDS entity
  auto participant = dds::MakeParticipant(o.participant);
  if (progress)
    *progress << "evaluator: run '" << o.participant.run_id << "' on DDS domain "
              << o.participant.domain_id << ", " << o.eval.rollouts << " rollouts per evaluation\n";
  const Domain domain = ResolveDomain(*system, o.system);
  dds::DdsInbox<pb::PolicySnapshot> snapshots(
      participant, pb::PAYLOAD_KIND_EPISODE_POLICY,
      SnapshotChecks(system, ToProto(*system, domain), basins.classifier->attractors()));
  dds::DdsOutbox<pb::EvalReport> reports(participant, pb::PAYLOAD_KIND_EVAL_REPORT);
  const SteadyClock clock;
  return RunEvaluatorLoop(std::move(system), basins, o, snapshots, reports, clock, progress, stop);
}

}  // namespace attractor
