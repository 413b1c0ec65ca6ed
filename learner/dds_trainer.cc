#include "learner/dds_trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <optional>
#include <ostream>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "common/atomic_file.h"
#include "common/dds/channels.h"
#include "common/dds/participant.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/rollout/rollout.h"

namespace attractor::learner {
namespace {

// The experience of a run from actors over channels (DDS in production).
class ChannelSource final : public ExperienceSource {
 public:
  ChannelSource(const LearnerChannels& channels, const TrainerConfig& config,
                const DdsRunOptions& options, pb::SystemSpec system, const AttractorSet& attractors,
                std::ostream* progress, const std::atomic<bool>* stop, TrajectoryLog* log)
      : log_(log),
        config_(config),
        options_(options),
        system_(std::move(system)),
        attractors_(attractors),
        progress_(progress),
        stop_(stop),
        policy_writer_(channels.policies),
        episode_writer_(channels.episode_policies),
        eval_writer_(channels.reports),
        reader_(channels.trajectories),
        policy_probe_(channels.other_learners),
        clock_(channels.clock),
        instance_(std::random_device{}() * (uint64_t{1} << 32) + std::random_device{}()),
        last_arrival_(clock_.Now()) {}

  void Start(const RunPosition& at) override {
    at_ = at;
    if (progress_ && at.incarnation > 0)
      *progress_ << "[dds] incarnation " << at.incarnation << ": published versions start at "
                 << Wire(0) << "\n";
    WaitForActors();
  }

  // The end of a no-actors error: what to check, and the reader's state.
  std::string NoActorsHint() const {
    return "are attractor-actor processes running with the same --dds-domain and --run-id?; " +
           reader_.Status();
  }

  // options_.min_actors actors matched (polled every 50 ms), or throws after
  // idle_timeout seconds; returns at once when stopped.
  void WaitForActors() {
    const int want = options_.min_actors;
    const double since = clock_.Now();
    CountWriters();
    if (actors_now_ >= want) return;
    if (progress_) *progress_ << "[dds] waiting for " << want << " actors (--min-actors)\n";
    for (; actors_now_ < want && !Stopped(); CountWriters()) {
      if (Since(since) > options_.idle_timeout) {
        std::ostringstream msg;
        msg << "only " << actors_now_ << " of " << want << " actors (--min-actors) joined in "
            << options_.idle_timeout << " s; " << NoActorsHint();
        throw std::runtime_error(msg.str());
      }
      clock_.SleepFor(0.05);
    }
    if (progress_)
      *progress_ << "[dds] " << actors_now_ << " actors joined after " << Since(since) << " s\n";
    last_arrival_ = clock_.Now();
  }

  void BeginStage(int stage, const EpisodeConfig& ep, Learners l) override {
    at_.stage = static_cast<uint32_t>(stage);
    at_.episode = 0;
    episode_ = ToProto(ep, attractors_);
    credit_ = 0.0;
    last_arrival_ = clock_.Now();
    Publish(l, /*final=*/false);
  }

  long RunEpisode(Learners l) override { return l.cem ? CemEpisode(*l.cem) : DdpgEpisode(l); }

  // The episode's policy to the evaluator (EpisodePolicy, kept for it), and
  // its evaluation if this process evaluated.
  void EpisodeDone(const EvalRow& row, Learners l) override {
    at_.episode = static_cast<uint32_t>(row.episode);
    at_.env_steps = static_cast<uint64_t>(row.env_steps);
    global_episode_ = row.global_episode;
    pb::PolicySnapshot s = Snapshot(l, /*final=*/false);
    episode_writer_.Publish(s.version(), s);
    last_episode_snapshot_ = std::move(s);
    if (log_) log_->Flush();
    if (row.evaluated) {
      pb::EvalReport r;
      r.set_policy_version(Wire(row.policy_version));
      *r.mutable_episode() = episode_;
      r.set_episode_index(static_cast<uint32_t>(row.global_episode));
      r.set_rollouts(static_cast<uint32_t>(row.eval.rollouts));
      r.set_success(row.eval.success);
      r.set_verified_success(row.eval.verified_success);
      r.set_mean_return(row.eval.mean_return);
      r.set_std_return(row.eval.std_return);
      r.set_env_steps(static_cast<uint64_t>(row.env_steps));
      eval_writer_.Publish(row.global_episode, r);
    }
    if (progress_ && row.global_episode % 10 == 0) {
      *progress_ << StatsLine() << std::flush;
      stats_printed_at_ = stats_.trajectories;
    }
    WriteLiveStats();
  }

