#include "evaluator/eval_process.h"

#include <algorithm>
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
#include "common/format.h"
#include "common/policy/mlp_policy.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
#include "evaluator/run_report.h"

namespace attractor {
namespace fs = std::filesystem;
namespace {

// Policies evaluated in one batch with --every-episode, and their
// environments in all (EvaluationOf).
constexpr int kEvalBatchPolicies = 4;
constexpr int kEvalBatchEnvs = 4096;

// What identifies a snapshot's evaluation: its learner incarnation, episode,
// version and the weights and episode settings themselves.
std::string SnapshotKey(const pb::PolicySnapshot& s) {
  return std::to_string(s.incarnation()) + ":" + std::to_string(s.global_episode()) + ":" +
         std::to_string(s.version()) + ":" + s.episode().SerializeAsString() +
         s.actor().SerializeAsString();
}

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

constexpr int kIncarnationShift = 40;  // of published versions (learner/dds_trainer.cc)

std::string Quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// eval.csv's bounds have 10 significant digits.
bool SameBound(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(a)); }

// What a resumed evaluator starts from (CheckResumableEvaluations' reading).
struct ResumeState {
  std::vector<EvalRow> rows;                // eval.csv
  std::optional<EvaluatorCounts> counts;    // evaluator.json
  std::optional<RunConfig> config;          // config.toml (the learner's, same host)
  std::vector<pb::PolicySnapshot> pending;  // pending-policies.pb
  int cut_pending = 0;                      // its cut last record
};

ResumeState ReadResumeState(const EvaluatorOptions& o) {
  const fs::path dir(o.run_dir);
  ResumeState st;
  const auto fail = [&](const std::string& what) { return InputError("--resume: " + what); };
  if (!fs::exists(dir / "eval.csv"))
    throw fail("run directory " + Quoted(dir) + " has no eval.csv (nothing to resume)");
  try {
    if (fs::exists(dir / "summary.json") &&
        ReadSummary((dir / "summary.json").string()).status == RunResult::kCompleted)
      throw fail("run directory " + Quoted(dir) +
                 " holds a completed run (summary.json status completed); nothing to resume");
    st.rows = ReadEvalRows((dir / "eval.csv").string());
    if (fs::exists(dir / "evaluator.json"))
      st.counts = ReadEvaluatorJson((dir / "evaluator.json").string());
    if (fs::exists(dir / "config.toml")) st.config = ReadRunConfig((dir / "config.toml").string());
    st.pending = ReadPendingPolicies((dir / "pending-policies.pb").string(), &st.cut_pending);
  } catch (const InputError& e) {
    const std::string what = e.what();
    if (what.rfind("--resume", 0) == 0) throw;
    throw fail(what);
  }
  if (const auto& c = st.counts) {
    if (!c->run_id.empty() && c->run_id != o.participant.run_id)
      throw fail(Quoted(dir / "eval.csv") + " is of run '" + c->run_id +
                 "' (evaluator.json), not --run-id '" + o.participant.run_id + "'");
    if (c->eval_rollouts > 0 && c->eval_rollouts != o.eval.rollouts)
      throw fail(
          Quoted(dir / "eval.csv") + " was evaluated with " + std::to_string(c->eval_rollouts) +
          " rollouts (evaluator.json), not --eval-rollouts " + std::to_string(o.eval.rollouts));
    if (st.config && !c->algo.empty() && c->algo != st.config->algo)
      throw fail(Quoted(dir / "evaluator.json") + " is of algo " + c->algo + ", config.toml of " +
                 st.config->algo);
  }
  if (const auto& c = st.config)
    for (const EvalRow& r : st.rows) {
      const size_t stage = static_cast<size_t>(r.stage);
      if (stage >= c->bounds.size() || !SameBound(c->bounds[stage], r.bound) ||
          r.episode > c->episodes)
        throw fail(Quoted(dir / "eval.csv") + " global episode " +
                   std::to_string(r.global_episode) + " (stage " + std::to_string(r.stage) +
                   ", bound " + ShortestNumber(r.bound) + ", episode " + std::to_string(r.episode) +
                   ") is not of config.toml's run (" + std::to_string(c->bounds.size()) +
                   " bounds, " + std::to_string(c->episodes) + " episodes each)");
    }
  return st;
}

// One evaluator run: the DDS endpoints, the evaluated curve, the stage results
// and the files of the run directory (which must exist).
class Evaluator {
 public:
  // Reads snapshots from snapshots, publishes reports, starts eval.csv.
  // resume (options.resume): the run so far, from the run directory.
  Evaluator(SystemPtr system, RewardBasins& basins, const EvaluatorOptions& o,
            Inbox<pb::PolicySnapshot>& snapshots, Outbox<pb::EvalReport>& reports,
            const Clock& clock, std::ostream* progress, ResumeState* resume);

