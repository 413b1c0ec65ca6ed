#include "learner/dds_trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "actor/rollout.h"
#include "common/dds/topics.h"
#include "common/errors.h"
#include "common/proto_convert.h"

namespace attractor::learner {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

class DdsSource final : public ExperienceSource {
 public:
  DdsSource(std::shared_ptr<dds::Participant> participant, const TrainerConfig& config,
            const DdsRunOptions& options, pb::SystemSpec system, const AttractorSet& attractors,
            int obs_dim, std::ostream* progress, const std::atomic<bool>* stop)
      : config_(config),
        options_(options),
        system_(std::move(system)),
        attractors_(attractors),
        obs_dim_(obs_dim),
        progress_(progress),
        stop_(stop),
        policy_writer_(participant, pb::PAYLOAD_KIND_POLICY),
        eval_writer_(participant, pb::PAYLOAD_KIND_EVAL_REPORT),
        reader_(participant, pb::PAYLOAD_KIND_TRAJECTORY, ReaderOptionsFor(system_)) {}

  void BeginStage(int stage, const EpisodeConfig& ep, Learners l) override {
    (void)stage;
    episode_ = ToProto(ep, attractors_);
    credit_ = 0.0;
    last_arrival_ = Clock::now();
    Publish(l, /*final=*/false);
  }

  long RunEpisode(Learners l) override { return l.cem ? CemEpisode(*l.cem) : DdpgEpisode(l); }

  void Evaluated(const EvalRow& row) override {
    pb::EvalReport r;
    r.set_policy_version(row.policy_version);
    *r.mutable_episode() = episode_;
    r.set_episode_index(static_cast<uint32_t>(row.global_episode));
    r.set_rollouts(static_cast<uint32_t>(row.eval.rollouts));
    r.set_success(row.eval.success);
    r.set_verified_success(row.eval.verified_success);
    r.set_mean_return(row.eval.mean_return);
    r.set_std_return(row.eval.std_return);
    r.set_env_steps(static_cast<uint64_t>(row.env_steps));
    eval_writer_.Publish(row.global_episode, r);
    if (progress_ && row.global_episode % 10 == 0) {
      *progress_ << StatsLine() << std::flush;
      stats_printed_at_ = stats_.trajectories;
    }
  }

  // The last snapshot again, flagged final (with the run's final policy if
  // given): actors exit on it.
  void PublishFinal(const TrainResult* result) {
    if (!last_snapshot_) return;
    last_snapshot_->set_final(true);
    if (result && !result->stages.empty() && !result->curve.empty()) {
      *last_snapshot_->mutable_actor() = result->stages.back().policy;
      last_snapshot_->set_version(result->curve.back().policy_version);
    }
    policy_writer_.Publish(last_snapshot_->version(), *last_snapshot_);
  }

  std::string StatsLine() const {
    char line[320];
    std::snprintf(line, sizeof line,
                  "[dds] actors %d  trajectories %lld (used %lld, stale %lld, rejected %lld)  "
                  "updates/env step %.3f  staleness %.2f (max %d) publications, %.1f updates\n",
                  reader_.MatchedWriters(), static_cast<long long>(stats_.trajectories),
                  static_cast<long long>(stats_.used), static_cast<long long>(stats_.stale),
                  static_cast<long long>(reader_.RejectedTotal()), stats_.UpdatesPerEnvStep(),
                  stats_.mean_staleness, stats_.max_staleness, stats_.mean_staleness_updates);
    return line;
  }

  // Prints the stats line unless nothing changed since the last one.
  void FinalStatsLine() {
    if (progress_ && stats_printed_at_ != stats_.trajectories)
      *progress_ << StatsLine() << std::flush;
  }

  DdsRunStats stats() const {
    DdsRunStats s = stats_;
    s.rejected = static_cast<int64_t>(reader_.RejectedTotal());
    return s;
  }

