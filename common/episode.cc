#include "common/episode.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/errors.h"
#include "common/rng.h"

namespace attractor {

void Validate(const Perturbation& p) {
  if (!std::isfinite(p.obs_noise) || p.obs_noise < 0.0)
    throw InputError("perturbation obs_noise must be a finite number >= 0");
  if (p.action_delay < 0 || p.action_delay > 1000)
    throw InputError("perturbation action_delay must be an integer in [0, 1000]");
  if (!std::isfinite(p.actuator_gain) || !(p.actuator_gain > 0.0))
    throw InputError("perturbation actuator_gain must be a finite number > 0");
}

void Validate(const EpisodeConfig& c, const DynamicalSystem& system,
              const AttractorSet& attractors) {
  auto finite_positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!finite_positive(c.bound)) throw InputError("episode bound F must be a finite number > 0");
  if (!finite_positive(c.dt))
    throw InputError("episode control step dt must be a finite number > 0");
  if (!std::isfinite(c.t1) || c.t1 < 0.0)
    throw InputError("episode t1 must be a finite number >= 0");
  if (!finite_positive(c.t2)) throw InputError("episode t2 must be a finite number > 0");
  if (!std::isfinite(c.success_reward)) throw InputError("episode success_reward must be finite");
  const int k = static_cast<int>(attractors.attractors.size());
  if (c.from < 0 || c.from >= k || c.to < 0 || c.to >= k)
    throw InputError("episode attractors out of range (known: " + attractors.Names() + ")");
  if (c.from == c.to) throw InputError("episode initial and target attractor are the same");
  if (c.max_sample_tries < 1) throw InputError("episode max_sample_tries must be >= 1");
  if (!c.domain.empty()) ValidateDomain(c.domain, system);
  if (!c.fixed_start.empty()) {
    if (static_cast<int>(c.fixed_start.size()) != system.ObsDim())
      throw InputError("episode fixed_start must have " + std::to_string(system.ObsDim()) +
                       " values");
    for (double v : c.fixed_start)
      if (!std::isfinite(v)) throw InputError("episode fixed_start must be finite");
  }
  Validate(c.constraints, system);
  Validate(c.perturbation);
  for (const ParamRange& r : c.randomization.ranges) {
    bool known = false;
    for (const Param& p : system.Params()) known = known || p.name == r.name;
    if (!known) throw InputError("episode randomize: unknown parameter '" + r.name + "'");
    if (!std::isfinite(r.lo) || !std::isfinite(r.hi) || r.lo > r.hi)
      throw InputError("episode randomize " + r.name + ": needs finite LO <= HI");
  }
  if (c.randomization.Any()) Validate(c.randomization.labeler);
}

int MaxControlSteps(const EpisodeConfig& c) {
  return std::max(1, static_cast<int>(std::ceil(c.t2 / c.dt - 1e-9)));
}

EnvBatch::EnvBatch(SystemPtr system, std::shared_ptr<BasinClassifier> basins, EpisodeConfig config,
                   int n, IntegratorOptions integrator)
    : system_(system),
      basins_(std::move(basins)),
      config_(std::move(config)),
      n_(n),
      dim_(system->Dim()),
      od_(system->ObsDim()),
      max_steps_(MaxControlSteps(config_)),
      integrator_(system, integrator) {
  if (n_ < 1) throw InputError("environment batch size must be >= 1");
  if (!basins_) throw std::invalid_argument("EnvBatch: no basin classifier");
  Validate(config_, *system_, basins_->attractors());
  domain_ = config_.domain.empty() ? system_->DefaultDomain() : config_.domain;
  const std::vector<std::string> vars = system_->Variables();
  for (const StateLimit& l : config_.constraints.state_limits)
    limit_index_.push_back(
        static_cast<int>(std::find(vars.begin(), vars.end(), l.name) - vars.begin()));
  obs_.assign(static_cast<size_t>(n_) * od_, 0.0);
  s0_ = obs_;
  t1_.assign(n_, 0.0);
  reward_.assign(n_, 0.0);
  action_.assign(n_, 0.0);
  return_.assign(n_, 0.0);
  impulse_.assign(n_, 0.0);
  done_.assign(n_, 1);
  reached_.assign(n_, 0);
  violated_.assign(n_, 0);
  steps_.assign(n_, 0);
  const Perturbation& p = config_.perturbation;
  if (p.obs_noise > 0.0) {
    for (int j = 0; j < dim_; ++j)
      noise_sigma_.push_back(p.obs_noise * (domain_[j].hi - domain_[j].lo));
    noise_rng_.assign(n_, Rng(0));
    noisy_obs_ = obs_;
  }
  delay_line_.assign(static_cast<size_t>(n_) * p.action_delay, 0.0);
  delay_head_.assign(n_, 0);
  if (randomized()) {
    drawn_.resize(n_);
    env_integrator_.resize(n_);
  }
}