  // Evaluates snapshots until the final one, *stop or the idle timeout; then Finish().
  EvaluatorResult Run(const std::atomic<bool>* stop);

 private:
  double Since(double t0) const { return clock_.Now() - t0; }
  // Continues the run of resume: curve, stages, counts, the last evaluation.
  void Restore(ResumeState& resume);
  // Queues one arrived snapshot (persist: to pending-policies.pb), unless it
  // was evaluated already or is pending already.
  void Queue(pb::PolicySnapshot s, bool persist = true);
  // A snapshot this evaluator has evaluated (or an older learner's, dead).
  bool AlreadyEvaluated(const pb::PolicySnapshot& s) const;
  // Throws InputError if s is not of the run the evaluator's files are of.
  void CheckSameRun(const pb::PolicySnapshot& s) const;
  // Stopped: waits up to stop_grace for the learner's final snapshot.
  void AwaitFinal();
  // pending-policies.pb rewritten with what is pending, when it grew.
  void CompactPending(bool always = false);
  // pending-policies.pb cannot be written (why): removed, no longer written.
  void StopPersisting(const std::string& why);
  // evaluator.json while the run goes.
  void WriteCounts();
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
  // The evaluation of s under ep. With every_episode, the pending snapshots
  // right after s with the same episode settings (up to kEvalBatchPolicies,
  // kEvalBatchEnvs environments in all) are evaluated in the same batch
  // (EvaluateAll: each result is the one-by-one result, bit for bit); their
  // results wait in prefetched_ for their turn.
  EvalResult EvaluationOf(const pb::PolicySnapshot& s, const EpisodeConfig& ep);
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
  std::map<std::string, EvalResult> prefetched_;  // by SnapshotKey
  const std::string csv_path_;
  const std::string pending_path_;
  size_t pending_records_ = 0;   // in pending-policies.pb
  bool persist_pending_ = true;  // false once it could not be written
  std::ofstream csv_;
  double t0_;  // clock_ times
  double last_arrival_;
  std::optional<double> first_eval_time_;
  long first_eval_steps_ = 0;
  std::optional<pb::PolicySnapshot> last_;  // the last evaluated snapshot
  size_t skipped_reported_ = 0;
  int64_t prior_rejected_ = 0;               // by the evaluator before a resume
  std::optional<double> last_counts_write_;  // clock_ time
};

Evaluator::Evaluator(SystemPtr system, RewardBasins& basins, const EvaluatorOptions& o,
                     Inbox<pb::PolicySnapshot>& snapshots, Outbox<pb::EvalReport>& reports,
                     const Clock& clock, std::ostream* progress, ResumeState* resume)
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
      csv_path_((dir_ / "eval.csv").string()),
      pending_path_((dir_ / "pending-policies.pb").string()) {
  t0_ = clock_.Now();
  last_arrival_ = clock_.Now();
  out_.run_id = o.participant.run_id;
  out_.eval_rollouts = o.eval.rollouts;
  out_.every_episode = o.every_episode;
  if (resume) {
    Restore(*resume);
  } else {
    WriteFileAtomically(csv_path_, EvalCsvHeader());
  }
  csv_.open(csv_path_, std::ios::app);
}

void Evaluator::Restore(ResumeState& st) {
  if (st.counts) {
    // Everything counted before, but what this process knows itself: whether
    // the final arrived, and the run and settings it was started with.
    EvaluatorCounts& c = out_;
    const EvaluatorCounts now = c;
    c = *st.counts;
    c.finished = now.finished;
    c.run_id = now.run_id;
    c.eval_rollouts = now.eval_rollouts;
    c.every_episode = now.every_episode;
  }
  // Every evaluation is a row of eval.csv or eval-rewound.csv (evaluator.json
  // may be one evaluation behind: a kill between the two writes).
  out_.evaluated = static_cast<int64_t>(st.rows.size()) + out_.rewound_rows;
  if (st.config && out_.algo.empty()) {
    out_.algo = st.config->algo, out_.from = st.config->from, out_.to = st.config->to;
    out_.seed = st.config->seed;
    out_.episodes = st.config->episodes;
  }
  prior_rejected_ = out_.rejected;
  ++out_.resumes;
  out_.run.algo = out_.algo, out_.run.from = out_.from, out_.run.to = out_.to;
  out_.run.seed = out_.seed;
  out_.run.episodes = out_.episodes;
  if (st.config) out_.run.reward = st.config->reward;
  // Each finished stage's policy from its file; the current stage's comes
  // with its next evaluation (or the learner's history sending the last one again).
  std::map<int, pb::NetworkParams> policies;
  for (const EvalRow& row : st.rows) {
    if (policies.count(row.stage) || row.episode < out_.episodes) continue;
    pb::NetworkParams p;
    const fs::path file = dir_ / PolicyFileName(row.bound);
    if (fs::exists(file) && p.ParseFromString(ReadWholeFile(file.string())))
      policies[row.stage] = std::move(p);
  }
  for (EvalRow& row : st.rows) {
    row.eval.rollouts = o_.eval.rollouts;
    out_.result.curve.push_back(row);
    Track(row, policies.count(row.stage) ? policies[row.stage] : pb::NetworkParams{});
  }
  if (!st.rows.empty()) {
    const EvalRow& r = st.rows.back();
    pb::PolicySnapshot last;  // what Evaluate() compares the next snapshots with
    last.set_version(r.policy_version);
    last.set_incarnation(static_cast<uint32_t>(r.policy_version >> kIncarnationShift));
    last.set_stage(static_cast<uint32_t>(r.stage));
    last.set_stage_episode(static_cast<uint32_t>(r.episode));
    last.set_global_episode(static_cast<uint32_t>(r.global_episode));
    last_ = last;
    t0_ = clock_.Now() - r.wall_seconds;  // wall_seconds go on from the last row
  }
  if (progress_)
    *progress_ << "[evaluator] resumed " << dir_.string() << ": " << st.rows.size()
               << " evaluations in eval.csv"
               << (st.rows.empty() ? std::string()
                                   : " (last: global episode " +
                                         std::to_string(st.rows.back().global_episode) + ")")
               << ", " << st.pending.size() << " policies received before and not evaluated"
               << (st.cut_pending ? " (a cut last one dropped)" : "") << "\n";
  // The pending ones, minus a stopped learner's final: a resumed learner goes on.
  for (auto& s : st.pending)
    if (!s.final() || s.end_status() == pb::RUN_STATUS_COMPLETED) Queue(std::move(s), false);
  pending_records_ = pending_.size();
  CompactPending(/*always=*/true);
  // (evaluator.json may be behind the policies received since its last write.)
  out_.received = std::max<int64_t>(
      out_.received,
      out_.evaluated + static_cast<int64_t>(out_.skipped_versions.size() + pending_.size()));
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
    CompactPending();
  }
  // (Without --every-episode a policy still on the way may be skipped anyway.)
  if (!out_.finished && o_.every_episode) AwaitFinal();
  while (auto r = reader_.TryPop()) Queue(std::move(*r));
  Finish();
  return std::move(out_);
}

