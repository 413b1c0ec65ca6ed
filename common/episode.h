// The paper's episode, batched: Phase 1 runs the system without control for
// T1' = t1 + U(0, T) from an initial state s0 in the initial
// attractor's basin; Phase 2 applies a control a = clip(u, -F, F) held for dt
// per step until the target basin is reached or t2 has passed. Reward per
// step: r = -|a| dt + success_reward if s_{t+1} lies in the target basin.
// T is the system's sampling period: the forcing period 2 pi / omega of a
// forced system, its sampling interval (default 1) for an autonomous one.
// Observations are [x..., phi] (forced) or [x...] (autonomous): ObsDim().
// Constraints (common/constraints.h): the applied action a is the policy's
// output projected onto what every active constraint allows (the clip above
// when there are none); a state leaving a state limit's box after a step ends
// the episode as a failure (not reached) with r = -|a| dt - limit_penalty.
//
// EnvBatch holds n environments that are integrated together (one N_Vector);
// Env is the single-environment view of the same code. Determinism: the same
// seeds, actions and batch layout give bit-identical episodes.
// Thread safety: none; one EnvBatch per thread. The classifier is shared with
// the caller and must not be used concurrently elsewhere.
#pragma once

#include <string>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "common/basins/basin_classifier.h"
#include "common/constraints.h"
#include "common/integrator.h"
#include "common/randomization.h"
#include "common/rng.h"

namespace attractor {

// Mismatch between the model and the plant or its sensor and actuator (README,
// "Robustness"): episode options, none by default (an episode without them is
// bit-identical to one before they existed). In-process only (not carried to
// actors in the episode's protobuf). A perturbed system parameter is not one
// of them: it is another system (the plant), given to EnvBatch as such.
struct Perturbation {
  // Gaussian noise on each state variable of the observation the policy sees:
  // sigma = obs_noise x that variable's domain width (EpisodeConfig::domain,
  // else the system's default). The phase of a forced system is the forcing
  // clock's and stays exact. The reward classifier, the episode's end and the
  // recorded final observation use the true state. >= 0, finite.
  double obs_noise = 0.0;
  // Control step k applies the action the policy chose at step k -
  // action_delay (0 before the first action_delay steps), projected onto the
  // constraints at step k. 0 to 1000.
  int action_delay = 0;
  // The plant receives actuator_gain x the applied action; the reward, the
  // impulse and the constraints count the applied (commanded) action. > 0,
  // finite.
  double actuator_gain = 1.0;
  bool Any() const { return obs_noise != 0.0 || action_delay != 0 || actuator_gain != 1.0; }
};

// Throws InputError naming the field.
void Validate(const Perturbation& p);

struct EpisodeConfig {
  double bound = 4.0;             // F > 0: the action is clipped to [-F, F]
  double dt = 0.25;               // control step > 0, action held over it
  double t1 = 15.0;               // Phase 1 base duration >= 0
  double t2 = 20.0;               // Phase 2 limit > 0: ceil(t2 / dt) steps at most
  double success_reward = 100.0;  // reward for reaching the target basin
  int from = 0;                   // initial attractor (index into the AttractorSet)
  int to = 1;                     // target attractor
  Domain domain;                  // where s0 is sampled; empty: system default
  int max_sample_tries = 100000;  // rejection-sampling limit for s0
  // Not empty: every episode starts from this s0 = [x..., phi] (ObsDim()
  // values) instead of a sampled one; Phase 1 (with its random extra
  // duration) as usual. In-process only (not carried to actors): the CEM
  // ablation's start "attractor" (learner/cem.h).
  std::vector<double> fixed_start;
  // The reward classifier setting (common/basins/reward_basins.h): "" = the basin
  // model's; carried to actors and the evaluator with the policy.
  std::string reward;
  // Impulse budget, state limits, slew limit, bound schedule; none by default.
  Constraints constraints;
  // Sensor and actuator mismatch; none by default.
  Perturbation perturbation;
  // Domain randomization (common/randomization.h); none by default. Each
  // episode draws its parameters from its seed and runs on that system: s0
  // is sampled in the drawn system's basin and the reward and the episode's
  // end use the drawn system's ground truth (the basin classifier given to
  // EnvBatch is then only the source of the attractors). The ranges travel
  // to actors in the episode's protobuf; the labeler settings are the
  // loaded basin model's. Evaluation (common/rollout/evaluation.h) ignores
  // it: policies are evaluated on the nominal system.
  Randomization randomization;
};

// Throws InputError naming the offending field (constraints: the flag).
void Validate(const EpisodeConfig& config, const DynamicalSystem& system,
              const AttractorSet& attractors);
// Steps in Phase 2 at most: ceil(t2 / dt), robust to rounding.
int MaxControlSteps(const EpisodeConfig& config);

class EnvBatch {
 public:
  EnvBatch(SystemPtr system, std::shared_ptr<BasinClassifier> basins, EpisodeConfig config, int n,
           IntegratorOptions integrator = {});

  int size() const { return n_; }
  int obs_dim() const { return od_; }
  const EpisodeConfig& config() const { return config_; }

  // Starts an episode in every environment: env i samples s0 from Rng(seeds[i])
  // and runs Phase 1.
  void Reset(std::span<const uint64_t> seeds);
  // Starts episodes in the listed environments only.
  void Reset(std::span<const int> envs, std::span<const uint64_t> seeds);
  // Starts an episode in env i from the given s0 = [x..., phi] and Phase 1
  // duration (>= 0); for tests and replays. Randomized: the system is drawn
  // from a fixed seed of env (as the sensor noise's stream).
  void ResetFrom(int env, std::span<const double> s0, double phase1_duration);

