#include "common/rollout/rollout.h"

#include <algorithm>
#include <stdexcept>

namespace attractor {

RolloutWorker::RolloutWorker(SystemPtr system, std::shared_ptr<BasinClassifier> reward_basins,
                             EpisodeConfig episode, RolloutConfig config,
                             IntegratorOptions integrator)
    : config_(config),
      envs_(system, reward_basins, episode, config.envs, integrator),
      recorder_template_(
          ToProto(*system, episode.domain.empty() ? system->DefaultDomain() : episode.domain),
          ToProto(episode, reward_basins->attractors())) {
  Validate(config_.noise, *system);
  if (config_.noise.kind == "forcing")
    config_.noise.phase_step = system->ForcingFrequency() * episode.dt;
  for (int i = 0; i < config_.envs; ++i) {
    const int stream = config_.seed_streams > 0 ? i % config_.seed_streams : i;
    seed_streams_.emplace_back(EpisodeSeedStream(config_.seed, stream));
    noise_.emplace_back(config_.noise, 0);
  }
  recorders_.assign(config_.envs, recorder_template_);
  episode_seed_.assign(config_.envs, 0);
  started_.assign(config_.envs, 0);
}

void RolloutWorker::StartEpisodes(std::span<const int> envs) {
  std::vector<uint64_t> seeds;
  for (int i : envs) {
    episode_seed_[i] = seed_streams_[i].NextU64();
    seeds.push_back(episode_seed_[i]);
    // The noise process restarts with the episode, from the episode's seed.
    noise_[i] = ExplorationNoise(config_.noise, episode_seed_[i] ^ 0x6e6f697365ULL);
  }
  envs_.Reset(envs, seeds);
  for (int i : envs) {
    if (!spent_.empty()) {
      recorders_[i].Reuse(std::move(spent_.back()));
      spent_.pop_back();
    }
    recorders_[i].Begin(envs_, i, episode_seed_[i]);
    started_[i] = 1;
  }
}

std::vector<std::pair<int, pb::Trajectory>> RolloutWorker::StepActive(
    std::span<const Policy* const> policies, uint64_t policy_version,
    std::vector<Transition>* transitions) {
  const int n = envs_.size(), od = envs_.obs_dim();
  const double bound = envs_.config().bound;
  std::vector<double>&actions = actions_, &unclipped = unclipped_, &before = before_, &pi = pi_;
  std::vector<int>& active = active_;
  actions.assign(n, 0.0);
  unclipped.assign(n, 0.0);
  // What the active environments' policy sees (with the episode's sensor
  // noise, if any), env order: the policy acts on them only (a CEM batch's
  // tail has few).
  const std::span<const double> seen = envs_.policy_observations();
  active.clear();
  before.clear();
  for (int i = 0; i < n; ++i)
    if (!envs_.done(i)) {
      active.push_back(i);
      before.insert(before.end(), seen.begin() + i * od, seen.begin() + (i + 1) * od);
    }
  pi.resize(active.size());
  // active is in env order: each block's envs are one run of it.
  const int block = n / static_cast<int>(policies.size());
  for (size_t k0 = 0, k1 = 0; k0 < active.size(); k0 = k1) {
    const int p = active[k0] / block;
    while (k1 < active.size() && active[k1] / block == p) ++k1;
    policies[p]->Act(std::span<const double>(before).subspan(k0 * od, (k1 - k0) * od), od,
                     std::span<double>(pi).subspan(k0, k1 - k0));
  }
  for (size_t k = 0; k < active.size(); ++k) {
    const int i = active[k];
    unclipped[i] = bound * (pi[k] + noise_[i].Next());
    actions[i] = std::clamp(unclipped[i], -bound, bound);
  }
  envs_.Step(actions);
  std::vector<std::pair<int, pb::Trajectory>> finished;
  for (size_t k = 0; k < active.size(); ++k) {
    const int i = active[k];
    ++env_steps_;
    const std::span<const double> s(&before[k * od], od);
    recorders_[i].Add(s, envs_, i, unclipped[i]);
    if (transitions) {
      Transition t;
      t.obs.assign(s.begin(), s.end());
      t.action = envs_.applied_action(i) / bound;
      t.reward = envs_.reward(i);
      t.next_obs.assign(envs_.policy_obs(i).begin(), envs_.policy_obs(i).end());
      t.terminal = envs_.reached(i) || envs_.limit_violated(i);
      transitions->push_back(std::move(t));
    }
    if (envs_.done(i)) {
      pb::Trajectory traj = recorders_[i].End(envs_, i);
      traj.set_policy_version(policy_version);
      traj.set_actor_id(config_.actor_id);
      finished.emplace_back(i, std::move(traj));
      started_[i] = 0;
    }
  }
  return finished;
}

std::vector<pb::Trajectory> RolloutWorker::RunEpisodes(const Policy& policy,
                                                       uint64_t policy_version) {
  const Policy* one[1] = {&policy};
  return RunEpisodes(one, policy_version);
}

std::vector<pb::Trajectory> RolloutWorker::RunEpisodes(std::span<const Policy* const> policies,
                                                       uint64_t policy_version) {
  if (policies.empty() || config_.envs % static_cast<int>(policies.size()) != 0)
    throw std::invalid_argument(
        "RolloutWorker::RunEpisodes: envs must split evenly over the policies");
  std::vector<int> all(config_.envs);
  for (int i = 0; i < config_.envs; ++i) all[i] = i;
  StartEpisodes(all);
  std::vector<pb::Trajectory> out(config_.envs);
  int remaining = config_.envs;
  while (remaining > 0) {
    for (auto& [i, t] : StepActive(policies, policy_version, nullptr)) {
      out[i] = std::move(t);
      --remaining;
    }
  }
  return out;
}

std::vector<pb::Trajectory> RolloutWorker::Step(const Policy& policy, uint64_t policy_version,
                                                std::vector<Transition>* transitions) {
  std::vector<int> idle;
  for (int i = 0; i < config_.envs; ++i)
    if (!started_[i]) idle.push_back(i);
  if (!idle.empty()) StartEpisodes(idle);
  std::vector<pb::Trajectory> out;
  const Policy* one[1] = {&policy};
  for (auto& [i, t] : StepActive(one, policy_version, transitions)) out.push_back(std::move(t));
  return out;
}

void RolloutWorker::Recycle(std::vector<pb::Trajectory>&& spent) {
  for (auto& t : spent) {
    if (spent_.size() >= static_cast<size_t>(config_.envs)) break;
    spent_.push_back(std::move(t));
  }
  spent.clear();
}

std::vector<Transition> ToTransitions(const pb::Trajectory& t) {
  std::vector<Transition> out(t.steps_size());
  const double bound = t.episode().bound();
  for (int k = 0; k < t.steps_size(); ++k) {
    const pb::Step& s = t.steps(k);
    Transition& tr = out[k];
    tr.obs.assign(s.observation().begin(), s.observation().end());
    tr.action = bound > 0.0 ? s.action() / bound : 0.0;
    tr.reward = s.reward();
    const auto& next =
        k + 1 < t.steps_size() ? t.steps(k + 1).observation() : t.final_observation();
    tr.next_obs.assign(next.begin(), next.end());
    tr.terminal = k + 1 == t.steps_size() && (t.reached_target() || t.limit_violated());
  }
  return out;
}

}  // namespace attractor