const std::vector<Param>& EnvBatch::drawn_params(int i) const {
  static const std::vector<Param> kNone;
  return randomized() ? drawn_.at(i).params : kNone;
}

const DynamicalSystem& EnvBatch::SystemOf(int e) const {
  return randomized() && drawn_[e].system ? *drawn_[e].system : *system_;
}

void EnvBatch::AdvanceEnvs(std::span<const int> envs, std::span<double> x,
                           std::span<const double> phase, std::span<const double> u,
                           std::span<const double> durations, double duration) {
  if (!randomized()) {
    if (durations.empty())
      integrator_.Advance(x, phase, u, duration);
    else
      integrator_.Advance(x, phase, u, durations);
    return;
  }
  const size_t d = static_cast<size_t>(dim_);
  for (size_t k = 0; k < envs.size(); ++k) {
    BatchIntegrator& in = *env_integrator_[envs[k]];
    if (durations.empty())
      in.Advance(x.subspan(k * d, d), phase.subspan(k, 1), u.subspan(k, 1), duration);
    else
      in.Advance(x.subspan(k * d, d), phase.subspan(k, 1), u.subspan(k, 1),
                 durations.subspan(k, 1));
  }
}

void EnvBatch::ClassifyEnvs(std::span<const int> envs, std::span<const double> next,
                            std::span<int> labels) {
  if (!randomized()) return basins_->Classify(next, labels);
  const size_t od = static_cast<size_t>(od_);
  for (size_t k = 0; k < envs.size(); ++k)
    drawn_[envs[k]].truth->Classify(next.subspan(k * od, od), labels.subspan(k, 1));
}

void EnvBatch::Draw(int e, uint64_t seed) {
  drawn_[e] = MakeDrawnSystem(system_, basins_->attractors(), config_.randomization, seed);
  env_integrator_[e] = std::make_unique<BatchIntegrator>(drawn_[e].system, integrator_.options());
}

void EnvBatch::StartPerturbation(int e, uint64_t seed) {
  const Perturbation& p = config_.perturbation;
  if (p.obs_noise > 0.0) noise_rng_[e] = Rng(seed ^ 0x73656e736f72ULL);  // "sensor"
  std::fill_n(delay_line_.begin() + static_cast<ptrdiff_t>(e) * p.action_delay, p.action_delay,
              0.0);
  delay_head_[e] = 0;
}

void EnvBatch::ObserveWithNoise(int e) {
  if (!(config_.perturbation.obs_noise > 0.0)) return;
  for (int j = 0; j < od_; ++j) {
    const double v = obs_[e * od_ + j];
    noisy_obs_[e * od_ + j] = j < dim_ ? v + noise_sigma_[j] * noise_rng_[e].Normal() : v;
  }
}

void EnvBatch::Reset(std::span<const uint64_t> seeds) {
  std::vector<int> envs(n_);
  for (int i = 0; i < n_; ++i) envs[i] = i;
  Reset(envs, seeds);
}

void EnvBatch::Reset(std::span<const int> envs, std::span<const uint64_t> seeds) {
  if (envs.size() != seeds.size()) throw std::invalid_argument("EnvBatch::Reset: sizes differ");
  for (int e : envs)
    if (e < 0 || e >= n_) throw std::invalid_argument("EnvBatch::Reset: env out of range");
  if (randomized())
    for (size_t k = 0; k < envs.size(); ++k) Draw(envs[k], seeds[k]);
  SampleInitialStates(envs, seeds);
  for (size_t k = 0; k < envs.size(); ++k) StartPerturbation(envs[k], seeds[k]);
  RunPhase1(envs);
}

