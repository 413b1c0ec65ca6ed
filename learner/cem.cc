#include "learner/cem.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/constraints.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/randomization.h"

namespace attractor::learner {

void Validate(const CemOptions& o) {
  if (o.trajectories < 1 || o.trajectories > kMaxCemTrajectories)
    throw InputError("--cem-trajectories (per episode) must be in [1, " +
                     std::to_string(kMaxCemTrajectories) + "], got " +
                     std::to_string(o.trajectories));
  if (!(o.elite_fraction > 0.0 && o.elite_fraction <= 1.0))
    throw InputError("cem elite_fraction must be in (0, 1]");
  if (o.fit.epochs < 1) throw InputError("cem fit epochs must be >= 1");
  if (o.archive_episodes < 1) throw InputError("cem archive_episodes must be >= 1");
  if (o.target != "unclipped" && o.target != "clipped" && o.target != "action")
    throw InputError(
        "cem target must be 'unclipped' or 'clipped' ('action' is the old name of "
        "clipped), not '" +
        o.target + "'");
  if (o.elite != "pairs" && o.elite != "trajectories")
    throw InputError("cem elite must be 'pairs' or 'trajectories', not '" + o.elite + "'");
  if (!std::isfinite(o.rho)) throw InputError("cem rho must be a finite number");
  if (o.adam != "carry" && o.adam != "restart")
    throw InputError("cem adam must be 'carry' or 'restart', not '" + o.adam + "'");
  if (o.no_success != "skip" && o.no_success != "fit")
    throw InputError("cem no_success must be 'skip' or 'fit', not '" + o.no_success + "'");
  if (o.start != "basin" && o.start != "attractor")
    throw InputError("cem start must be 'basin' or 'attractor', not '" + o.start + "'");
  if (o.fit.minibatch < 1) throw InputError("cem fit minibatch must be >= 1");
  if (!(o.lr > 0.0) || !std::isfinite(o.lr)) throw InputError("cem learning rate must be > 0");
}

std::string CheckTrajectory(const pb::Trajectory& t, int obs_dim) {
  const double bound = t.episode().bound();
  if (!(bound > 0.0) || !std::isfinite(bound)) return "bad bound";
  if (t.steps_size() == 0) return "no steps";
  for (const auto& s : t.steps()) {
    if (s.observation_size() != obs_dim) return "observation size";
    for (double v : s.observation())
      if (!std::isfinite(v)) return "non-finite observation";
    if (!std::isfinite(s.action()) || !std::isfinite(s.reward()))
      return "non-finite action or reward";
    if (std::abs(s.action()) > bound * (1 + 1e-12)) return "action beyond the bound";
    if (s.has_unclipped_action() && !std::isfinite(s.unclipped_action()))
      return "non-finite unclipped action";
  }
  // The constraints the episode carries (common/constraints.h), with room
  // for rounding.
  const auto& e = t.episode();
  double impulse = 0.0, previous = 0.0;
  for (const auto& s : t.steps()) {
    impulse += std::abs(s.action()) * e.dt();
    if (e.has_impulse_budget() && impulse > e.impulse_budget() * (1 + 1e-9))
      return "impulse beyond the budget";
    if (e.has_slew_limit() && std::abs(s.action() - previous) > e.slew_limit() * (1 + 1e-9))
      return "action change beyond the slew limit";
    previous = s.action();
  }
  if (!std::isfinite(t.total_reward())) return "non-finite return";
  if (t.final_observation_size() != obs_dim) return "final observation size";
  for (double v : t.final_observation())
    if (!std::isfinite(v)) return "non-finite final observation";
  return "";
}

std::string CheckRewards(const pb::Trajectory& t, BasinClassifier& reward_classifier, int target,
                         const NominalSystem* nominal) {
  const auto& e = t.episode();
  const double penalty = e.has_limit_penalty() ? e.limit_penalty() : Constraints{}.limit_penalty;
  auto same = [](double got, double want) {
    return std::abs(got - want) <= 1e-9 * std::max(1.0, std::abs(want));
  };
  if (t.reached_target() && t.limit_violated()) return "reached the target and left a limit";
  double total = 0.0;
  const int n = t.steps_size();
  for (int k = 0; k < n; ++k) {
    const pb::Step& s = t.steps(k);
    double want = -std::abs(s.action()) * e.dt();
    if (k + 1 == n && t.reached_target()) want += e.success_reward();
    if (k + 1 == n && t.limit_violated()) want -= penalty;
    if (!same(s.reward(), want))
      return "reward of step " + std::to_string(k) + " is not what the episode pays";
    total += s.reward();
  }
  if (!same(t.total_reward(), total)) return "return is not the sum of the rewards";
  const std::vector<ParamRange> ranges = RangesFromProto(e);
  if (ranges.empty() && t.drawn_params_size() > 0) return "drawn parameters without randomization";
  std::vector<Param> drawn;
  if (!ranges.empty()) {
    if (!nominal) return "randomized trajectory, this learner does not randomize";
    drawn = DrawParams(ranges, t.seed());
    bool same = t.drawn_params_size() == static_cast<int>(drawn.size());
    for (int i = 0; same && i < t.drawn_params_size(); ++i)
      same =
          t.drawn_params(i).name() == drawn[i].name && t.drawn_params(i).value() == drawn[i].value;
    if (!same) return "drawn parameters are not the draw of its seed";
  }
  if (t.reached_target() && !ranges.empty()) {
    if (target == kUndecided) return "unknown target attractor '" + e.to_attractor() + "'";
    int label = kUndecided;
    try {
      const DrawnSystem d =
          MakeDrawnSystem(nominal->system, nominal->attractors, nominal->labeler, drawn);
      d.truth->Classify(
          std::span<const double>(t.final_observation().data(), t.final_observation_size()),
          std::span<int>(&label, 1));
    } catch (const std::exception& x) {
      return std::string("drawn system: ") + x.what();
    }
    if (label != target)
      return "claims the target basin, the drawn system's ground truth disagrees";
  } else if (t.reached_target()) {
    if (target == kUndecided) return "unknown target attractor '" + e.to_attractor() + "'";
    int label = kUndecided;
    reward_classifier.Classify(
        std::span<const double>(t.final_observation().data(), t.final_observation_size()),
        std::span<int>(&label, 1));
    if (label != target) return "claims the target basin, the learner's classifier disagrees";
  }
  return "";
}

double CemTarget(const pb::Step& step, double bound, const std::string& target) {
  if (target == "unclipped" && step.has_unclipped_action()) return step.unclipped_action() / bound;
  return step.action() / bound;
}

std::vector<size_t> SelectElite(const std::vector<EliteCandidate>& candidates,
                                const std::string& elite, double fraction, double rho) {
  auto keep = [fraction](size_t n) {
    return std::min(
        n, std::max<size_t>(1, static_cast<size_t>(std::ceil(fraction * static_cast<double>(n)))));
  };
  std::vector<size_t> order(candidates.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  // Stable: ties keep arrival order.
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return candidates[a].ret > candidates[b].ret; });
  if (elite == "pairs") {
    order.resize(candidates.empty() ? 0 : keep(candidates.size()));
    return order;
  }
  // Trajectories above rho, ranked by return (first arrival on ties).
  std::vector<int64_t> ranked;
  for (size_t i : order)
    if (candidates[i].ret > rho &&
        std::find(ranked.begin(), ranked.end(), candidates[i].trajectory) == ranked.end())
      ranked.push_back(candidates[i].trajectory);
  if (ranked.empty()) return {};
  ranked.resize(keep(ranked.size()));
  std::vector<size_t> out;
  for (size_t i : order)
    if (std::find(ranked.begin(), ranked.end(), candidates[i].trajectory) != ranked.end())
      out.push_back(i);
  return out;
}