  // One control step in every environment that is not done (actions[i] is
  // ignored for done ones). Throws std::invalid_argument on a non-finite action.
  void Step(std::span<const double> actions);

  // Observation [x..., phi] of env i: the true state.
  std::span<const double> obs(int i) const { return {&obs_[i * od_], size_t(od_)}; }
  std::span<const double> observations() const { return obs_; }
  // What the policy sees: the observation with the perturbation's sensor
  // noise (the observation itself without it).
  std::span<const double> policy_obs(int i) const {
    return {&policy_observations()[i * od_], size_t(od_)};
  }
  std::span<const double> policy_observations() const {
    return config_.perturbation.obs_noise > 0.0 ? std::span<const double>(noisy_obs_)
                                                : std::span<const double>(obs_);
  }
  double reward(int i) const { return reward_[i]; }          // of the last step
  double applied_action(int i) const { return action_[i]; }  // projected, last step
  bool done(int i) const { return done_[i] != 0; }
  bool reached(int i) const { return reached_[i] != 0; }  // target basin reached
  int steps(int i) const { return steps_[i]; }            // control steps taken
  double episode_return(int i) const { return return_[i]; }
  double impulse(int i) const { return impulse_[i]; }  // sum |a| dt so far in Phase 2
  // The episode ended by leaving a state limit's box (a failure).
  bool limit_violated(int i) const { return violated_[i] != 0; }
  // The action step k of env i would apply for policy output u (the
  // projection; k = steps(i), the env's next step).
  double ProjectedAction(int i, double u) const;
  std::span<const double> initial_state(int i) const { return {&s0_[i * od_], size_t(od_)}; }
  double phase1_duration(int i) const { return t1_[i]; }
  const BatchIntegrator& integrator() const { return integrator_; }
  // Randomized episodes: the parameters env i's episode drew (empty
  // otherwise).
  const std::vector<Param>& drawn_params(int i) const;

 private:
  void RunPhase1(std::span<const int> envs);
  void SampleInitialStates(std::span<const int> envs, std::span<const uint64_t> seeds);
  // Whether the state x (Dim() values) is outside a state limit's box.
  bool OutsideLimits(const double* x) const;
  // The perturbation's state at an episode start of env e (noise stream from
  // seed, empty delay line) and the noisy observation of env e now.
  void StartPerturbation(int e, uint64_t seed);
  void ObserveWithNoise(int e);
  bool randomized() const { return config_.randomization.Any(); }
  // Draws env e's system for an episode with this seed.
  void Draw(int e, uint64_t seed);
  // The system env e runs on (its drawn one when randomized) and its omega.
  const DynamicalSystem& SystemOf(int e) const;
  // Advances env e's states (randomized: one env per call, its own
  // integrator; else the whole list in one batch).
  // A duration per state, or (durations empty) `duration` for all.
  void AdvanceEnvs(std::span<const int> envs, std::span<double> x, std::span<const double> phase,
                   std::span<const double> u, std::span<const double> durations,
                   double duration = 0.0);
  // Labels of the states next (one per env of envs): the drawn systems'
  // ground truth when randomized, else the batch's classifier.
  void ClassifyEnvs(std::span<const int> envs, std::span<const double> next, std::span<int> labels);

  SystemPtr system_;
  std::shared_ptr<BasinClassifier> basins_;
  EpisodeConfig config_;
  int n_, dim_, od_, max_steps_;
  Domain domain_;
  BatchIntegrator integrator_;
  std::vector<double> obs_, s0_, t1_, reward_, action_, return_, impulse_;
  std::vector<uint8_t> done_, reached_, violated_;
  std::vector<int> limit_index_;  // state index of each state limit
  std::vector<int> steps_;
  // Perturbation: the sensor noise's streams and the noisy observations, the
  // delay lines (action_delay chosen actions per env, oldest at delay_head_).
  std::vector<double> noise_sigma_;  // per state variable
  std::vector<Rng> noise_rng_;
  std::vector<double> noisy_obs_;
  std::vector<double> delay_line_;
  std::vector<int> delay_head_;
  // Randomization: each env's drawn system (its ground truth) and
  // integrator, for the episode it runs.
  std::vector<DrawnSystem> drawn_;
  std::vector<std::unique_ptr<BatchIntegrator>> env_integrator_;
  // Step's buffers, kept so that a step does not allocate them.
  std::vector<int> step_active_, step_labels_;
  std::vector<double> step_x_, step_phase_, step_u_, step_next_;
};

// One environment: the batch of size 1.
class Env {
 public:
  Env(SystemPtr system, std::shared_ptr<BasinClassifier> basins, EpisodeConfig config,
      IntegratorOptions integrator = {})
      : batch_(std::move(system), std::move(basins), std::move(config), 1, integrator) {}

  struct StepResult {
    std::vector<double> obs;
    double reward = 0.0;
    bool done = false;
    bool reached = false;
  };
  // Returns the observation at the start of Phase 2.
  std::vector<double> Reset(uint64_t seed);
  StepResult Step(double u);
  EnvBatch& batch() { return batch_; }

 private:
  EnvBatch batch_;
};

}  // namespace attractor