void EnvBatch::ResetFrom(int env, std::span<const double> s0, double phase1_duration) {
  if (env < 0 || env >= n_ || static_cast<int>(s0.size()) != od_ || !(phase1_duration >= 0.0) ||
      !std::isfinite(phase1_duration))
    throw std::invalid_argument("EnvBatch::ResetFrom: bad env, state or duration");
  for (double v : s0)
    if (!std::isfinite(v)) throw std::invalid_argument("EnvBatch::ResetFrom: non-finite state");
  std::copy(s0.begin(), s0.end(), &s0_[env * od_]);
  t1_[env] = phase1_duration;
  StartPerturbation(env, 0x7265706c6179ULL + static_cast<uint64_t>(env));  // "replay"
  if (randomized()) Draw(env, 0x7265706c6179ULL + static_cast<uint64_t>(env));
  const int e[1] = {env};
  RunPhase1(e);
}

// Rejection sampling, in rounds: each pending env proposes one state from its
// own stream, and all proposals are classified together.
void EnvBatch::SampleInitialStates(std::span<const int> envs, std::span<const uint64_t> seeds) {
  const int od = od_;
  std::vector<Rng> rngs;
  rngs.reserve(envs.size());
  for (size_t k = 0; k < envs.size(); ++k) {
    rngs.emplace_back(seeds[k]);
    t1_[envs[k]] = config_.t1 + rngs.back().Uniform(0.0, SystemOf(envs[k]).SamplingPeriod());
  }
  if (!config_.fixed_start.empty()) {
    for (int e : envs) std::copy_n(config_.fixed_start.data(), od, &s0_[e * od]);
    return;
  }
  std::vector<size_t> pending(envs.size());
  for (size_t k = 0; k < envs.size(); ++k) pending[k] = k;
  for (int round = 0; !pending.empty(); ++round) {
    if (round >= config_.max_sample_tries)
      throw std::runtime_error("no initial state in basin '" +
                               basins_->attractors().attractors[config_.from].name + "' after " +
                               std::to_string(config_.max_sample_tries) + " tries");
    std::vector<double> prop(pending.size() * od);
    for (size_t p = 0; p < pending.size(); ++p)
      for (int j = 0; j < od; ++j)
        prop[p * od + j] = rngs[pending[p]].Uniform(domain_[j].lo, domain_[j].hi);
    std::vector<int> labels(pending.size()), who(pending.size());
    for (size_t p = 0; p < pending.size(); ++p) who[p] = envs[pending[p]];
    ClassifyEnvs(who, prop, labels);
    std::vector<size_t> still;
    for (size_t p = 0; p < pending.size(); ++p) {
      if (labels[p] == config_.from)
        std::copy_n(&prop[p * od], od, &s0_[envs[pending[p]] * od]);
      else
        still.push_back(pending[p]);
    }
    pending = std::move(still);
  }
}

void EnvBatch::RunPhase1(std::span<const int> envs) {
  const int od = od_;
  const size_t m = envs.size();
  std::vector<double> x(m * dim_), phase(m), u(m, 0.0), d(m);
  for (size_t k = 0; k < m; ++k) {
    const int e = envs[k];
    std::copy_n(&s0_[e * od], dim_, &x[k * dim_]);
    phase[k] = ObsPhase(*system_, &s0_[e * od]);
    d[k] = t1_[e];
  }
  AdvanceEnvs(envs, x, phase, u, d);
  for (size_t k = 0; k < m; ++k) {
    const int e = envs[k];
    std::copy_n(&x[k * dim_], dim_, &obs_[e * od]);
    if (od > dim_)
      obs_[e * od + dim_] = AdvancePhase(phase[k], SystemOf(e).ForcingFrequency(), d[k]);
    reward_[e] = action_[e] = return_[e] = impulse_[e] = 0.0;
    done_[e] = reached_[e] = violated_[e] = 0;
    steps_[e] = 0;
    ObserveWithNoise(e);
  }
}

