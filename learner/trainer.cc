#include "learner/trainer.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "common/atomic_file.h"
#include "common/errors.h"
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
  if (!out) return;
  char line[256];
  if (!row.evaluated) {
    std::snprintf(line, sizeof line, "[F=%g episode %d] version %llu  env steps %ld (%ld/s)  %.1fs",
                  row.bound, row.episode, static_cast<unsigned long long>(row.policy_version),
                  row.env_steps, steps_per_second, row.wall_seconds);
    *out << line << '\n' << std::flush;
    return;
  }
  std::snprintf(line, sizeof line,
                "[F=%g episode %d] success %.2f verified %.2f return %.1f +- %.1f  "
                "env steps %ld (%ld/s)  %.1fs",
                row.bound, row.episode, row.eval.success, row.eval.verified_success,
                row.eval.mean_return, row.eval.std_return, row.env_steps, steps_per_second,
                row.wall_seconds);
  *out << line << '\n' << std::flush;
}

}  // namespace

void Validate(const TrainerConfig& c, const AttractorSet& attractors) {
  if (c.algo != "cem" && c.algo != "ddpg")
    throw InputError("unknown algorithm '" + c.algo + "' (known: cem, ddpg)");
  if (c.bounds.empty()) throw InputError("the curriculum (bounds) is empty");
  for (double b : c.bounds)
    if (!(b > 0.0) || !std::isfinite(b))
      throw InputError("bound " + std::to_string(b) + " must be a finite number > 0");
  if (c.episodes < 1) throw InputError("episodes per bound must be >= 1");
  if (attractors.Find(c.from) < 0)
    throw InputError("unknown initial attractor '" + c.from + "' (known: " + attractors.Names() +
                     ")");
  if (attractors.Find(c.to) < 0)
    throw InputError("unknown target attractor '" + c.to + "' (known: " + attractors.Names() + ")");
  if (c.from == c.to) throw InputError("initial and target attractor are the same");
  if (!(c.updates_per_step > 0.0) || !std::isfinite(c.updates_per_step))
    throw InputError("updates_per_step must be > 0");
  if (c.eval.rollouts < 1) throw InputError("evaluation rollouts must be >= 1");
  if (c.checkpoint_every < 1) throw InputError("checkpoint_every must be >= 1 episode");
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
                  const TrainerConfig& config, ObservationScaler scaler)
      : system_(std::move(system)),
        basins_(std::move(reward_basins)),
        config_(config),
        scaler_(scaler) {}

  void BeginStage(int stage, const EpisodeConfig& ep, Learners l) override {
    RolloutConfig rc;
    rc.envs = l.cem ? config_.cem.trajectories : 1;
    rc.noise = config_.noise;
    rc.seed = config_.seed + 1000 * static_cast<uint64_t>(stage);
    worker_ = std::make_unique<RolloutWorker>(system_, basins_, ep, rc, config_.integrator);
    policy_ = std::make_unique<MlpPolicy>(l.policy(), scaler_);
    credit_ = 0.0;
  }

  long RunEpisode(Learners l) override {
    long steps = 0;
    if (l.cem) {
      const auto trajectories = worker_->RunEpisodes(*policy_, l.cem->version());
      for (const auto& t : trajectories) steps += t.steps_size();
      l.cem->Learn(trajectories);
    } else {
      std::vector<Transition> transitions;
      for (bool done = false; !done;) {
        transitions.clear();
        done = !worker_->Step(*policy_, l.ddpg->version(), &transitions).empty();
        for (const auto& t : transitions) {
          l.ddpg->Observe(t);
          ++steps;
          for (credit_ += config_.updates_per_step; credit_ >= 1.0; credit_ -= 1.0) l.ddpg->Step();
        }
        policy_->Assign(l.ddpg->policy());  // act with the newest weights
      }
    }
    policy_->Assign(l.policy());
    return steps;
  }

 private:
  SystemPtr system_;
  std::shared_ptr<BasinClassifier> basins_;
  const TrainerConfig& config_;
  ObservationScaler scaler_;
  std::unique_ptr<RolloutWorker> worker_;
  std::unique_ptr<MlpPolicy> policy_;
  double credit_ = 0.0;
};

