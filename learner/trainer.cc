#include "learner/trainer.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/format.h"
#include "common/policy/mlp_policy.h"
#include "common/proto_convert.h"
#include "common/rollout/rollout.h"

namespace attractor::learner {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void Progress(std::ostream* out, const EvalRow& row, long steps_per_second) {
  if (out) *out << ProgressLine(row, steps_per_second) << '\n' << std::flush;
}

}  // namespace

std::vector<double> AttractorStart(const DynamicalSystem& system, const AttractorSet& attractors,
                                   int attractor) {
  if (attractor < 0 || attractor >= static_cast<int>(attractors.attractors.size()) ||
      attractors.attractors[attractor].points.empty())
    throw InputError("no attractor " + std::to_string(attractor) + " to start from");
  std::vector<double> s0 = attractors.attractors[attractor].points.front();
  if (system.ObsDim() > static_cast<int>(s0.size())) s0.push_back(0.0);  // phi = 0
  return s0;
}

void Validate(const TrainerConfig& c, const AttractorSet& attractors) {
  if (c.algo != "cem" && c.algo != "ddpg")
    throw InputError("unknown algorithm '" + c.algo + "' (known: cem, ddpg)");
  if (c.bounds.empty()) throw InputError("the curriculum (bounds) is empty");
  for (double b : c.bounds)
    if (!(b > 0.0) || !std::isfinite(b))
      throw InputError("bound " + std::to_string(b) + " must be a finite number > 0");
  if (c.episodes < 1 || c.episodes > kMaxEpisodes)
    throw InputError("--episodes (per bound) must be in [1, " + std::to_string(kMaxEpisodes) +
                     "], got " + std::to_string(c.episodes));
  attractors.Require(c.from, "initial");
  attractors.Require(c.to, "target");
  if (c.from == c.to) throw InputError("initial and target attractor are the same");
  if (!(c.updates_per_step > 0.0) || !(c.updates_per_step <= kMaxUpdatesPerStep))
    throw InputError(Printf("--updates-per-step must be in (0, %g], got %g", kMaxUpdatesPerStep,
                            c.updates_per_step));
  Validate(c.eval);
  if (c.eval_start != "basin" && c.eval_start != "attractor")
    throw InputError("eval_start must be 'basin' or 'attractor', not '" + c.eval_start + "'");
  if (c.checkpoint_every < 1) throw InputError("checkpoint_every must be >= 1 episode");
  if (!(c.checkpoint_time_share >= 0.0 && c.checkpoint_time_share < 1.0))
    throw InputError("checkpoint_time_share must be in [0, 1)");
  if (c.resume && c.checkpoint_path.empty()) throw InputError("resume needs a checkpoint path");
  Validate(c.noise);
  Validate(c.cem);
  Validate(c.ddpg);
  Validate(c.integrator);
}

namespace {

// The in-process source: one RolloutWorker per stage in this thread; DDPG
// acts with the newest weights after every control step.
class InProcessSource final : public ExperienceSource {
 public:
  InProcessSource(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                  const TrainerConfig& config, ObservationScaler scaler, TrajectoryLog* log)
      : system_(std::move(system)),
        basins_(std::move(reward_basins)),
        config_(config),
        scaler_(scaler),
        log_(log) {}

  void BeginStage(int stage, const EpisodeConfig& ep, Learners l) override {
    RolloutConfig rc;
    rc.envs = l.cem ? config_.cem.trajectories : 1;
    rc.noise = config_.noise;
    rc.seed = config_.seed + 1000 * static_cast<uint64_t>(stage);
    EpisodeConfig training = ep;
    if (l.cem && config_.cem.start == "attractor")
      training.fixed_start = AttractorStart(*system_, basins_->attractors(), ep.from);
    worker_ = std::make_unique<RolloutWorker>(system_, basins_, training, rc, config_.integrator);
    policy_ = std::make_unique<MlpPolicy>(l.policy(), scaler_);
    credit_ = 0.0;
  }

