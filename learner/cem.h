// The CEM learner of the paper's CEM table, as a plain library: each episode
// the actors roll out N trajectories of policy version v (plus exploration
// noise); Learn() keeps the successful ones, labels each of their (s, a) pairs
// with its trajectory's return, takes the elite fraction p of the pairs with
// the largest returns, fits the policy to them (MSE on the actor's unclipped action / F by
// default, CemOptions::target) and publishes
// version v + 1. Trajectories of another version are stale: counted, not used.
// Malformed trajectories (sizes, non-finite values, actions beyond the bound)
// are rejected and counted, never learned from.
// Not thread-safe.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "attractor.pb.h"
#include "common/basins/basin_classifier.h"
#include "common/labeler.h"
#include "common/policy/mlp.h"
#include "common/policy/mlp_policy.h"
#include "common/rng.h"
#include "learner/adam.h"
#include "learner/cem_fit.h"

namespace attractor::learner {

// Trajectories of one CEM episode are held together: limited (memory).
inline constexpr int kMaxCemTrajectories = 100000;

struct CemOptions {
  int trajectories = 30;        // N per episode, 1..kMaxCemTrajectories
  double elite_fraction = 0.8;  // p in (0, 1]
  // Variant (not the paper's: 1): the elite is chosen from the successful
  // pairs of the last archive_episodes episodes, this one included. Older
  // pairs keep their own return. Not in checkpoints: a resumed run starts a
  // new archive.
  int archive_episodes = 1;
  // The fit's target for an elite pair, a choice the paper does not fix.
  // "unclipped" (the default: the paper variant's behaviour since the CEM
  // ablation, README "CEM ablation"): the actor's pi(s) + noise before the
  // clipping (the step's unclipped_action / F; a / F where a trajectory
  // lacks it); "clipped" (this project's earlier default; "action" is its
  // old name, still accepted): a / F, the applied action, clipped to
  // [-1, 1]. Why: the mean of clipped noisy actions is pulled towards 0, so
  // with "clipped" every fit shrinks |pi| and at F = 1 the policy pushes too
  // weakly to switch within T2 (0.67-0.76 verified against 0.94-0.97).
  std::string target = "unclipped";
  // Ablation switches (README, "CEM ablation"); the defaults are this
  // project's reading of the paper, which does not fix these choices.
  // elite: "pairs": the ceil(p n) (s, a) pairs of the successful trajectories
  // with the largest returns (each pair labelled with its trajectory's
  // return); "trajectories": the successful trajectories with a return above
  // rho, the best ceil(p m) of these m trajectories, all their pairs.
  std::string elite = "pairs";
  double rho = 0.0;  // elite "trajectories": the return threshold
  // adam: "carry": the optimizer state (moments, step count) goes on from
  // one bound to the next; "restart": a fresh Adam at every stage.
  std::string adam = "carry";
  // no_success: when no trajectory of an episode qualifies for the elite,
  // "skip": no fit, the version stays (the actors roll out the same policy
  // again); "fit": fit the elite of all this episode's trajectories, chosen
  // by the same rule among all of them (rho ignored).
  std::string no_success = "skip";
  // start (the trainer's rollouts only; evaluation keeps the whole basin):
  // "basin": s0 uniform in the domain, rejected until it lies in the initial
  // attractor's basin; "attractor": s0 is the initial attractor's
  // stroboscopic point at phase 0 (one fixed state), then Phase 1 as usual.
  std::string start = "basin";
  CemFitOptions fit;
  double lr = 1e-3;
  uint64_t seed = 0;
};

struct CemEpisodeResult {
  int used = 0;        // trajectories of the current version
  int successful = 0;  // of which reached the target basin
  int elite_pairs = 0;
  bool fitted = false;    // false when no trajectory qualified (no_success "skip")
  bool fallback = false;  // no_success "fit": fitted to the best of the failed ones
  CemFitResult fit;
};

// Throws InputError naming the field.
void Validate(const CemOptions& options);
// Why a trajectory is unusable ("" if it is fine): sizes, non-finite values,
// |action| beyond the bound, impulse beyond the episode's budget or action
// changes beyond its slew limit.
std::string CheckTrajectory(const pb::Trajectory& t, int obs_dim);
// Why a trajectory's rewards are not what its own episode pays ("" if they
// are): every step -|a| dt, the last one plus success_reward if it reached
// the target basin or minus the limit penalty if it left a state limit
// (never both), the total their sum; and a trajectory that claims to have
// reached the target must end in it by reward_classifier (the learner's
// own), target the index of the episode's to_attractor in its attractors
// (kUndecided: the name is unknown, rejected). Tolerance: 1e-9 relative.
// A randomized trajectory (its episode has ranges, common/randomization.h)
// is checked against its drawn system instead: its drawn_params must be the
// draw of its seed (exactly), and a claimed target must be the drawn
// system's ground truth (nominal: the learner's nominal system, attractors
// and labeler settings; null: randomized trajectories are rejected). A
// trajectory with drawn parameters but no ranges is rejected.
// REQUIRES: CheckTrajectory(t, ...) is "".
struct NominalSystem {
  SystemPtr system;
  AttractorSet attractors;
  LabelerOptions labeler;
};
std::string CheckRewards(const pb::Trajectory& t, BasinClassifier& reward_classifier, int target,
                         const NominalSystem* nominal = nullptr);
// The fit target of a step under a bound: for target "unclipped" the step's
// unclipped_action / F if it has one, else (and for "clipped" / "action")
// a / F.
double CemTarget(const pb::Step& step, double bound, const std::string& target);

// One (s, a) candidate of the elite: its trajectory's return and an id of
// its trajectory (pairs of one trajectory share both).
struct EliteCandidate {
  double ret;
  int64_t trajectory;
};
// The elite among candidates (in arrival order; ties keep it): indices into
// candidates, best first. elite "pairs": the ceil(p n) candidates with the
// largest returns; "trajectories": among the trajectories whose return is
// above rho, the best ceil(p m), all their candidates. Empty if none
// qualifies (never for "pairs" with candidates).
std::vector<size_t> SelectElite(const std::vector<EliteCandidate>& candidates,
                                const std::string& elite, double fraction, double rho);

class CemLearner {
 public:
  CemLearner(const CemOptions& options, ObservationScaler scaler);