  // dds.json while the run goes ("running": true), at most once per
  // stats_interval seconds, for the dashboard (evaluator/dashboard.h).
  // dds.json of the run's end (before the final snapshot: a run whose files
  // cannot be written ends failed). Throws when it cannot be written.
  void WriteFinalStats() const {
    if (!options_.stats_path.empty()) WriteFileAtomically(options_.stats_path, DdsJson(stats()));
  }

  void WriteLiveStats() {
    if (options_.stats_path.empty()) return;
    if (last_stats_write_ && Since(*last_stats_write_) < options_.stats_interval) return;
    last_stats_write_ = clock_.Now();
    DdsRunStats s = stats();
    s.running = true;
    WriteFileAtomically(options_.stats_path, DdsJson(s));
  }

  // The last snapshot again, flagged final (with the run's final policy if
  // given) and how the run ended: actors exit on it, the evaluator writes
  // that status.
  void PublishFinal(const TrainResult* result, pb::RunStatus status, const std::string& reason) {
    if (!last_snapshot_) return;
    last_snapshot_->set_final(true);
    last_snapshot_->set_end_status(status);
    last_snapshot_->set_end_reason(reason);
    if (result && !result->stages.empty() && !result->curve.empty()) {
      *last_snapshot_->mutable_actor() = result->stages.back().policy;
      last_snapshot_->set_version(Wire(result->curve.back().policy_version));
    }
    policy_writer_.Publish(last_snapshot_->version(), *last_snapshot_);
    // The evaluator's end of run: the last episode's snapshot, flagged final.
    pb::PolicySnapshot end = last_episode_snapshot_ ? *last_episode_snapshot_ : *last_snapshot_;
    end.set_final(true);
    end.set_end_status(status);
    end.set_end_reason(reason);
    episode_writer_.Publish(end.version(), end);
  }

  std::string StatsLine() const {
    char line[320];
    std::snprintf(line, sizeof line,
                  "[dds] actors %d  trajectories %lld (used %lld, stale %lld, rejected %lld)  "
                  "updates/env step %.3f  staleness %.2f (max %d) publications, %.1f updates\n",
                  actors_now_, static_cast<long long>(stats_.trajectories),
                  static_cast<long long>(stats_.used), static_cast<long long>(stats_.stale),
                  static_cast<long long>(reader_.Rejected()), stats_.UpdatesPerEnvStep(),
                  stats_.mean_staleness, stats_.max_staleness, stats_.mean_staleness_updates);
    return line;
  }

  // Prints the stats line unless nothing changed since the last one.
  void FinalStatsLine() {
    if (progress_ && stats_printed_at_ != stats_.trajectories)
      *progress_ << StatsLine() << std::flush;
  }

  // The trajectory writers matched now: actors (dds::IsActorParticipantName)
  // and the others, foreign writers, whose names stats() reports apart.
  void CountWriters() {
    int actors = 0, foreign = 0;
    for (const auto& [name, n] : reader_.PeersByName()) {
      if (dds::IsActorParticipantName(name)) {
        actors += n;
      } else {
        foreign += n;
        stats_.foreign_writers.try_emplace(name, 0);
      }
    }
    actors_now_ = actors;
    stats_.max_actors = std::max(stats_.max_actors, actors);
    stats_.max_foreign_writers = std::max(stats_.max_foreign_writers, foreign);
  }

  DdsRunStats stats() const {
    DdsRunStats s = stats_;
    for (const auto& [name, n] : reader_.ReceivedByPeer())
      if (!dds::IsActorParticipantName(name)) s.foreign_writers[name] = static_cast<int64_t>(n);
    s.lost = static_cast<int64_t>(reader_.Lost());
    s.queued = static_cast<int64_t>(reader_.Queued());
    for (const WriterSequences& w : reader_.SequencesByWriter()) {
      if (s.writers.size() >= DdsRunStats::kMaxTrackedWriters) break;
      s.writers.push_back({w.writer, w.name, w.sender_id, static_cast<int64_t>(w.received),
                           w.first_sequence, w.last_sequence});
    }
    s.rejected = static_cast<int64_t>(reader_.Rejected());
    if (s.rejected > 0) s.last_rejection = reader_.LastRejection();
    for (const auto& [reason, n] : reader_.RejectedByReason())
      s.rejected_by_reason[reason] = static_cast<int64_t>(n);
    return s;
  }