Domain DomainOf(const DynamicalSystem& system, const TrainerConfig& config) {
  return config.episode.domain.empty() ? system.DefaultDomain() : config.episode.domain;
}

}  // namespace

TrainResult Train(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                  GroundTruthLabeler& truth, const TrainerConfig& config, std::ostream* progress,
                  const std::atomic<bool>* stop) {
  InProcessSource source(system, reward_basins, config,
                         ObservationScaler(DomainOf(*system, config)));
  return Train(system, reward_basins, truth, config, source, progress, stop);
}

TrainResult Train(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                  GroundTruthLabeler& truth, const TrainerConfig& config, ExperienceSource& source,
                  std::ostream* progress, const std::atomic<bool>* stop) {
  const AttractorSet& attractors = reward_basins->attractors();
  Validate(config, attractors);
  const auto t0 = Clock::now();
  const Domain domain = DomainOf(*system, config);
  const ObservationScaler scaler(domain);

  std::unique_ptr<CemLearner> cem;
  std::unique_ptr<DdpgLearner> ddpg;
  if (config.algo == "cem") {
    CemOptions o = config.cem;
    o.seed = config.seed;
    cem = std::make_unique<CemLearner>(o, scaler);
  } else {
    DdpgLearnerOptions o = config.ddpg;
    o.seed = config.seed;
    ddpg = std::make_unique<DdpgLearner>(o, scaler);
  }
  const Learners learners{cem.get(), ddpg.get()};
  const pb::SystemSpec spec = ToProto(*system, domain);

  TrainResult result;
  RunPosition at;  // stage, episodes done in it, env steps, incarnation
  if (config.resume) {
    const pb::Checkpoint c = LoadCheckpoint(config.checkpoint_path, spec, config.algo);
    at = cem ? Restore(c, cem.get()) : Restore(c, ddpg.get());
    if (at.stage >= config.bounds.size() || at.episode > static_cast<uint32_t>(config.episodes))
      throw InputError("checkpoint '" + config.checkpoint_path + "' is at stage " +
                       std::to_string(at.stage) + " episode " + std::to_string(at.episode) +
                       ", beyond this run's curriculum");
    ++at.incarnation;
    if (progress)
      *progress << "resumed from " << config.checkpoint_path << ": stage " << at.stage
                << ", episode " << at.episode << ", " << at.env_steps << " env steps, version "
                << learners.version() << ", replay " << (ddpg ? ddpg->replay().size() : 0)
                << " transitions, incarnation " << at.incarnation << "\n";
  }
  result.start = at;
  source.Start(at);
  long env_steps = static_cast<long>(at.env_steps);
  int global_episode = static_cast<int>(at.stage) * config.episodes + static_cast<int>(at.episode);
  auto stopped = [&] { return stop && stop->load(); };
  auto checkpoint = [&](const RunPosition& where) {
    if (config.checkpoint_path.empty()) return;
    SaveCheckpoint(config.checkpoint_path,
                   cem ? MakeCheckpoint(*cem, spec, where) : MakeCheckpoint(*ddpg, spec, where));
    ++result.checkpoints;
  };
  for (size_t stage = at.stage; stage < config.bounds.size() && !stopped(); ++stage) {
    EpisodeConfig ep = config.episode;
    ep.bound = config.bounds[stage];
    ep.from = attractors.Find(config.from);
    ep.to = attractors.Find(config.to);
    // A resumed stage keeps the replay buffer of its checkpoint.
    const int first = stage == at.stage ? static_cast<int>(at.episode) + 1 : 1;
    if (ddpg && first == 1) ddpg->replay().Clear();
    if (cem) cem->ClearArchive();
    if (first > config.episodes) continue;  // the checkpoint ended this stage
    source.BeginStage(static_cast<int>(stage), ep, learners);
    MlpPolicy policy(learners.policy(), scaler);
    StageSummary summary;
    summary.bound = ep.bound;
    const long stage_start_steps = env_steps;
    int done = 0;
    for (int e = first; e <= config.episodes && !stopped(); ++e) {
      const auto te = Clock::now();
      const long steps = source.RunEpisode(learners);
      if (steps < 0) break;  // stopped while collecting
      env_steps += steps;
      done = e;
      EvalRow row;
      row.stage = static_cast<int>(stage);
      row.bound = ep.bound;
      row.episode = e;
      row.global_episode = ++global_episode;
      row.env_steps = env_steps;
      row.policy_version = learners.version();
      if (config.evaluate) {
        policy.Assign(learners.policy());
        row.eval =
            Evaluate(policy, system, reward_basins, truth, ep, config.eval, config.integrator);
        row.evaluated = true;
      }
      row.wall_seconds = Since(t0);
      const double dt = Since(te);
      Progress(progress, row, dt > 0 ? static_cast<long>(steps / dt) : 0);
      if (ddpg && progress && std::getenv("ATTRACTOR_DDPG_DIAG") && (e <= 3 || e % 10 == 0)) {
        const auto d = ddpg->Diagnose();
        char line[320];
        std::snprintf(
            line, sizeof line,
            "[ddpg diag F=%g episode %d] |z| mean %.2f max %.2f  >3 %.2f  >9 %.2f  "
            "Q(s,pi) mean %.2f max %.2f  r mean %.2f  critic loss %.3g  |grad actor| %.3g",
            ep.bound, e, d.mean_abs_z, d.max_abs_z, d.frac_z_above_3, d.frac_z_above_9, d.mean_q_pi,
            d.max_q_pi, d.mean_r, d.critic_loss, d.actor_grad_norm);
        *progress << line << '\n' << std::flush;
      }
      if (summary.episodes_to_90 < 0 && row.evaluated && row.eval.verified_success >= 0.9) {
        summary.episodes_to_90 = e;
        summary.env_steps_to_90 = env_steps - stage_start_steps;
      }
      result.curve.push_back(row);
      source.EpisodeDone(row, learners);
      const RunPosition here{static_cast<uint32_t>(stage), static_cast<uint32_t>(e),
                             static_cast<uint64_t>(env_steps), at.incarnation};
      if (e == config.episodes || global_episode % config.checkpoint_every == 0 || stopped())
        checkpoint(here);
    }
    if (done == 0) break;  // stopped before this stage's first episode
    const EvalRow& last = result.curve.back();
    summary.episodes = done;
    summary.env_steps = env_steps - stage_start_steps;
    summary.success = last.eval.success;
    summary.verified_success = last.eval.verified_success;
    summary.final_eval = last.eval;
    summary.policy = ToProto(learners.policy());
    result.stages.push_back(summary);
  }
  result.stopped = stopped();
  result.wall_seconds = Since(t0);
  result.rejected = cem ? cem->rejected() : ddpg->rejected();
  result.refused_updates = ddpg ? ddpg->refused_updates() : 0;
  return result;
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
  r.updates_per_step = c.updates_per_step;
  r.reward = c.episode.reward;
  r.variant = c.variant;
  r.noise = c.noise;
  r.ddpg_preact_penalty = c.ddpg.ddpg.preact_penalty;
  const CemOptions paper;
  if (c.algo == "cem" &&
      (c.cem.archive_episodes != paper.archive_episodes ||
       c.cem.elite_fraction != paper.elite_fraction || c.cem.target != paper.target))
    r.cem = RunConfig::Cem{c.cem.elite_fraction, c.cem.archive_episodes, c.cem.target};
  r.system_name = system_name;
  return r;
}

void WriteRun(const std::string& dir, const TrainerConfig& c, const std::string& system_name,
              const TrainResult& r) {
  CreateRunDirectory(dir, RunWriter::kInProcessLearner);
  const RunConfig run = RunConfigOf(c, system_name);
  WriteFileAtomically(RunFile(dir, "config.toml"), ConfigTomlText(run));
  WriteResults(dir, run, r);
}

}  // namespace attractor::learner