  long RunEpisode(Learners l) override {
    long steps = 0;
    if (l.cem) {
      auto trajectories = worker_->RunEpisodes(*policy_, l.cem->version());
      for (const auto& t : trajectories) steps += t.steps_size();
      Record(trajectories);
      l.cem->Learn(trajectories);
      worker_->Recycle(std::move(trajectories));
    } else {
      std::vector<Transition> transitions;
      for (bool done = false; !done;) {
        transitions.clear();
        auto finished = worker_->Step(*policy_, l.ddpg->version(), &transitions);
        Record(finished);
        done = !finished.empty();
        worker_->Recycle(std::move(finished));
        for (const auto& t : transitions) {
          l.ddpg->Observe(t);
          ++steps;
          for (credit_ += config_.updates_per_step; credit_ >= 1.0; credit_ -= 1.0) l.ddpg->Step();
        }
        policy_->Assign(l.ddpg->policy());  // act with the newest weights
      }
    }
    policy_->Assign(l.policy());
    if (log_) log_->Flush();
    return steps;
  }

 private:
  void Record(const std::vector<pb::Trajectory>& trajectories) {
    if (log_)
      for (const auto& t : trajectories) log_->Write(t);
  }

  SystemPtr system_;
  std::shared_ptr<BasinClassifier> basins_;
  const TrainerConfig& config_;
  ObservationScaler scaler_;
  TrajectoryLog* log_;
  std::unique_ptr<RolloutWorker> worker_;
  std::unique_ptr<MlpPolicy> policy_;
  double credit_ = 0.0;
};

Domain DomainOf(const DynamicalSystem& system, const TrainerConfig& config) {
  return config.episode.domain.empty() ? system.DefaultDomain() : config.episode.domain;
}

}  // namespace

std::unique_ptr<TrajectoryLog> OpenTrajectoryLog(const TrainerConfig& config) {
  if (config.trajectories_path.empty()) return nullptr;
  return std::make_unique<TrajectoryLog>(config.trajectories_path, config.resume);
}

TrainResult Train(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                  GroundTruthLabeler& truth, const TrainerConfig& config, std::ostream* progress,
                  const std::atomic<bool>* stop) {
  const std::unique_ptr<TrajectoryLog> log = OpenTrajectoryLog(config);
  InProcessSource source(system, reward_basins, config,
                         ObservationScaler(DomainOf(*system, config)), log.get());
  return Train(system, reward_basins, truth, config, source, progress, stop);
}

namespace {

// One training run (Train below), its steps as methods.
class TrainingRun {
 public:
  TrainingRun(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
              GroundTruthLabeler& truth, const TrainerConfig& config, ExperienceSource& source,
              std::ostream* progress, const std::atomic<bool>* stop)
      : system_(std::move(system)),
        reward_basins_(std::move(reward_basins)),
        truth_(truth),
        config_(config),
        source_(source),
        progress_(progress),
        stop_(stop),
        attractors_(reward_basins_->attractors()),
        t0_(Clock::now()),
        domain_(DomainOf(*system_, config)),
        scaler_(domain_),
        spec_(ToProto(*system_, domain_)) {}

  TrainResult Run() {
    MakeLearners();
    if (config_.resume)
      Resume();
    else
      WarmStart(config_.init_policy, config_.init_critic, cem_.get(), ddpg_.get());
    result_.start = at_;
    source_.Start(at_);
    env_steps_ = static_cast<long>(at_.env_steps);
    global_episode_ =
        static_cast<int>(at_.stage) * config_.episodes + static_cast<int>(at_.episode);
    for (size_t stage = at_.stage; stage < config_.bounds.size() && !Stopped(); ++stage)
      if (!RunStage(stage)) break;
    result_.stopped = Stopped();
    result_.wall_seconds = Since(t0_);
    result_.rejected = cem_ ? cem_->rejected() : ddpg_->rejected();
    result_.refused_updates = ddpg_ ? ddpg_->refused_updates() : 0;
    return result_;
  }

 private:
  bool Stopped() const { return stop_ && stop_->load(); }