  // Trajectories of another system, with sizes, values or actions that
  // cannot be learned from, or with rewards their own episode does not pay
  // (by the learner's reward classifier: the hook runs on the thread that
  // pops, the learner's), are rejected (and counted) by the reader.
  static dds::ReaderOptions ReaderOptionsFor(
      const pb::SystemSpec& system, int obs_dim, std::shared_ptr<BasinClassifier> reward,
      std::shared_ptr<const NominalSystem> nominal = nullptr) {
    dds::ReaderOptions o;
    o.validate = [system, obs_dim, reward, nominal](const dds::Envelope&,
                                                    const google::protobuf::Message& body,
                                                    std::string* why) {
      const auto& t = static_cast<const pb::Trajectory&>(body);
      try {
        CheckSameSystem(system, t.system());
      } catch (const InputError& e) {
        if (why) *why = std::string("trajectory ") + e.what();
        return false;
      }
      std::string bad = CheckTrajectory(t, obs_dim);
      if (bad.empty())
        bad = CheckRewards(t, *reward, reward->attractors().Find(t.episode().to_attractor()),
                           nominal.get());
      if (!bad.empty() && why) *why = "trajectory: " + bad;
      return bad.empty();
    };
    return o;
  }

 private:
  double Since(double t0) const { return clock_.Now() - t0; }

  // Published versions: the incarnation (learner restarts) in the high bits,
  // so that they keep increasing across --resume.
  static constexpr int kIncarnationShift = 40;
  uint64_t Wire(uint64_t version) const {
    return (static_cast<uint64_t>(at_.incarnation) << kIncarnationShift) | version;
  }
  // The learner's version of a trajectory's policy, or nullopt if it is from
  // another incarnation.
  std::optional<uint64_t> Internal(uint64_t wire) const {
    if ((wire >> kIncarnationShift) != at_.incarnation) return std::nullopt;
    return wire & ((uint64_t{1} << kIncarnationShift) - 1);
  }

  pb::PolicySnapshot Snapshot(Learners l, bool final) const {
    pb::PolicySnapshot s;
    s.set_version(Wire(l.version()));
    s.set_algorithm(config_.algo);
    *s.mutable_system() = system_;
    *s.mutable_episode() = episode_;
    *s.mutable_actor() = ToProto(l.policy());
    *s.mutable_noise() = ToProto(config_.noise);
    s.set_final(final);
    s.set_stage(at_.stage);
    s.set_stage_episode(at_.episode);
    s.set_global_episode(static_cast<uint32_t>(global_episode_));
    s.set_env_steps(at_.env_steps);
    s.set_stages(static_cast<uint32_t>(config_.bounds.size()));
    s.set_episodes_per_stage(static_cast<uint32_t>(config_.episodes));
    s.set_incarnation(at_.incarnation);
    s.set_seed(config_.seed);
    s.set_learner_instance(instance_);
    return s;
  }

  void Publish(Learners l, bool final) {
    pb::PolicySnapshot s = Snapshot(l, final);
    if (l.cem) {
      CountWriters();  // the actors matched now, as the quota is sent
      const int actors = std::max(1, actors_now_);
      s.set_max_trajectories_per_version(
          static_cast<uint32_t>((config_.cem.trajectories + actors - 1) / actors));
    } else {
      CountWriters();
      DdpgBudget(&s);
    }
    policy_writer_.Publish(s.version(), s);
    if (published_.empty() || published_.back() != l.version()) {
      published_.push_back(l.version());
      published_at_.push_back(clock_.Now());
    }
    last_snapshot_ = std::move(s);
    ++stats_.publications;
  }