  CemEpisodeResult Learn(const std::vector<pb::Trajectory>& trajectories);

  const Mlp& policy() const { return policy_; }
  Mlp& mutable_policy() { return policy_; }  // warm starts, checkpoint restore
  Adam& optimizer() { return adam_; }
  uint64_t version() const { return version_; }
  int64_t stale() const { return stale_; }
  int64_t rejected() const { return rejected_; }
  Rng& rng() { return rng_; }
  // Checkpoint restore.
  void SetCounters(uint64_t version, int64_t stale, int64_t rejected) {
    version_ = version, stale_ = stale, rejected_ = rejected;
  }
  const CemOptions& options() const { return options_; }
  // At a stage change: returns under another bound do not compare.
  void ClearArchive() { archive_.clear(); }
  // adam "restart": a fresh optimizer (zero moments, step 0) for a new stage.
  void RestartOptimizer();

 private:
  CemOptions options_;
  ObservationScaler scaler_;
  Mlp policy_;
  Adam adam_;
  Rng rng_;
  uint64_t version_ = 0;
  int64_t stale_ = 0, rejected_ = 0;
  // A successful (s, a) pair: the scaled observation, a / F and its return.
  struct Pair {
    double ret;
    int64_t trajectory;  // a running id of the trajectory it came from
    std::vector<Scalar> state;
    Scalar target;
  };
  int64_t next_trajectory_ = 0;
  std::deque<std::vector<Pair>> archive_;  // per episode, newest last
};

}  // namespace attractor::learner