void Evaluator::AwaitFinal() {
  const double t0 = clock_.Now();
  const auto has_final = [this] {
    return std::any_of(pending_.begin(), pending_.end(),
                       [](const pb::PolicySnapshot& s) { return s.final(); });
  };
  // Until the final, no learner, 0.1 s without a policy (the learner's last
  // episodes were sent before it stopped: only what is on the way) or
  // stop_grace. Short: deploy/train's SIGTERM after the learner's exit may be
  // a third signal, which ends the evaluator at once (common/cli/run_main.h).
  double last = clock_.Now();
  while (!has_final() && reader_.Peers() > 0 && Since(t0) < o_.stop_grace && Since(last) < 0.1) {
    while (auto r = reader_.TryPop()) {
      Queue(std::move(*r));
      last = clock_.Now();
    }
    if (has_final()) break;
    if (auto r = reader_.WaitPop(0.02)) {
      Queue(std::move(*r));
      last = clock_.Now();
    }
  }
  while (auto r = reader_.TryPop()) Queue(std::move(*r));
}

bool Evaluator::AlreadyEvaluated(const pb::PolicySnapshot& s) const {
  if (!last_) return false;
  if (s.incarnation() != last_->incarnation()) return s.incarnation() < last_->incarnation();
  // (The final snapshot repeats the last episode's: EvaluateNext.)
  return !s.final() && s.global_episode() <= last_->global_episode();
}