  // The DDPG production budget of the next snapshot: the actors paused
  // under it and how many trajectories each other actor publishes. A
  // feedback on the trajectories queued at publication sets the budget in
  // trajectories per publication: none queued (the learner is about to wait)
  // adds one, more than it consumes between two publications (at least 2;
  // publish_every / updates_per_step environment steps in trajectories of
  // the mean length used so far) takes one away. It starts at one per actor
  // and is spread over as few actors as it takes, each publishing at least
  // max_trajectories_per_version: of the actors used in the last 10 s, the
  // least recently used ones; the others are paused, so the producers
  // rotate and a new actor (never used, not known yet) always produces.
  // Pausing keeps the extra actors from producing what would only go stale;
  // more than one trajectory each serves a learner that eats short episodes
  // faster than one round trip per publication delivers them.
  void DdpgBudget(pb::PolicySnapshot* s) {
    const int per_actor = options_.max_trajectories_per_version;
    s->set_max_trajectories_per_version(static_cast<uint32_t>(std::max(0, per_actor)));
    if (per_actor <= 0) return;
    const int actors = std::max(1, actors_now_);
    if (budget_ == 0) budget_ = actors * per_actor;
    const int64_t queued = reader_.Queued();
    int64_t target = 2;
    if (stats_.used > 0 && config_.updates_per_step > 0.0) {
      const double mean_steps =
          static_cast<double>(stats_.used_env_steps) / static_cast<double>(stats_.used);
      target = std::max<int64_t>(
          target, static_cast<int64_t>(std::ceil(options_.publish_every / config_.updates_per_step /
                                                 std::max(1.0, mean_steps))));
    }
    if (queued == 0)
      ++budget_;
    else if (queued > target)
      --budget_;
    budget_ = std::clamp(budget_, 1, actors * kMaxPerActor);
    const int producers = std::min(actors, (budget_ + per_actor - 1) / per_actor);
    s->set_max_trajectories_per_version(
        static_cast<uint32_t>(std::max(per_actor, (budget_ + producers - 1) / producers)));
    // Recently used actors, the most recent first: all but `producers` wait.
    std::vector<std::pair<double, uint32_t>> recent;
    for (const auto& [id, t] : last_used_)
      if (Since(t) < kRecentSeconds) recent.emplace_back(t, id);
    std::sort(recent.begin(), recent.end(), std::greater<>());
    for (int k = 0; k + producers < static_cast<int>(recent.size()); ++k)
      s->add_paused_actors(recent[k].second);
  }
  static constexpr int kMaxPerActor = 16;
  static constexpr double kRecentSeconds = 10.0;

  bool Stopped() const { return stop_ && stop_->load(); }

  // The next valid trajectory; nullopt when stopped. Throws after
  // idle_timeout seconds without any. With go_on (ddpg), a learner that finds
  // nothing queued publishes its version again: rate-limited actors waiting
  // for a newer version take that as "go on".
  std::optional<pb::Trajectory> Next(const Learners* go_on = nullptr) {
    bool asked = false;
    while (!Stopped()) {
      CheckOtherLearners();
      CountWriters();
      if (auto t = reader_.WaitPop(asked || !go_on ? 0.1 : 0.005)) {
        last_arrival_ = clock_.Now();
        ++stats_.trajectories;
        return t;
      }
      if (Since(last_arrival_) > options_.idle_timeout) {
        std::ostringstream msg;
        msg << "no trajectory arrived for " << options_.idle_timeout << " s (" << reader_.Peers()
            << " actors matched; " << NoActorsHint() << ")";
        if (reader_.Rejected() > 0) msg << "; last rejection: " << reader_.LastRejection();
        throw std::runtime_error(msg.str());
      }
      if (go_on && !asked) {
        Publish(*go_on, false);
        ++stats_.go_on;
        asked = true;
      }
    }
    return std::nullopt;
  }

  bool SameStage(const pb::Trajectory& t) const {
    // Every field the rewards depend on, too (CheckRewards checks them
    // against the trajectory's own episode).
    const pb::EpisodeConfig& e = t.episode();
    if (e.dt() != episode_.dt() || e.t1() != episode_.t1() || e.t2() != episode_.t2() ||
        e.success_reward() != episode_.success_reward() ||
        e.has_limit_penalty() != episode_.has_limit_penalty() ||
        e.limit_penalty() != episode_.limit_penalty())
      return false;
    return t.episode().bound() == episode_.bound() &&
           t.episode().from_attractor() == episode_.from_attractor() &&
           t.episode().to_attractor() == episode_.to_attractor() &&
           t.episode().reward() == episode_.reward() && SameConstraints(t.episode(), episode_) &&
           SameRandomization(t.episode(), episode_);
  }

