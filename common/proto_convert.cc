#include "common/proto_convert.h"

#include <algorithm>
#include <cmath>

#include "common/errors.h"
#include "common/system_file.h"
#include "common/systems.h"

namespace attractor {

pb::SystemSpec ToProto(const DynamicalSystem& system, const Domain& domain) {
  pb::SystemSpec s;
  s.set_name(system.Name());
  s.set_schema_version(kSystemSpecSchema);
  s.set_definition(system.Definition());
  for (const auto& p : system.Params()) {
    auto* q = s.add_params();
    q->set_name(p.name);
    q->set_value(p.value);
  }
  for (const auto& iv : domain) {
    auto* q = s.add_domain();
    q->set_name(iv.name);
    q->set_lo(iv.lo);
    q->set_hi(iv.hi);
    q->set_periodic(iv.periodic);
  }
  return s;
}

SystemPtr SystemFromProto(const pb::SystemSpec& spec, Domain* domain) {
  if (spec.schema_version() != kSystemSpecSchema)
    throw InputError("system spec has schema version " + std::to_string(spec.schema_version()) +
                     ", this build reads " + std::to_string(kSystemSpecSchema));
  std::map<std::string, double> params;
  for (const auto& p : spec.params()) params[p.name()] = p.value();
  SystemPtr sys;
  if (spec.definition().empty()) {
    sys = MakeSystem(spec.name(), params);
  } else {
    sys = SystemFromDefinition(spec.definition(), params);
    if (sys->Name() != spec.name())
      throw InputError("system spec '" + spec.name() + "' carries the definition of '" +
                       sys->Name() + "'");
  }
  Domain d;
  for (const auto& iv : spec.domain()) d.push_back({iv.name(), iv.lo(), iv.hi(), iv.periodic()});
  if (!d.empty()) ValidateDomain(d, *sys);
  if (domain) *domain = d.empty() ? sys->DefaultDomain() : d;
  return sys;
}

void CheckSameSystem(const pb::SystemSpec& expected, const pb::SystemSpec& got) {
  if (expected.name() != got.name())
    throw InputError("made for system '" + got.name() + "', expected '" + expected.name() + "'");
  if (expected.params_size() != got.params_size())
    throw InputError("made for " + std::to_string(got.params_size()) + " parameters of '" +
                     got.name() + "', expected " + std::to_string(expected.params_size()));
  for (int i = 0; i < expected.params_size(); ++i) {
    const auto &e = expected.params(i), &g = got.params(i);
    if (e.name() != g.name() || e.value() != g.value())
      throw InputError("made for " + g.name() + "=" + std::to_string(g.value()) + ", expected " +
                       e.name() + "=" + std::to_string(e.value()));
  }
  if (expected.definition() != got.definition())
    throw InputError("made for another system definition (equations differ) of '" + got.name() +
                     "'");
}

pb::EpisodeConfig ToProto(const EpisodeConfig& c, const AttractorSet& attractors) {
  pb::EpisodeConfig e;
  e.set_bound(c.bound);
  e.set_dt(c.dt);
  e.set_t1(c.t1);
  e.set_t2(c.t2);
  e.set_success_reward(c.success_reward);
  e.set_from_attractor(attractors.attractors.at(c.from).name);
  e.set_to_attractor(attractors.attractors.at(c.to).name);
  e.set_reward(c.reward);
  const Constraints& k = c.constraints;
  if (k.impulse_budget) e.set_impulse_budget(*k.impulse_budget);
  if (k.slew_limit) e.set_slew_limit(*k.slew_limit);
  for (const StateLimit& l : k.state_limits) {
    auto* q = e.add_state_limits();
    q->set_name(l.name);
    q->set_lo(l.lo);
    q->set_hi(l.hi);
  }
  if (!k.state_limits.empty()) e.set_limit_penalty(k.limit_penalty);
  for (const BoundStep& b : k.bound_schedule) {
    auto* q = e.add_bound_schedule();
    q->set_time(b.time);
    q->set_bound(b.bound);
  }
  for (const ParamRange& r : c.randomization.ranges) {
    auto* q = e.add_randomize();
    q->set_name(r.name);
    q->set_lo(r.lo);
    q->set_hi(r.hi);
  }
  return e;
}

EpisodeConfig FromProto(const pb::EpisodeConfig& e, const AttractorSet& attractors,
                        const Domain& domain) {
  EpisodeConfig c;
  c.bound = e.bound();
  c.dt = e.dt();
  c.t1 = e.t1();
  c.t2 = e.t2();
  c.success_reward = e.success_reward();
  c.from = attractors.Find(e.from_attractor());
  c.to = attractors.Find(e.to_attractor());
  c.reward = e.reward();
  c.domain = domain;
  c.constraints = ConstraintsFromProto(e);
  c.randomization.ranges = RangesFromProto(e);
  if (c.from < 0 || c.to < 0)
    throw InputError("episode for attractors " + e.from_attractor() + "->" + e.to_attractor() +
                     " unknown to this basin model (known: " + attractors.Names() + ")");
  return c;
}

Constraints ConstraintsFromProto(const pb::EpisodeConfig& e) {
  Constraints k;
  if (e.has_impulse_budget()) k.impulse_budget = e.impulse_budget();
  if (e.has_slew_limit()) k.slew_limit = e.slew_limit();
  for (const auto& l : e.state_limits()) k.state_limits.push_back({l.name(), l.lo(), l.hi()});
  if (e.has_limit_penalty()) k.limit_penalty = e.limit_penalty();
  for (const auto& b : e.bound_schedule()) k.bound_schedule.push_back({b.time(), b.bound()});
  return k;
}

std::vector<ParamRange> RangesFromProto(const pb::EpisodeConfig& e) {
  std::vector<ParamRange> out;
  for (const auto& r : e.randomize()) out.push_back({r.name(), r.lo(), r.hi()});
  return out;
}

bool SameRandomization(const pb::EpisodeConfig& a, const pb::EpisodeConfig& b) {
  return RangesFromProto(a) == RangesFromProto(b);
}

bool SameConstraints(const pb::EpisodeConfig& a, const pb::EpisodeConfig& b) {
  auto limits_equal = [](const pb::StateLimit& x, const pb::StateLimit& y) {
    return x.name() == y.name() && x.lo() == y.lo() && x.hi() == y.hi();
  };
  auto steps_equal = [](const pb::BoundStep& x, const pb::BoundStep& y) {
    return x.time() == y.time() && x.bound() == y.bound();
  };
  return a.has_impulse_budget() == b.has_impulse_budget() &&
         a.impulse_budget() == b.impulse_budget() && a.has_slew_limit() == b.has_slew_limit() &&
         a.slew_limit() == b.slew_limit() && a.has_limit_penalty() == b.has_limit_penalty() &&
         a.limit_penalty() == b.limit_penalty() &&
         std::equal(a.state_limits().begin(), a.state_limits().end(), b.state_limits().begin(),
                    b.state_limits().end(), limits_equal) &&
         std::equal(a.bound_schedule().begin(), a.bound_schedule().end(),
                    b.bound_schedule().begin(), b.bound_schedule().end(), steps_equal);
}

TrajectoryRecorder::TrajectoryRecorder(const pb::SystemSpec& system,
                                       const pb::EpisodeConfig& episode)
    : system_(system), episode_(episode) {}

void TrajectoryRecorder::Begin(const EnvBatch& envs, int i, uint64_t seed) {
  t_.Clear();
  *t_.mutable_system() = system_;
  *t_.mutable_episode() = episode_;
  t_.set_seed(seed);
  for (double v : envs.initial_state(i)) t_.add_initial_state(v);
  t_.set_phase1_duration(envs.phase1_duration(i));
  for (const Param& p : envs.drawn_params(i)) {
    auto* q = t_.add_drawn_params();
    q->set_name(p.name);
    q->set_value(p.value);
  }
}

void TrajectoryRecorder::Add(std::span<const double> observation, const EnvBatch& envs, int i,
                             double unclipped) {
  auto* s = t_.add_steps();
  s->mutable_observation()->Add(observation.begin(), observation.end());  // one allocation
  s->set_action(envs.applied_action(i));
  if (std::isfinite(unclipped)) s->set_unclipped_action(unclipped);
  s->set_reward(envs.reward(i));
}

pb::Trajectory TrajectoryRecorder::End(const EnvBatch& envs, int i) {
  for (double v : envs.obs(i)) t_.add_final_observation(v);
  t_.set_reached_target(envs.reached(i));
  t_.set_total_reward(envs.episode_return(i));
  t_.set_impulse(envs.impulse(i));
  t_.set_limit_violated(envs.limit_violated(i));
  pb::Trajectory out = std::move(t_);
  t_.Clear();
  return out;
}

pb::NoiseSpec ToProto(const NoiseConfig& noise) {
  pb::NoiseSpec p;
  p.set_kind(noise.kind);
  p.set_theta(noise.theta);
  p.set_sigma(noise.sigma);
  return p;
}

NoiseConfig NoiseFromProto(const pb::NoiseSpec& noise) {
  NoiseConfig c;
  c.kind = noise.kind();
  c.theta = noise.theta();
  c.sigma = noise.sigma();
  return c;
}

}  // namespace attractor