  // The CEM or the DDPG learner, seeded with the run's seed.
  void MakeLearners() {
    if (config_.algo == "cem") {
      CemOptions o = config_.cem;
      o.seed = config_.seed;
      cem_ = std::make_unique<CemLearner>(o, scaler_);
    } else {
      DdpgLearnerOptions o = config_.ddpg;
      o.seed = config_.seed;
      ddpg_ = std::make_unique<DdpgLearner>(o, scaler_);
    }
    learners_ = Learners{cem_.get(), ddpg_.get()};
  }

  // The learners, position and counters of the checkpoint; incarnation + 1.
  void Resume() {
    const pb::Checkpoint c = LoadCheckpoint(config_.checkpoint_path, spec_, config_.algo);
    at_ = cem_ ? Restore(c, cem_.get()) : Restore(c, ddpg_.get());
    if (at_.stage >= config_.bounds.size() || at_.episode > static_cast<uint32_t>(config_.episodes))
      throw InputError("checkpoint '" + config_.checkpoint_path + "' is at stage " +
                       std::to_string(at_.stage) + " episode " + std::to_string(at_.episode) +
                       ", beyond this run's curriculum");
    ++at_.incarnation;
    if (progress_)
      *progress_ << "resumed from " << config_.checkpoint_path << ": stage " << at_.stage
                 << ", episode " << at_.episode << ", " << at_.env_steps << " env steps, version "
                 << learners_.version() << ", replay " << (ddpg_ ? ddpg_->replay().size() : 0)
                 << " transitions, incarnation " << at_.incarnation << "\n";
  }

  // due: one of every checkpoint_every episodes (may wait, see
  // TrainerConfig::checkpoint_time_share); else a stage end or a stop.
  void Checkpoint(const RunPosition& where, bool due) {
    if (config_.checkpoint_path.empty()) return;
    const double share = config_.checkpoint_time_share;
    if (due && share > 0.0 && last_checkpoint_end_ &&
        Since(*last_checkpoint_end_) < (1.0 / share - 1.0) * last_checkpoint_seconds_) {
      ++result_.checkpoints_deferred;
      return;
    }
    const Clock::time_point start = Clock::now();
    SaveCheckpoint(config_.checkpoint_path, cem_ ? MakeCheckpoint(*cem_, spec_, where)
                                                 : MakeCheckpoint(*ddpg_, spec_, where));
    last_checkpoint_seconds_ = Since(start);
    last_checkpoint_end_ = Clock::now();
    ++result_.checkpoints;
  }

  // The episodes of one bound; false if the run stopped before the stage's
  // first episode.
  bool RunStage(size_t stage) {
    EpisodeConfig ep = config_.episode;
    ep.bound = config_.bounds[stage];
    ep.from = attractors_.Find(config_.from);
    ep.to = attractors_.Find(config_.to);
    // A resumed stage keeps the replay buffer of its checkpoint.
    const int first = stage == at_.stage ? static_cast<int>(at_.episode) + 1 : 1;
    if (ddpg_ && first == 1) ddpg_->replay().Clear();
    if (cem_) cem_->ClearArchive();
    // Ablation (learner/cem.h): a fresh optimizer at the start of each stage
    // (a resumed stage keeps its checkpoint's).
    if (cem_ && first == 1 && config_.cem.adam == "restart") cem_->RestartOptimizer();
    if (first > config_.episodes) return true;  // the checkpoint ended this stage
    source_.BeginStage(static_cast<int>(stage), ep, learners_);
    MlpPolicy policy(learners_.policy(), scaler_);
    StageSummary summary;
    summary.bound = ep.bound;
    const long stage_start_steps = env_steps_;
    int done = 0;
    for (int e = first; e <= config_.episodes && !Stopped(); ++e) {
      if (!RunEpisode(stage, ep, e, policy, stage_start_steps, &summary)) break;
      done = e;
    }
    if (done == 0) return false;
    const EvalRow& last = result_.curve.back();
    summary.episodes = done;
    summary.env_steps = env_steps_ - stage_start_steps;
    summary.success = last.eval.success;
    summary.verified_success = last.eval.verified_success;
    summary.final_eval = last.eval;
    summary.policy = ToProto(learners_.policy());
    result_.stages.push_back(summary);
    return true;
  }