  long CemEpisode(CemLearner& cem) {
    if (published_.empty() || published_.back() != cem.version()) Publish({&cem, nullptr}, false);
    std::vector<pb::Trajectory> batch;
    while (static_cast<int>(batch.size()) < config_.cem.trajectories) {
      auto t = Next();
      if (!t) return -1;
      const auto version = Internal(t->policy_version());
      const bool same_stage = SameStage(*t);
      if (!same_stage || version != cem.version()) {
        ++stats_.stale;
        stats_.stale_other_stage += !same_stage;
        continue;
      }
      t->set_policy_version(*version);
      batch.push_back(std::move(*t));
    }
    long steps = 0;
    for (const auto& t : batch) steps += t.steps_size();
    cem.Learn(batch);
    for (const auto& t : batch) Used(t);
    stats_.used += static_cast<int64_t>(batch.size());
    stats_.used_env_steps += steps;
    return steps;
  }

  long DdpgEpisode(Learners l) {
    DdpgLearner& ddpg = *l.ddpg;
    for (;;) {
      auto t = Next(&l);
      if (!t) return -1;
      const auto version = Internal(t->policy_version());
      const bool same_stage = SameStage(*t);
      if (!same_stage || !version) {
        ++stats_.stale;
        stats_.stale_other_stage += !same_stage;
        continue;
      }
      // Publications newer than the trajectory's policy; of them, those made
      // before it arrived here, and the fewest of those among its actor's
      // last trajectories: the lag its round trip gives even a trajectory
      // made at once. Only publications beyond that lag make it stale, so a
      // distant actor is not refused for its link's delay.
      const int behind = static_cast<int>(
          published_.end() - std::upper_bound(published_.begin(), published_.end(), *version));
      const double arrived = clock_.Now() - reader_.LastQueuedSeconds();
      const int while_queued =
          static_cast<int>(published_at_.end() -
                           std::upper_bound(published_at_.begin(), published_at_.end(), arrived));
      const int link_lag = std::max(0, behind - while_queued);
      const int lag_floor = LinkLagFloor(t->actor_id(), link_lag);
      if (options_.max_staleness >= 0 && behind - lag_floor > options_.max_staleness) {
        ++stats_.stale;
        continue;
      }
      const double n = static_cast<double>(stats_.used);
      stats_.mean_staleness = (stats_.mean_staleness * n + behind) / (n + 1);
      stats_.mean_link_lag = (stats_.mean_link_lag * n + link_lag) / (n + 1);
      const double behind_updates =
          static_cast<double>(ddpg.version()) - static_cast<double>(*version);
      stats_.mean_staleness_updates =
          (stats_.mean_staleness_updates * n + behind_updates) / (n + 1);
      stats_.max_staleness = std::max(stats_.max_staleness, behind);
      Used(*t);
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
      // Production follows consumption: an episode that published nothing
      // and left nothing queued lets the actors go on (the same version
      // again; before min_replay the version does not change).
      if (stats_.publications == publications_before && reader_.Queued() == 0) {
        Publish(l, false);
        ++stats_.go_on;
      }
      stats_.used_env_steps += steps;
      return steps;
    }
  }

  // Policies of this run from another learner process (the probe also gets
  // our own, skipped by instance).
  void CheckOtherLearners() {
    while (auto r = policy_probe_.TryPop()) {
      const pb::PolicySnapshot& s = *r;
      if (s.learner_instance() == instance_) continue;
      const std::string run = "'" + options_.participant.run_id + "'";
      if (s.incarnation() > at_.incarnation)
        throw SupersededError("a resumed learner (incarnation " + std::to_string(s.incarnation()) +
                              ") publishes run " + run + ": this one (incarnation " +
                              std::to_string(at_.incarnation) +
                              ") stops without a checkpoint or a final snapshot");
      if (s.incarnation() == at_.incarnation)
        throw std::runtime_error("another learner of incarnation " +
                                 std::to_string(s.incarnation()) + " publishes run " + run +
                                 ": one run has one learner (stop the other; --resume one)");
      if (others_warned_.insert(s.learner_instance()).second && progress_)
        *progress_ << "[dds] an older learner (incarnation " << s.incarnation()
                   << ") still publishes run " << run << "; it stops when it sees this one\n";
    }
  }

