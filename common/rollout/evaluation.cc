#include "common/rollout/evaluation.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/errors.h"
#include "common/rollout/rollout.h"

namespace attractor {

void Validate(const EvalConfig& config) {
  if (config.rollouts < 1 || config.rollouts > kMaxEvalRollouts)
    throw InputError("--eval-rollouts must be in [1, " + std::to_string(kMaxEvalRollouts) +
                     "], got " + std::to_string(config.rollouts));
}

EvalResult Evaluate(const Policy& policy, SystemPtr system,
                    std::shared_ptr<BasinClassifier> reward_basins, GroundTruthLabeler& truth,
                    const EpisodeConfig& episode, const EvalConfig& config,
                    IntegratorOptions integrator) {
  const Policy* one[1] = {&policy};
  return EvaluateAll(one, std::move(system), std::move(reward_basins), truth, episode, config,
                     std::move(integrator))
      .front();
}

std::vector<EvalResult> EvaluateAll(std::span<const Policy* const> policies, SystemPtr system,
                                    std::shared_ptr<BasinClassifier> reward_basins,
                                    GroundTruthLabeler& truth, const EpisodeConfig& episode,
                                    const EvalConfig& config, IntegratorOptions integrator) {
  Validate(config);
  if (policies.empty()) throw std::invalid_argument("EvaluateAll: no policy");
  const int per = config.rollouts;
  RolloutConfig rc;
  rc.envs = per * static_cast<int>(policies.size());
  rc.noise.kind = "none";
  rc.seed = config.seed;
  rc.seed_streams = per;  // every policy from the same initial states
  // Policies are evaluated on the nominal system (DESIGN.md §2): a
  // randomized training episode's ranges do not apply here.
  EpisodeConfig nominal = episode;
  nominal.randomization = {};
  RolloutWorker worker(system, reward_basins, nominal, rc, integrator);
  const auto trajectories = worker.RunEpisodes(policies, 0);

  // Ground truth for the episodes the classifier counted as successes.
  std::vector<double> finals;
  std::vector<int> reached;
  for (size_t i = 0; i < trajectories.size(); ++i)
    if (trajectories[i].reached_target()) {
      reached.push_back(static_cast<int>(i));
      finals.insert(finals.end(), trajectories[i].final_observation().begin(),
                    trajectories[i].final_observation().end());
    }
  std::vector<int> labels(reached.size());
  if (!reached.empty()) truth.Classify(finals, labels);

  // The state index of each limited variable.
  const std::vector<std::string> vars = system->Variables();
  std::vector<int> limited;
  std::vector<std::string> limited_names;
  for (const StateLimit& l : episode.constraints.state_limits) {
    limited_names.push_back(l.name);
    limited.push_back(static_cast<int>(std::find(vars.begin(), vars.end(), l.name) - vars.begin()));
  }
  const int target = config.verify_target == -1 ? episode.to : config.verify_target;
  std::vector<EvalResult> results(policies.size());
  size_t next_reached = 0;
  for (size_t p = 0; p < policies.size(); ++p) {
    EvalResult& r = results[p];
    r.rollouts = per;
    r.limited_variables = limited_names;
    r.max_abs.assign(limited.size(), 0.0);
    auto track = [&](const google::protobuf::RepeatedField<double>& obs) {
      for (size_t j = 0; j < limited.size(); ++j)
        r.max_abs[j] = std::max(r.max_abs[j], std::abs(obs.Get(limited[j])));
    };
    double sum = 0.0, sum2 = 0.0;
    int violated = 0, successes = 0, verified = 0;
    const size_t first = p * per, end = first + per;
    for (size_t i = first; i < end; ++i) {
      const pb::Trajectory& t = trajectories[i];
      sum += t.total_reward();
      sum2 += t.total_reward() * t.total_reward();
      r.mean_control_time += t.steps_size() * episode.dt;
      double impulse = 0.0;
      for (const auto& s : t.steps()) {
        r.mean_impulse += std::abs(s.action()) * episode.dt;  // one running sum, as always
        impulse += std::abs(s.action()) * episode.dt;
        track(s.observation());
      }
      track(t.final_observation());
      r.max_impulse = std::max(r.max_impulse, impulse);
      violated += t.limit_violated();
      r.env_steps += t.steps_size();
    }
    for (; next_reached < reached.size() && static_cast<size_t>(reached[next_reached]) < end;
         ++next_reached) {
      ++successes;
      verified += labels[next_reached] == target;
    }
    const double n = per;
    r.success = successes / n;
    r.verified_success = verified / n;
    r.mean_return = sum / n;
    r.std_return = std::sqrt(std::max(0.0, sum2 / n - r.mean_return * r.mean_return));
    r.mean_control_time /= n;
    r.mean_impulse /= n;
    r.limit_violation_fraction = violated / n;
    r.example = trajectories[first];
  }
  return results;
}

}  // namespace attractor