void EnvBatch::Step(std::span<const double> actions) {
  if (static_cast<int>(actions.size()) != n_)
    throw std::invalid_argument("EnvBatch::Step: one action per environment expected");
  const int od = od_;
  std::vector<int>& active = step_active_;
  active.clear();
  for (int i = 0; i < n_; ++i)
    if (!done_[i]) {
      if (!std::isfinite(actions[i]))
        throw std::invalid_argument("EnvBatch::Step: non-finite action for env " +
                                    std::to_string(i));
      active.push_back(i);
    }
  if (active.empty()) return;
  const size_t m = active.size();
  std::vector<double>&x = step_x_, &phase = step_phase_, &u = step_u_;
  x.resize(m * dim_);
  phase.resize(m);
  u.resize(m);
  const Perturbation& p = config_.perturbation;
  for (size_t k = 0; k < m; ++k) {
    const int e = active[k];
    std::copy_n(&obs_[e * od], dim_, &x[k * dim_]);
    phase[k] = ObsPhase(*system_, &obs_[e * od]);
    double chosen = actions[e];
    if (p.action_delay > 0) {  // apply the oldest chosen action, queue this one
      double& slot = delay_line_[static_cast<size_t>(e) * p.action_delay + delay_head_[e]];
      std::swap(chosen, slot);
      delay_head_[e] = (delay_head_[e] + 1) % p.action_delay;
    }
    u[k] = ProjectedAction(e, chosen);
  }
  if (p.actuator_gain != 1.0) {
    std::vector<double> plant(u);
    for (double& v : plant) v *= p.actuator_gain;
    AdvanceEnvs(active, x, phase, plant, {}, config_.dt);
  } else {
    AdvanceEnvs(active, x, phase, u, {}, config_.dt);
  }
  std::vector<double>& next = step_next_;
  next.resize(m * od);
  for (size_t k = 0; k < m; ++k) {
    std::copy_n(&x[k * dim_], dim_, &next[k * od]);
    if (od > dim_)
      next[k * od + dim_] =
          AdvancePhase(phase[k], SystemOf(active[k]).ForcingFrequency(), config_.dt);
  }
  std::vector<int>& labels = step_labels_;
  labels.resize(m);
  ClassifyEnvs(active, next, labels);
  for (size_t k = 0; k < m; ++k) {
    const int e = active[k];
    std::copy_n(&next[k * od], od, &obs_[e * od]);
    // Leaving a state limit's box fails the episode, even in the target basin.
    const bool outside = OutsideLimits(&next[k * od]);
    const bool in_target = labels[k] == config_.to && !outside;
    action_[e] = u[k];
    impulse_[e] += std::abs(u[k]) * config_.dt;
    reward_[e] = -std::abs(u[k]) * config_.dt + (in_target ? config_.success_reward : 0.0) -
                 (outside ? config_.constraints.limit_penalty : 0.0);
    return_[e] += reward_[e];
    ++steps_[e];
    reached_[e] = in_target;
    violated_[e] = outside;
    done_[e] = in_target || outside || steps_[e] >= max_steps_;
    ObserveWithNoise(e);
  }
}

double EnvBatch::ProjectedAction(int i, double u) const {
  const Constraints& c = config_.constraints;
  const double fe = EffectiveBound(c, config_.bound, steps_[i], config_.dt);
  const double m = c.impulse_budget ? BudgetMagnitude(*c.impulse_budget - impulse_[i],
                                                      *c.impulse_budget, config_.dt, c.slew_limit)
                                    : std::numeric_limits<double>::infinity();
  return ProjectAction(u, FeasibleInterval(fe, action_[i], c.slew_limit, m));
}

bool EnvBatch::OutsideLimits(const double* x) const {
  const auto& limits = config_.constraints.state_limits;
  for (size_t j = 0; j < limits.size(); ++j) {
    const double v = x[limit_index_[j]];
    if (!(v >= limits[j].lo && v <= limits[j].hi)) return true;
  }
  return false;
}

std::vector<double> Env::Reset(uint64_t seed) {
  const uint64_t s[1] = {seed};
  batch_.Reset(s);
  auto o = batch_.obs(0);
  return {o.begin(), o.end()};
}

Env::StepResult Env::Step(double u) {
  const double a[1] = {u};
  batch_.Step(a);
  auto o = batch_.obs(0);
  return {{o.begin(), o.end()}, batch_.reward(0), batch_.done(0), batch_.reached(0)};
}

}  // namespace attractor