  // Episode e of the stage: experience and learning, evaluation, progress,
  // checkpoint. False if the source stopped while collecting.
  bool RunEpisode(size_t stage, const EpisodeConfig& ep, int e, MlpPolicy& policy,
                  long stage_start_steps, StageSummary* summary) {
    const auto te = Clock::now();
    const long steps = source_.RunEpisode(learners_);
    if (steps < 0) return false;
    env_steps_ += steps;
    EvalRow row;
    row.stage = static_cast<int>(stage);
    row.bound = ep.bound;
    row.episode = e;
    row.global_episode = ++global_episode_;
    row.env_steps = env_steps_;
    row.policy_version = learners_.version();
    if (config_.evaluate) {
      policy.Assign(learners_.policy());
      EpisodeConfig eval_ep = ep;
      if (config_.eval_start == "attractor")
        eval_ep.fixed_start = AttractorStart(*system_, attractors_, ep.from);
      row.eval = Evaluate(policy, system_, reward_basins_, truth_, eval_ep, config_.eval,
                          config_.integrator);
      row.evaluated = true;
    }
    row.wall_seconds = Since(t0_);
    const double dt = Since(te);
    Progress(progress_, row, dt > 0 ? static_cast<long>(steps / dt) : 0);
    if (ddpg_ && progress_ && std::getenv("ATTRACTOR_DDPG_DIAG") && (e <= 3 || e % 10 == 0))
      DdpgDiagnostics(ep, e);
    if (summary->episodes_to_90 < 0 && row.evaluated && row.eval.verified_success >= 0.9) {
      summary->episodes_to_90 = e;
      summary->env_steps_to_90 = env_steps_ - stage_start_steps;
    }
    result_.curve.push_back(row);
    source_.EpisodeDone(row, learners_);
    const RunPosition here{static_cast<uint32_t>(stage), static_cast<uint32_t>(e),
                           static_cast<uint64_t>(env_steps_), at_.incarnation};
    if (e == config_.episodes || Stopped())
      Checkpoint(here, false);
    else if (global_episode_ % config_.checkpoint_every == 0)
      Checkpoint(here, true);
    return true;
  }

  // ATTRACTOR_DDPG_DIAG=1: the actor's pre-tanh output, Q, critic loss and
  // actor gradient (README, the DDPG collapse).
  void DdpgDiagnostics(const EpisodeConfig& ep, int e) {
    const auto d = ddpg_->Diagnose();
    char line[320];
    std::snprintf(line, sizeof line,
                  "[ddpg diag F=%g episode %d] |z| mean %.2f max %.2f  >3 %.2f  >9 %.2f  "
                  "Q(s,pi) mean %.2f max %.2f  r mean %.2f  critic loss %.3g  |grad actor| %.3g",
                  ep.bound, e, d.mean_abs_z, d.max_abs_z, d.frac_z_above_3, d.frac_z_above_9,
                  d.mean_q_pi, d.max_q_pi, d.mean_r, d.critic_loss, d.actor_grad_norm);
    *progress_ << line << '\n' << std::flush;
  }

  SystemPtr system_;
  std::shared_ptr<BasinClassifier> reward_basins_;
  GroundTruthLabeler& truth_;
  const TrainerConfig& config_;
  ExperienceSource& source_;
  std::ostream* progress_;
  const std::atomic<bool>* stop_;
  const AttractorSet& attractors_;
  const Clock::time_point t0_;
  std::optional<Clock::time_point> last_checkpoint_end_;  // Checkpoint()
  double last_checkpoint_seconds_ = 0.0;
  const Domain domain_;
  const ObservationScaler scaler_;
  const pb::SystemSpec spec_;
  std::unique_ptr<CemLearner> cem_;
  std::unique_ptr<DdpgLearner> ddpg_;
  Learners learners_;
  TrainResult result_;
  RunPosition at_;  // stage, episodes done in it, env steps, incarnation
  long env_steps_ = 0;
  int global_episode_ = 0;
};

}  // namespace

