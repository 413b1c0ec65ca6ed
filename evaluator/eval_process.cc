#include "evaluator/eval_process.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "common/atomic_file.h"
#include "common/dds/topics.h"
#include "common/errors.h"
#include "common/policy/mlp_policy.h"
#include "common/policy/network_proto.h"
#include "common/proto_convert.h"
#include "evaluator/run_report.h"

namespace attractor {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Snapshots of another system, with an unknown algorithm, a network that does
// not load or an episode this basin model cannot run are rejected (counted).
dds::ReaderOptions SnapshotChecks(const pb::SystemSpec& system, const AttractorSet& attractors) {
  dds::ReaderOptions o;
  o.validate = [system, &attractors](const dds::Envelope&, const google::protobuf::Message& body,
                                     std::string* why) {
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

}  // namespace

void Validate(const EvaluatorOptions& o) {
  if (o.run_dir.empty()) throw InputError("the evaluator needs a run directory");
  if (o.eval.rollouts < 1) throw InputError("evaluation rollouts must be >= 1");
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

EvaluatorResult RunEvaluator(SystemPtr system, RewardBasins& basins, const EvaluatorOptions& o,
                             std::ostream* progress, const std::atomic<bool>* stop) {
  Validate(o);
  const fs::path dir(o.run_dir);
  CreateRunDirectory(o.run_dir, RunWriter::kEvaluator);

  const AttractorSet& attractors = basins.classifier->attractors();
  const Domain domain = ResolveDomain(*system, o.system);
  const ObservationScaler scaler(domain);
  auto participant = dds::MakeParticipant(o.participant);
  if (progress)
    *progress << "evaluator: run '" << o.participant.run_id << "' on DDS domain "
              << o.participant.domain_id << ", " << o.eval.rollouts << " rollouts per evaluation\n";
  dds::EnvelopeReader reader(participant, pb::PAYLOAD_KIND_EPISODE_POLICY,
                             SnapshotChecks(ToProto(*system, domain), attractors));
  dds::EnvelopeWriter reports(participant, pb::PAYLOAD_KIND_EVAL_REPORT);

  EvaluatorResult out;
  RunResult& result = out.result;
  std::map<uint32_t, StageTrack> stages;
  std::deque<pb::PolicySnapshot> pending;
  const std::string csv_path = (dir / "eval.csv").string();
  WriteFileAtomically(csv_path, EvalCsvHeader());
  std::ofstream csv(csv_path, std::ios::app);
  const auto t0 = Clock::now();
  auto last_arrival = Clock::now();
  std::optional<Clock::time_point> first_eval_time;
  long first_eval_steps = 0;
  std::optional<pb::PolicySnapshot> last;  // the last evaluated snapshot
  size_t skipped_reported = 0;

  // The stage summary of row's stage, after row (evaluated with policy).
  auto track = [&](const EvalRow& row, const pb::NetworkParams& policy) {
    const uint32_t stage = static_cast<uint32_t>(row.stage);
    StageTrack& t = stages[stage];
    if (t.start_steps < 0) {
      // The stage began where the previous stage's last evaluation ended.
      t.start_steps = 0;
      if (auto prev = stages.find(stage - 1); stage > 0 && prev != stages.end())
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
  };

  // A snapshot of a newer incarnation whose episode is not after the last
  // evaluated one: the learner resumed from a checkpoint.
  auto rewind_to = [&](const pb::PolicySnapshot& s) {
    ++out.rewinds;
    std::vector<EvalRow> kept, lost;
    for (auto& row : result.curve)
      (row.global_episode <= static_cast<int>(s.global_episode()) - 1 ? kept : lost)
          .push_back(std::move(row));
    if (progress)
      *progress << "[evaluator] the learner resumed at episode " << s.global_episode()
                << " (incarnation " << s.incarnation() << "): " << lost.size()
                << " evaluations of lost episodes move to eval-rewound.csv\n";
    std::string moved;
    const fs::path rewound = dir / "eval-rewound.csv";
    if (fs::exists(rewound)) moved = ReadWholeFile(rewound.string());
    if (moved.empty()) moved = EvalCsvHeader();
    for (const auto& row : lost) moved += EvalCsvLine(row);
    WriteFileAtomically(rewound.string(), moved);
    out.rewound_rows += static_cast<int64_t>(lost.size());
    result.curve = std::move(kept);
    csv.close();
    WriteFileAtomically(csv_path, EvalCsvText(result.curve));
    csv.open(csv_path, std::ios::app);
    // Stage results from the rewind point on are recomputed as evaluations
    // come; the kept evaluations of the rewound stage still count for 90%.
    stages.erase(stages.lower_bound(s.stage()), stages.end());
    for (const auto& row : result.curve)
      if (row.stage == static_cast<int>(s.stage())) track(row, s.actor());
  };

  auto evaluate = [&](const pb::PolicySnapshot& s) {
    if (last && s.incarnation() > last->incarnation() &&
        s.global_episode() <= last->global_episode())
      rewind_to(s);
    const MlpPolicy policy(MlpFromProto(s.actor()), scaler);
    const EpisodeConfig ep = FromProto(s.episode(), attractors, domain);
    EvalRow row;
    row.stage = static_cast<int>(s.stage());
    row.bound = ep.bound;
    row.episode = static_cast<int>(s.stage_episode());
    row.global_episode = static_cast<int>(s.global_episode());
    row.env_steps = static_cast<long>(s.env_steps());
    row.policy_version = s.version();
    row.eval = Evaluate(policy, system, basins.For(ep.reward), *basins.truth, ep, o.eval,
                        o.system.integrator);
    row.evaluated = true;
    row.wall_seconds = Since(t0);
    csv << EvalCsvLine(row) << std::flush;
    result.curve.push_back(row);
    ++out.evaluated;

    track(row, s.actor());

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
    reports.Publish(s.global_episode(), r);

    if (!first_eval_time) {
      first_eval_time = Clock::now();
      first_eval_steps = row.env_steps;
    }
    const double dt = Since(*first_eval_time);
    if (progress) {
      char line[320];
      std::snprintf(line, sizeof line,
                    "[F=%g episode %d] success %.2f verified %.2f return %.1f +- %.1f  "
                    "env steps %ld (%ld/s)  %.1fs",
                    row.bound, row.episode, row.eval.success, row.eval.verified_success,
                    row.eval.mean_return, row.eval.std_return, row.env_steps,
                    dt > 0 ? static_cast<long>((row.env_steps - first_eval_steps) / dt) : 0L,
                    row.wall_seconds);
      *progress << line;
      if (out.skipped_versions.size() > skipped_reported)
        *progress << "  (behind: skipped " << out.skipped_versions.size() - skipped_reported << ")";
      *progress << '\n' << std::flush;
      skipped_reported = out.skipped_versions.size();
    }
    last = s;
    out.run.algo = s.algorithm();
    out.run.from = s.episode().from_attractor();
    out.run.to = s.episode().to_attractor();
    out.run.seed = s.seed();
    out.run.episodes = static_cast<int>(s.episodes_per_stage());
    out.run.reward = s.episode().reward();
  };

  // Writes what was evaluated: summary.json, the stage policies,
  // evaluator.json and the report.
  auto finish = [&] {
    csv.close();
    result.stages.clear();
    out.run.bounds.clear();
    for (const auto& [stage, t] : stages) {
      result.stages.push_back(t.summary);
      out.run.bounds.push_back(t.summary.bound);
    }
    result.wall_seconds = Since(t0);
    out.rejected = static_cast<int64_t>(reader.RejectedTotal());
    out.run.eval_rollouts = o.eval.rollouts;
    if (!result.curve.empty()) WriteResults(o.run_dir, out.run, result);
    WriteFileAtomically((dir / "evaluator.json").string(), EvaluatorJson(out));
    if (o.report && !result.curve.empty()) {
      ReportCommand command;
      command.system = o.system;
      command.run_dir = o.run_dir;
      command.basin_model = o.basin_model;
      command.seed = out.run.seed;
      command.gnuplot = o.gnuplot;
      command.algo = out.run.algo;
      command.from = out.run.from;
      command.to = out.run.to;
      command.reward = out.run.reward;
      std::ostringstream said;
      RunReport(command, said);
      if (progress) *progress << "[evaluator] " << said.str() << std::flush;
    }
  };

  while (!(stop && stop->load())) {
    while (auto r = reader.TryPop()) {
      pending.push_back(r->As<pb::PolicySnapshot>());
      ++out.received;
      last_arrival = Clock::now();
    }
    if (pending.empty()) {
      if (out.finished) break;
      if (Since(last_arrival) > o.idle_timeout) {
        finish();
        std::ostringstream msg;
        msg << "no policy from the learner for " << o.idle_timeout << " s ("
            << reader.MatchedWriters() << " learners matched; is attractor-learner running with "
            << "the same --dds-domain and --run-id?; " << participant->DiscoveryStatus() << ")";
        if (reader.RejectedTotal() > 0) msg << "; last rejection: " << reader.LastRejection();
        throw std::runtime_error(msg.str());
      }
      if (auto r = reader.WaitPop(std::chrono::milliseconds(100))) {
        pending.push_back(r->As<pb::PolicySnapshot>());
        ++out.received;
        last_arrival = Clock::now();
      }
      continue;
    }
    const size_t next = NextToEvaluate(pending, o.every_episode);
    for (size_t i = 0; i < next; ++i) out.skipped_versions.push_back(pending[i].version());
    const pb::PolicySnapshot s = pending[next];
    pending.erase(pending.begin(), pending.begin() + static_cast<long>(next) + 1);
    // The final snapshot repeats the last episode's policy: evaluated once.
    const bool repeat = last && s.final() && s.version() == last->version() &&
                        s.global_episode() == last->global_episode() &&
                        s.incarnation() == last->incarnation();
    // (A run stopped before its first episode has nothing to evaluate.)
    if (!repeat && !(s.final() && s.global_episode() == 0)) evaluate(s);
    if (s.final()) out.finished = true;
  }
  finish();
  return out;
}

}  // namespace attractor