void Evaluator::CheckSameRun(const pb::PolicySnapshot& s) const {
  if (out_.algo.empty()) return;  // nothing known yet
  const auto differs = [&](const std::string& what, const std::string& ours,
                           const std::string& theirs) {
    throw InputError("the learner's run (" + what + " " + theirs + ") is not the one in " +
                     csv_path_ + " (" + what + " " + ours + ")");
  };
  if (s.algorithm() != out_.algo) differs("algo", out_.algo, s.algorithm());
  if (s.episode().from_attractor() != out_.from || s.episode().to_attractor() != out_.to)
    differs("direction", out_.from + "->" + out_.to,
            s.episode().from_attractor() + "->" + s.episode().to_attractor());
  if (s.seed() != out_.seed) differs("seed", std::to_string(out_.seed), std::to_string(s.seed()));
  if (out_.episodes > 0 && static_cast<int>(s.episodes_per_stage()) != out_.episodes)
    differs("episodes", std::to_string(out_.episodes), std::to_string(s.episodes_per_stage()));
  if (auto t = stages_.find(s.stage());
      t != stages_.end() && !SameBound(t->second.summary.bound, s.episode().bound()))
    differs("bound of stage " + std::to_string(s.stage()), ShortestNumber(t->second.summary.bound),
            ShortestNumber(s.episode().bound()));
}

void Evaluator::Queue(pb::PolicySnapshot s, bool persist) {
  if (o_.resume) CheckSameRun(s);
  // Sent again (a resumed evaluator joins the learner's transient-local
  // history): already evaluated, or pending already.
  const bool pending_already =
      std::any_of(pending_.begin(), pending_.end(), [&](const pb::PolicySnapshot& p) {
        return p.incarnation() == s.incarnation() && p.global_episode() == s.global_episode() &&
               p.final() == s.final();
      });
  if (AlreadyEvaluated(s) || pending_already) {
    ++out_.already_evaluated;
    // The current stage's policy after a resume: the last evaluated episode's.
    if (last_ && s.incarnation() == last_->incarnation() &&
        s.global_episode() == last_->global_episode())
      if (auto t = stages_.find(s.stage());
          t != stages_.end() && t->second.summary.policy.layer_sizes_size() == 0)
        t->second.summary.policy = s.actor();
    last_arrival_ = clock_.Now();
    return;
  }
  if (persist && persist_pending_) {
    try {
      AppendPendingPolicy(pending_path_, s);
      ++pending_records_;
    } catch (const std::exception& e) {
      StopPersisting(e.what());
    }
  }
  pending_.push_back(std::move(s));
  if (persist) ++out_.received;  // (the restored ones were counted before)
  last_arrival_ = clock_.Now();
}