 private:
  static dds::ReaderOptions ReaderOptionsFor(const pb::SystemSpec& system) {
    dds::ReaderOptions o;
    o.validate = [system](const dds::Envelope&, const google::protobuf::Message& body,
                          std::string* why) {
      try {
        CheckSameSystem(system, static_cast<const pb::Trajectory&>(body).system());
        return true;
      } catch (const InputError& e) {
        if (why) *why = std::string("trajectory ") + e.what();
        return false;
      }
    };
    return o;
  }

  void Publish(Learners l, bool final) {
    pb::PolicySnapshot s;
    s.set_version(l.version());
    s.set_algorithm(config_.algo);
    *s.mutable_system() = system_;
    *s.mutable_episode() = episode_;
    *s.mutable_actor() = ToProto(l.policy());
    s.set_final(final);
    if (l.cem) {
      const int actors = std::max(1, reader_.MatchedWriters());
      s.set_max_trajectories_per_version(
          static_cast<uint32_t>((config_.cem.trajectories + actors - 1) / actors));
    } else {
      s.set_max_trajectories_per_version(
          static_cast<uint32_t>(std::max(0, options_.max_trajectories_per_version)));
    }
    policy_writer_.Publish(s.version(), s);
    if (published_.empty() || published_.back() != s.version()) published_.push_back(s.version());
    last_snapshot_ = std::move(s);
    ++stats_.publications;
  }

  bool Stopped() const { return stop_ && stop_->load(); }

  // The next valid trajectory; nullopt when stopped. Throws after
  // idle_timeout seconds without any.
  std::optional<pb::Trajectory> Next() {
    while (!Stopped()) {
      stats_.max_actors = std::max(stats_.max_actors, reader_.MatchedWriters());
      if (auto r = reader_.WaitPop(std::chrono::milliseconds(100))) {
        last_arrival_ = Clock::now();
        ++stats_.trajectories;
        return r->As<pb::Trajectory>();
      }
      if (Since(last_arrival_) > options_.idle_timeout) {
        std::ostringstream msg;
        msg << "no trajectory arrived for " << options_.idle_timeout << " s ("
            << reader_.MatchedWriters() << " actors matched; are attractor-actor processes "
            << "running with the same --domain and --run-id?)";
        if (reader_.RejectedTotal() > 0) msg << "; last rejection: " << reader_.LastRejection();
        throw std::runtime_error(msg.str());
      }
    }
    return std::nullopt;
  }

  bool SameStage(const pb::Trajectory& t) const {
    return t.episode().bound() == episode_.bound() &&
           t.episode().from_attractor() == episode_.from_attractor() &&
           t.episode().to_attractor() == episode_.to_attractor();
  }

  long CemEpisode(CemLearner& cem) {
    if (published_.empty() || published_.back() != cem.version()) Publish({&cem, nullptr}, false);
    std::vector<pb::Trajectory> batch;
    while (static_cast<int>(batch.size()) < config_.cem.trajectories) {
      auto t = Next();
      if (!t) return -1;
      if (!SameStage(*t) || t->policy_version() != cem.version()) {
        ++stats_.stale;
        continue;
      }
      batch.push_back(std::move(*t));
    }
    long steps = 0;
    for (const auto& t : batch) steps += t.steps_size();
    cem.Learn(batch);
    stats_.used += static_cast<int64_t>(batch.size());
    stats_.used_env_steps += steps;
    return steps;
  }