  // Adds link_lag to the actor's window of its last kLagWindow trajectories
  // and returns the window's least. Actors beyond the first
  // kMaxTrackedActors ids get no allowance (0).
  int LinkLagFloor(uint32_t actor, int link_lag) {
    auto it = link_lags_.find(actor);
    if (it == link_lags_.end()) {
      if (link_lags_.size() >= DdsRunStats::kMaxTrackedActors) return 0;
      it = link_lags_.emplace(actor, std::deque<int>{}).first;
    }
    std::deque<int>& window = it->second;
    window.push_back(link_lag);
    if (window.size() > kLagWindow) window.pop_front();
    return *std::min_element(window.begin(), window.end());
  }
  static constexpr size_t kLagWindow = 16;

  // Records a used trajectory and counts it for its actor; logs the actor's first one and
  // the first one after a gap (the actor was gone or cut off).
  void Used(const pb::Trajectory& t) {
    if (log_) log_->Write(t);
    static constexpr double kGapSeconds = 3.0;
    auto it = stats_.used_per_actor.find(t.actor_id());
    if (it == stats_.used_per_actor.end()) {
      if (stats_.used_per_actor.size() >= DdsRunStats::kMaxTrackedActors) {
        ++stats_.used_other_actors;
        return;
      }
      it = stats_.used_per_actor.emplace(t.actor_id(), 0).first;
      if (progress_) *progress_ << "[dds] actor " << t.actor_id() << ": first trajectory used\n";
    } else if (const double gap = Since(last_used_[t.actor_id()]); gap > kGapSeconds && progress_) {
      char line[96];
      std::snprintf(line, sizeof line, "[dds] actor %u: trajectories used again after %.1f s\n",
                    t.actor_id(), gap);
      *progress_ << line << std::flush;
    }
    ++it->second;
    last_used_[t.actor_id()] = clock_.Now();
  }