void Evaluator::CompactPending(bool always) {
  if (!persist_pending_) return;
  if (!always && pending_records_ <= 2 * pending_.size() + 32 && !pending_.empty()) return;
  if (!always && pending_records_ == 0) return;
  try {
    WritePendingPolicies(pending_path_, {pending_.begin(), pending_.end()});
    pending_records_ = pending_.size();
  } catch (const std::exception& e) {
    StopPersisting(e.what());
  }
}

void Evaluator::StopPersisting(const std::string& why) {
  // Best effort: a full disk must not stop the evaluations (nor take the
  // space summary.json needs).
  persist_pending_ = false;
  std::error_code ec;
  fs::remove(pending_path_, ec);
  if (progress_)
    *progress_ << "[evaluator] " << why
               << "; received policies are no longer saved for a --resume (pending-policies.pb "
                  "removed)\n";
}

void Evaluator::WriteCounts() {
  out_.rejected = prior_rejected_ + static_cast<int64_t>(reader_.Rejected());
  WriteFileAtomically((dir_ / "evaluator.json").string(), EvaluatorJson(out_));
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
  bool rewound = false;
  if (last_ && s.incarnation() > last_->incarnation() &&
      s.global_episode() <= last_->global_episode()) {
    RewindTo(s);
    rewound = true;
  } else if (last_ && s.incarnation() <= last_->incarnation() &&
             s.global_episode() <= last_->global_episode()) {
    return;  // evaluated already: never twice (Queue drops these)
  }
  // Every episode, yet some never came (the learner's history no longer had them).
  if (o_.every_episode && last_ && !rewound && s.global_episode() > last_->global_episode() + 1) {
    const uint32_t missed = s.global_episode() - last_->global_episode() - 1;
    out_.missed_episodes += missed;
    if (progress_)
      *progress_ << "[evaluator] " << missed << " episodes after global episode "
                 << last_->global_episode()
                 << " were never received (the learner no longer had them); eval.csv has a gap\n";
  }
  const EpisodeConfig ep = FromProto(s.episode(), attractors_, domain_);
  EvalRow row;
  row.stage = static_cast<int>(s.stage());
  row.bound = ep.bound;
  row.episode = static_cast<int>(s.stage_episode());
  row.global_episode = static_cast<int>(s.global_episode());
  row.env_steps = static_cast<long>(s.env_steps());
  row.policy_version = s.version();
  row.eval = EvaluationOf(s, ep);
  row.evaluated = true;
  row.wall_seconds = Since(t0_);
  // The header names the state-limited variables of the episode: written
  // again before the first row.
  if (out_.result.curve.empty() && !row.eval.limited_variables.empty()) {
    csv_.close();
    WriteFileAtomically(csv_path_, EvalCsvHeader(row.eval.limited_variables));
    csv_.open(csv_path_, std::ios::app);
  }
  // A stage's last episode: its policy file first, so that a resumed
  // evaluator finds it for every finished stage of eval.csv.
  if (s.episodes_per_stage() > 0 && s.stage_episode() == s.episodes_per_stage())
    WriteFileAtomically((dir_ / PolicyFileName(row.bound)).string(), s.actor().SerializeAsString());
  csv_ << EvalCsvLine(row) << std::flush;
  out_.result.curve.push_back(row);
  ++out_.evaluated;

  Track(row, s.actor());
  Publish(s, row);
  PrintProgress(row);
  Remember(s);
  // evaluator.json (the run a resume checks against): at the first
  // evaluation, at stage ends and at most every 5 s (each write is an fsync).
  if (out_.evaluated == 1 || s.stage_episode() == s.episodes_per_stage() || !last_counts_write_ ||
      Since(*last_counts_write_) >= 5.0) {
    WriteCounts();
    last_counts_write_ = clock_.Now();
  }
}