TrainResult Train(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                  GroundTruthLabeler& truth, const TrainerConfig& config, ExperienceSource& source,
                  std::ostream* progress, const std::atomic<bool>* stop) {
  Validate(config, reward_basins->attractors());
  return TrainingRun(std::move(system), std::move(reward_basins), truth, config, source, progress,
                     stop)
      .Run();
}

RunConfig RunConfigOf(const TrainerConfig& c, const std::string& system_name) {
  RunConfig r;
  r.algo = c.algo;
  r.from = c.from;
  r.to = c.to;
  r.seed = c.seed;
  r.episodes = c.episodes;
  r.bounds = c.bounds;
  r.eval_rollouts = c.eval.rollouts;
  r.eval_start = c.eval_start;
  r.updates_per_step = c.updates_per_step;
  r.reward = c.episode.reward;
  r.variant = c.variant;
  r.noise = c.noise;
  r.ddpg_preact_penalty = c.ddpg.ddpg.preact_penalty;
  r.t1 = c.episode.t1;
  r.t2 = c.episode.t2;
  r.success_reward = c.episode.success_reward;
  r.init_policy = c.init_policy;
  r.init_critic = c.init_critic;
  const CemOptions paper;
  if (c.algo == "cem" &&
      (c.cem.archive_episodes != paper.archive_episodes ||
       c.cem.elite_fraction != paper.elite_fraction || c.cem.target != paper.target ||
       c.cem.elite != paper.elite || c.cem.rho != paper.rho || c.cem.adam != paper.adam ||
       c.cem.no_success != paper.no_success || c.cem.start != paper.start))
    r.cem = RunConfig::Cem{
        c.cem.elite_fraction, c.cem.archive_episodes, c.cem.target, c.cem.elite, c.cem.rho,
        c.cem.adam,           c.cem.no_success,       c.cem.start};
  r.system_name = system_name;
  r.constraints = c.episode.constraints;
  r.randomize = c.episode.randomization.ranges;
  return r;
}

void CheckWarmStart(const TrainerConfig& config, const Domain& domain) {
  if (config.init_policy.empty() && config.init_critic.empty()) return;
  const ObservationScaler scaler(domain);
  if (config.algo == "cem") {
    CemLearner cem(config.cem, scaler);
    WarmStart(config.init_policy, config.init_critic, &cem, nullptr);
  } else {
    DdpgLearnerOptions o = config.ddpg;
    o.replay_capacity = 1;  // the networks are what is checked
    o.min_replay = 1;
    DdpgLearner ddpg(o, scaler);
    WarmStart(config.init_policy, config.init_critic, nullptr, &ddpg);
  }
}

void WriteRun(const std::string& dir, const TrainerConfig& c, const std::string& system_name,
              const TrainResult& r) {
  // The run's own checkpoint (--save-checkpoint) is already there; any other
  // file of a run is refused.
  if (!c.checkpoint_path.empty() && c.checkpoint_path == RunFile(dir, "checkpoint.pb") &&
      std::filesystem::exists(c.checkpoint_path)) {
    for (const std::string& f : OwnedFiles(RunWriter::kInProcessLearner))
      if (f != "checkpoint.pb" && std::filesystem::exists(RunFile(dir, f)))
        throw InputError("'" + dir + "' already holds a run (" + f + "); choose another --run-dir");
  } else {
    CreateRunDirectory(dir, RunWriter::kInProcessLearner);
  }
  const RunConfig run = RunConfigOf(c, system_name);
  WriteFileAtomically(RunFile(dir, "config.toml"), ConfigTomlText(run));
  RunResult ended = r;
  ended.status = r.stopped ? RunResult::kInterrupted : RunResult::kCompleted;
  ended.reason = r.stopped ? "stopped by a signal (SIGINT or SIGTERM)" : "";
  WriteResults(dir, run, ended);
}

}  // namespace attractor::learner