  TrajectoryLog* log_;  // the used trajectories (--record-trajectories), or null
  const TrainerConfig& config_;
  DdsRunOptions options_;
  pb::SystemSpec system_;
  const AttractorSet& attractors_;
  std::ostream* progress_;
  const std::atomic<bool>* stop_;
  Outbox<pb::PolicySnapshot>& policy_writer_;
  Outbox<pb::PolicySnapshot>& episode_writer_;
  Outbox<pb::EvalReport>& eval_writer_;
  Inbox<pb::Trajectory>& reader_;
  Inbox<pb::PolicySnapshot>& policy_probe_;  // Policy of this run: another learner?
  const Clock& clock_;
  uint64_t instance_;                 // ours, in every snapshot
  std::set<uint64_t> others_warned_;  // older learners' instances
  pb::EpisodeConfig episode_;
  std::vector<uint64_t> published_;                // versions, ascending
  std::vector<double> published_at_;               // clock_ time each was first published
  std::map<uint32_t, std::deque<int>> link_lags_;  // per actor id: LinkLagFloor's window
  double credit_ = 0.0;                            // ddpg rate limiter: updates owed
  int budget_ = 0;       // ddpg: trajectories per publication (DdpgBudget), 0 before one
  double last_arrival_;  // clock_ times
  std::optional<double> last_stats_write_;  // clock_ time of the last live dds.json
  DdsRunStats stats_;
  int actors_now_ = 0;                    // actors' trajectory writers matched (CountWriters)
  std::map<uint32_t, double> last_used_;  // per tracked actor id
  int64_t stats_printed_at_ = -1;
  std::optional<pb::PolicySnapshot> last_snapshot_;
  std::optional<pb::PolicySnapshot> last_episode_snapshot_;
  RunPosition at_;  // stage, episodes done in it, env steps, incarnation
  int global_episode_ = 0;
};

}  // namespace

void Validate(const DdsRunOptions& o) {
  if (!(o.idle_timeout > 0.0) || !std::isfinite(o.idle_timeout))
    throw InputError("idle timeout must be > 0 seconds");
  if (o.publish_every < 1) throw InputError("publish-every must be >= 1 update");
  if (o.max_trajectories_per_version < 0)
    throw InputError("max trajectories per version must be >= 0");
  if (o.min_actors < 0) throw InputError("min-actors must be >= 0");
}

DdsTrainResult TrainOverChannels(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                                 GroundTruthLabeler& truth, const TrainerConfig& config,
                                 const DdsRunOptions& options, const LearnerChannels& channels,
                                 std::ostream* progress, const std::atomic<bool>* stop) {
  Validate(options);
  Validate(config, reward_basins->attractors());
  const Domain domain =
      config.episode.domain.empty() ? system->DefaultDomain() : config.episode.domain;
  const std::unique_ptr<TrajectoryLog> log = OpenTrajectoryLog(config);
  ChannelSource source(channels, config, options, ToProto(*system, domain),
                       reward_basins->attractors(), progress, stop, log.get());
  DdsTrainResult out;
  auto finish = [&](const TrainResult* result, pb::RunStatus status, const std::string& reason) {
    source.PublishFinal(result, status, reason);
    if (channels.after_final) channels.after_final();
  };
  try {
    out.train = Train(system, reward_basins, truth, config, source, progress, stop);
    out.stats = source.stats();
    source.WriteFinalStats();
  } catch (const SupersededError&) {
    throw;  // the run is the other learner's: no final snapshot
  } catch (const std::exception& e) {
    finish(nullptr, pb::RUN_STATUS_FAILED, e.what());
    throw;
  } catch (...) {
    finish(nullptr, pb::RUN_STATUS_FAILED, "the learner failed");
    throw;
  }
  source.FinalStatsLine();
  if (out.train.stopped) {
    finish(&out.train, pb::RUN_STATUS_INTERRUPTED, "the learner was stopped by a signal");
  } else {
    finish(&out.train, pb::RUN_STATUS_COMPLETED, "");
  }
  return out;
}

DdsTrainResult TrainOverDds(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                            GroundTruthLabeler& truth, const TrainerConfig& config,
                            const DdsRunOptions& options, std::ostream* progress,
                            const std::atomic<bool>* stop) {
  Validate(options);
  const Domain domain =
      config.episode.domain.empty() ? system->DefaultDomain() : config.episode.domain;
  auto participant = dds::MakeParticipant(options.participant);
  using dds::DdsInbox;
  using dds::DdsOutbox;
  DdsOutbox<pb::PolicySnapshot> policies(participant, pb::PAYLOAD_KIND_POLICY);
  DdsOutbox<pb::PolicySnapshot> episode_policies(participant, pb::PAYLOAD_KIND_EPISODE_POLICY);
  DdsOutbox<pb::EvalReport> reports(participant, pb::PAYLOAD_KIND_EVAL_REPORT);
  DdsInbox<pb::Trajectory> trajectories(
      participant, pb::PAYLOAD_KIND_TRAJECTORY,
      ChannelSource::ReaderOptionsFor(
          ToProto(*system, domain), system->ObsDim(), reward_basins,
          std::make_shared<const NominalSystem>(NominalSystem{
              system, reward_basins->attractors(), config.episode.randomization.labeler})));
  DdsInbox<pb::PolicySnapshot> other_learners(participant, pb::PAYLOAD_KIND_POLICY);
  const SteadyClock clock;
  const LearnerChannels channels{
      policies, episode_policies, reports, trajectories, other_learners, clock,
      // Reliable delivery of the final snapshot before the writers go away.
      [] { std::this_thread::sleep_for(std::chrono::milliseconds(500)); }};
  return TrainOverChannels(system, reward_basins, truth, config, options, channels, progress, stop);
}

std::string LearnerTable(const TrainerConfig& c, const DdsTrainResult& r) {
  std::ostringstream out;
  char line[320];
  std::snprintf(line, sizeof line, "learner %s %s->%s, %.1f s%s\n", c.algo.c_str(), c.from.c_str(),
                c.to.c_str(), r.train.wall_seconds,
                r.train.start.incarnation > 0
                    ? " (resumed: the first stage's counts start at the checkpoint)"
                    : "");
  out << line << "bound  episodes  env_steps\n";
  for (const auto& s : r.train.stages) {
    std::snprintf(line, sizeof line, "%5g  %8d  %9ld\n", s.bound, s.episodes, s.env_steps);
    out << line;
  }
  const DdsRunStats& s = r.stats;
  std::snprintf(line, sizeof line,
                "trajectories %lld (used %lld, stale %lld of which %lld of a past stage, rejected "
                "%lld), updates/env step %.3f, staleness %.2f (max %d) publications, checkpoints "
                "%d (%d deferred)\n",
                static_cast<long long>(s.trajectories), static_cast<long long>(s.used),
                static_cast<long long>(s.stale), static_cast<long long>(s.stale_other_stage),
                static_cast<long long>(s.rejected), s.UpdatesPerEnvStep(), s.mean_staleness,
                s.max_staleness, r.train.checkpoints, r.train.checkpoints_deferred);
  out << line;
  return out.str();
}

}  // namespace attractor::learner