  long DdpgEpisode(Learners l) {
    DdpgLearner& ddpg = *l.ddpg;
    for (;;) {
      auto t = Next();
      if (!t) return -1;
      if (!SameStage(*t)) {
        ++stats_.stale;
        continue;
      }
      // Publications newer than the trajectory's policy.
      const int behind =
          static_cast<int>(published_.end() - std::upper_bound(published_.begin(), published_.end(),
                                                               t->policy_version()));
      if (options_.max_staleness >= 0 && behind > options_.max_staleness) {
        ++stats_.stale;
        continue;
      }
      const std::string why = CheckTrajectory(*t, obs_dim_);
      if (!why.empty()) {
        ++stats_.stale;  // counted as unusable; the learner counts transitions it rejects
        continue;
      }
      const double n = static_cast<double>(stats_.used);
      stats_.mean_staleness = (stats_.mean_staleness * n + behind) / (n + 1);
      const double behind_updates =
          static_cast<double>(ddpg.version()) - static_cast<double>(t->policy_version());
      stats_.mean_staleness_updates =
          (stats_.mean_staleness_updates * n + behind_updates) / (n + 1);
      stats_.max_staleness = std::max(stats_.max_staleness, behind);
      ++stats_.used;
      const int64_t publications_before = stats_.publications;
      long steps = 0;
      for (const Transition& tr : ToTransitions(*t)) {
        ddpg.Observe(tr);
        ++steps;
        for (credit_ += config_.updates_per_step; credit_ >= 1.0; credit_ -= 1.0) {
          if (ddpg.Step()) ++stats_.updates;
          if (ddpg.version() >= published_.back() + options_.publish_every) Publish(l, false);
        }
      }
      // At least one publication per episode: a new version, or the same one
      // again (before min_replay), which tells rate-limited actors to go on.
      if (stats_.publications == publications_before) Publish(l, false);
      stats_.used_env_steps += steps;
      return steps;
    }
  }

  const TrainerConfig& config_;
  DdsRunOptions options_;
  pb::SystemSpec system_;
  const AttractorSet& attractors_;
  int obs_dim_;
  std::ostream* progress_;
  const std::atomic<bool>* stop_;
  dds::EnvelopeWriter policy_writer_;
  dds::EnvelopeWriter eval_writer_;
  dds::EnvelopeReader reader_;
  pb::EpisodeConfig episode_;
  std::vector<uint64_t> published_;  // versions, ascending
  double credit_ = 0.0;              // ddpg rate limiter: updates owed
  Clock::time_point last_arrival_ = Clock::now();
  DdsRunStats stats_;
  int64_t stats_printed_at_ = -1;
  std::optional<pb::PolicySnapshot> last_snapshot_;
};

}  // namespace

void Validate(const DdsRunOptions& o) {
  if (!(o.idle_timeout > 0.0) || !std::isfinite(o.idle_timeout))
    throw InputError("idle timeout must be > 0 seconds");
  if (o.publish_every < 1) throw InputError("publish-every must be >= 1 update");
  if (o.max_trajectories_per_version < 0)
    throw InputError("max trajectories per version must be >= 0");
}

DdsTrainResult TrainOverDds(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                            GroundTruthLabeler& truth, const TrainerConfig& config,
                            const DdsRunOptions& options, std::ostream* progress,
                            const std::atomic<bool>* stop) {
  Validate(options);
  Validate(config, reward_basins->attractors());
  const Domain domain =
      config.episode.domain.empty() ? system->DefaultDomain() : config.episode.domain;
  auto participant = dds::MakeParticipant(options.participant);
  DdsSource source(participant, config, options, ToProto(*system, domain),
                   reward_basins->attractors(), system->Dim() + 1, progress, stop);
  DdsTrainResult out;
  auto finish = [&](const TrainResult* result) {
    source.PublishFinal(result);
    // Reliable delivery of the final snapshot before the writer goes away.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  };
  try {
    out.train = Train(system, reward_basins, truth, config, source, progress, stop);
  } catch (...) {
    finish(nullptr);
    throw;
  }
  out.stats = source.stats();
  source.FinalStatsLine();
  finish(&out.train);
  return out;
}

std::string StatsJson(const DdsRunStats& s) {
  std::ostringstream js;
  js << "{\"trajectories\":" << s.trajectories << ",\"used\":" << s.used << ",\"stale\":" << s.stale
     << ",\"rejected\":" << s.rejected << ",\"used_env_steps\":" << s.used_env_steps
     << ",\"updates\":" << s.updates << ",\"updates_per_env_step\":" << s.UpdatesPerEnvStep()
     << ",\"publications\":" << s.publications << ",\"mean_staleness\":" << s.mean_staleness
     << ",\"max_staleness\":" << s.max_staleness
     << ",\"mean_staleness_updates\":" << s.mean_staleness_updates
     << ",\"max_actors\":" << s.max_actors << "}\n";
  return js.str();
}

}  // namespace attractor::learner
