#include "learner/cem.h"

#include <algorithm>
#include <cmath>

#include "common/constraints.h"
#include "common/errors.h"

namespace attractor::learner {

void Validate(const CemOptions& o) {
  if (o.trajectories < 1) throw InputError("cem trajectories per episode must be >= 1");
  if (!(o.elite_fraction > 0.0 && o.elite_fraction <= 1.0))
    throw InputError("cem elite_fraction must be in (0, 1]");
  if (o.fit.epochs < 1) throw InputError("cem fit epochs must be >= 1");
  if (o.archive_episodes < 1) throw InputError("cem archive_episodes must be >= 1");
  if (o.target != "action" && o.target != "unclipped")
    throw InputError("cem target must be 'action' or 'unclipped', not '" + o.target + "'");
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

std::string CheckRewards(const pb::Trajectory& t, BasinClassifier& reward_classifier, int target) {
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
  if (t.reached_target()) {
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

CemEpisodeResult CemLearner::Learn(const std::vector<pb::Trajectory>& trajectories) {
  CemEpisodeResult r;
  std::vector<Pair> episode;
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
    if (!t.reached_target()) continue;
    ++r.successful;
    for (const auto& s : t.steps()) {
      Pair p{t.total_reward(), std::vector<Scalar>(static_cast<size_t>(scaler_.dim())),
             static_cast<Scalar>(CemTarget(s, t.episode().bound(), options_.target))};
      scaler_.Scale(std::span<const double>(s.observation().data(), s.observation().size()),
                    p.state.data());
      episode.push_back(std::move(p));
    }
  }
  if (episode.empty()) return r;
  archive_.push_back(std::move(episode));
  while (static_cast<int>(archive_.size()) > options_.archive_episodes) archive_.pop_front();
  std::vector<const Pair*> pairs;
  for (auto it = archive_.rbegin(); it != archive_.rend(); ++it)  // newest first on ties
    for (const Pair& p : *it) pairs.push_back(&p);
  // Elite: the pairs with the largest returns (stable: ties keep arrival order).
  std::stable_sort(pairs.begin(), pairs.end(),
                   [](const Pair* a, const Pair* b) { return a->ret > b->ret; });
  const size_t k = std::max<size_t>(
      1,
      static_cast<size_t>(std::ceil(options_.elite_fraction * static_cast<double>(pairs.size()))));
  Matrix<Scalar> states(scaler_.dim(), static_cast<Eigen::Index>(k)),
      targets(1, static_cast<Eigen::Index>(k));
  for (size_t i = 0; i < k; ++i) {
    std::copy(pairs[i]->state.begin(), pairs[i]->state.end(), states.col(i).data());
    targets(0, i) = pairs[i]->target;
  }
  r.elite_pairs = static_cast<int>(k);
  r.fit = FitCemPolicy(states, targets, options_.fit, &policy_, &adam_, &rng_);
  r.fitted = true;
  ++version_;
  return r;
}

}  // namespace attractor::learner