CemLearner::CemLearner(const CemOptions& options, ObservationScaler scaler)
    : options_(options),
      scaler_(std::move(scaler)),
      policy_(CemPolicySizes(scaler_.dim()), Activation::kTanh),
      adam_(0, AdamOptions{.lr = options.lr}),
      rng_(options.seed ^ 0x63656dULL) {
  Validate(options_);
  policy_.Init(options_.seed);
  adam_ = Adam(policy_.num_params(), AdamOptions{.lr = options_.lr});
}

void CemLearner::RestartOptimizer() {
  adam_ = Adam(policy_.num_params(), AdamOptions{.lr = options_.lr});
}

CemEpisodeResult CemLearner::Learn(const std::vector<pb::Trajectory>& trajectories) {
  CemEpisodeResult r;
  std::vector<Pair> episode, failed;  // failed: for no_success "fit"
  auto pairs_of = [&](const pb::Trajectory& t, std::vector<Pair>* out) {
    const int64_t id = next_trajectory_++;
    for (const auto& s : t.steps()) {
      Pair p{t.total_reward(), id, std::vector<Scalar>(static_cast<size_t>(scaler_.dim())),
             static_cast<Scalar>(CemTarget(s, t.episode().bound(), options_.target))};
      scaler_.Scale(std::span<const double>(s.observation().data(), s.observation().size()),
                    p.state.data());
      out->push_back(std::move(p));
    }
  };
  for (const auto& t : trajectories) {
    if (t.policy_version() != version_) {
      ++stale_;
      continue;
    }
    if (!CheckTrajectory(t, scaler_.dim()).empty()) {
      ++rejected_;
      continue;
    }
    ++r.used;
    if (!t.reached_target()) {
      if (options_.no_success == "fit") pairs_of(t, &failed);
      continue;
    }
    ++r.successful;
    pairs_of(t, &episode);
  }
  std::vector<const Pair*> pairs;
  std::vector<size_t> chosen;
  auto choose = [&](double rho) {
    std::vector<EliteCandidate> candidates;
    for (const Pair* p : pairs) candidates.push_back({p->ret, p->trajectory});
    chosen = SelectElite(candidates, options_.elite, options_.elite_fraction, rho);
  };
  if (!episode.empty()) {
    archive_.push_back(std::move(episode));
    while (static_cast<int>(archive_.size()) > options_.archive_episodes) archive_.pop_front();
    for (auto it = archive_.rbegin(); it != archive_.rend(); ++it)  // newest first on ties
      for (const Pair& p : *it) pairs.push_back(&p);
    choose(options_.rho);
  }
  if (chosen.empty() && options_.no_success == "fit") {
    // Nothing qualified: the best of this episode's trajectories, successful
    // ones (below rho) included.
    if (!archive_.empty() && r.successful > 0)
      for (const Pair& p : archive_.back()) failed.push_back(p);
    pairs.clear();
    for (const Pair& p : failed) pairs.push_back(&p);
    choose(-std::numeric_limits<double>::infinity());
    r.fallback = !chosen.empty();
  }
  if (chosen.empty()) return r;
  const size_t k = chosen.size();
  Matrix<Scalar> states(scaler_.dim(), static_cast<Eigen::Index>(k)),
      targets(1, static_cast<Eigen::Index>(k));
  for (size_t i = 0; i < k; ++i) {
    const Pair* p = pairs[chosen[i]];
    std::copy(p->state.begin(), p->state.end(), states.col(i).data());
    targets(0, i) = p->target;
  }
  r.elite_pairs = static_cast<int>(k);
  r.fit = FitCemPolicy(states, targets, options_.fit, &policy_, &adam_, &rng_);
  r.fitted = true;
  ++version_;
  return r;
}

}  // namespace attractor::learner