EvalResult Evaluator::EvaluationOf(const pb::PolicySnapshot& s, const EpisodeConfig& ep) {
  if (auto it = prefetched_.find(SnapshotKey(s)); it != prefetched_.end()) {
    EvalResult r = std::move(it->second);
    prefetched_.erase(it);
    return r;
  }
  prefetched_.clear();  // out of turn (a rewind, a skip): what waits is stale
  std::vector<const pb::PolicySnapshot*> batch = {&s};
  const int most = std::min(kEvalBatchPolicies, std::max(1, kEvalBatchEnvs / o_.eval.rollouts));
  const std::string episode = s.episode().SerializeAsString();
  if (o_.every_episode)
    for (const pb::PolicySnapshot& q : pending_) {
      if (static_cast<int>(batch.size()) >= most || q.final() ||
          q.incarnation() != s.incarnation() || q.episode().SerializeAsString() != episode)
        break;
      batch.push_back(&q);
    }
  std::vector<MlpPolicy> policies;
  policies.reserve(batch.size());
  for (const pb::PolicySnapshot* b : batch)
    policies.emplace_back(MlpFromProto(b->actor()), scaler_);
  std::vector<const Policy*> acting;
  for (const MlpPolicy& p : policies) acting.push_back(&p);
  std::vector<EvalResult> results = EvaluateAll(acting, system_, basins_.For(ep.reward),
                                                *basins_.truth, ep, o_.eval, o_.system.integrator);
  for (size_t i = 1; i < batch.size(); ++i)
    prefetched_[SnapshotKey(*batch[i])] = std::move(results[i]);
  return std::move(results.front());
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
  out_.algo = out_.run.algo, out_.from = out_.run.from, out_.to = out_.run.to;
  out_.seed = out_.run.seed;
  out_.episodes = out_.run.episodes;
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
  out_.run.eval_rollouts = o_.eval.rollouts;
  // Removed when nothing is pending; else left as it is (a resumed evaluator
  // drops the records it evaluated): no large write while stopping.
  if (pending_.empty()) CompactPending(/*always=*/true);
  if (!result.curve.empty()) WriteResults(o_.run_dir, out_.run, result);
  WriteCounts();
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
  // Dead: a later pending snapshot of a newer incarnation resumed at or
  // before this episode (or this is an older incarnation's final).
  std::vector<size_t> live;                    // indices, in reverse
  std::map<uint32_t, uint32_t> first_episode;  // incarnation -> least episode, of those after i
  for (size_t i = pending.size(); i-- > 0;) {
    const auto& s = pending[i];
    bool dead = false;
    for (auto it = first_episode.upper_bound(s.incarnation()); it != first_episode.end(); ++it)
      dead = dead || s.final() || s.global_episode() >= it->second;
    if (!dead) live.push_back(i);
    auto [it, fresh] = first_episode.emplace(s.incarnation(), s.global_episode());
    if (!fresh) it->second = std::min(it->second, s.global_episode());
  }
  std::reverse(live.begin(), live.end());  // (never empty: the last one is live)
  if (every_episode) return live.front();
  // The newest of the leading run of one stage: never past a stage's last policy.
  size_t k = 0;
  while (k + 1 < live.size() && pending[live[k + 1]].stage() == pending[live[0]].stage() &&
         !pending[live[k]].final())
    ++k;
  return live[k];
}

EvaluatorResult RunEvaluatorLoop(SystemPtr system, RewardBasins& basins, const EvaluatorOptions& o,
                                 Inbox<pb::PolicySnapshot>& snapshots,
                                 Outbox<pb::EvalReport>& reports, const Clock& clock,
                                 std::ostream* progress, const std::atomic<bool>* stop) {
  Validate(o);
  std::optional<ResumeState> resume;
  if (o.resume)
    resume = ReadResumeState(o);
  else
    CreateRunDirectory(o.run_dir, RunWriter::kEvaluator);
  Evaluator evaluator(std::move(system), basins, o, snapshots, reports, clock, progress,
                      resume ? &*resume : nullptr);
  return evaluator.Run(stop);
}

void CheckResumableEvaluations(const EvaluatorOptions& o) { ReadResumeState(o); }

EvaluatorResult RunEvaluator(SystemPtr system, RewardBasins& basins, const EvaluatorOptions& o,
                             std::ostream* progress, const std::atomic<bool>* stop) {
  Validate(o);
  // Refused before any DDS entity.
  if (o.resume)
    CheckResumableEvaluations(o);
  else
    CreateRunDirectory(o.run_dir, RunWriter::kEvaluator);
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
