// constraint_check RUN_DIR [--require-binding] [--against-config]: reads every trajectory of
// RUN_DIR/trajectories.pb (attractor-learner --record-trajectories) and checks
// every step against the constraints of RUN_DIR/config.toml, which every
// trajectory must carry (issue #13's acceptance):
//   impulse    sum |a| dt never above I (relative tolerance 1e-12), and the
//              trajectory's recorded impulse is that sum;
//   slew       |a_k - a_{k-1}| <= R (a_{-1} = 0), relative 1e-12;
//   bound      |a_k| <= the effective bound of step k (stage bound, schedule);
//   box        every state before the terminal one (the observations of the
//              steps) inside every state limit; a terminal state outside only
//              with limit_violated, not reached, and the last reward
//              -|a| dt - P; limit_violated only with a terminal state outside.
// Prints what it checked and how often each constraint bound. With
// --require-binding it also fails unless each configured constraint bound at
// least once (the budget ran out, a step was slew-limited, a box was left, a
// step was held below the schedule's bound), so that the check proves
// something. Exit 0: all held; 1: a violation (the first few printed) or a
// constraint that never bound; 2: bad input. --against-config checks
// trajectories that carry other constraints (or none) against config.toml's
// anyway: the test's proof that the checker finds violations.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <map>
#include <string>
#include <vector>

#include "common/constraints.h"
#include "common/errors.h"
#include "common/proto_convert.h"
#include "common/run/run_dir.h"

namespace {

using namespace attractor;

struct Figures {
  long trajectories = 0, steps = 0, violations_found = 0;
  long budget_spent = 0;         // trajectories whose impulse reached I
  long budget_zeroed_steps = 0;  // steps the spent budget held at 0 against the policy
  long slew_limited_steps = 0;   // steps held to a_{k-1} +- R against the policy
  long schedule_limited_steps = 0;  // steps held below F by the schedule against the policy
  long left_box = 0;                // trajectories ended by leaving a state limit
  double max_impulse = 0, max_slew = 0;
};

class Checker {
 public:
  Checker(const Constraints& expected, const std::vector<std::string>& variables,
          bool against_config)
      : c_(expected), against_config_(against_config) {
    for (const StateLimit& l : c_.state_limits)
      index_.push_back(static_cast<int>(std::find(variables.begin(), variables.end(), l.name) -
                                        variables.begin()));
  }

  void Check(const pb::Trajectory& t, long number) {
    ++f_.trajectories;
    where_ = "trajectory " + std::to_string(number);
    if (!against_config_ && !(ConstraintsFromProto(t.episode()) == c_))
      return Fail("carries other constraints than config.toml");
    const double dt = t.episode().dt(), stage_bound = t.episode().bound();
    const double tol = 1e-12;
    double impulse = 0.0, previous = 0.0;
    bool spent = false;
    for (int k = 0; k < t.steps_size(); ++k) {
      const pb::Step& s = t.steps(k);
      const double a = s.action();
      const double wanted = s.has_unclipped_action() ? s.unclipped_action() : a;
      ++f_.steps;
      step_ = k;
      // The state the action was chosen from (the state after step k - 1).
      if (Outside(s.observation())) Fail("state before the terminal one outside a state limit");
      impulse += std::abs(a) * dt;
      f_.max_impulse = std::max(f_.max_impulse, impulse);
      if (c_.impulse_budget && impulse > *c_.impulse_budget * (1 + tol))
        Fail("impulse " + Num(impulse) + " above the budget " + Num(*c_.impulse_budget));
      if (spent && a != 0.0) Fail("action " + Num(a) + " after the budget was spent");
      if (spent && wanted != 0.0) ++f_.budget_zeroed_steps;
      // Spent as the environment says it (common/constraints.h BudgetMagnitude).
      if (c_.impulse_budget && !(*c_.impulse_budget - impulse > 1e-12 * *c_.impulse_budget))
        spent = true;
      const double change = std::abs(a - previous);
      f_.max_slew = std::max(f_.max_slew, change);
      const double fe = EffectiveBound(c_, stage_bound, k, dt);
      if (std::abs(a) > fe * (1 + tol))
        Fail("|a| " + Num(std::abs(a)) + " above the effective bound " + Num(fe));
      const double clipped = std::clamp(wanted, -fe, fe);
      if (c_.slew_limit) {
        if (change > *c_.slew_limit * (1 + tol))
          Fail("|a_k - a_k-1| " + Num(change) + " above the slew limit " + Num(*c_.slew_limit));
        if (change >= *c_.slew_limit * (1 - 1e-9) &&
            std::abs(clipped - previous) > *c_.slew_limit * (1 + 1e-9))
          ++f_.slew_limited_steps;
      }
      if (fe < stage_bound && std::abs(std::clamp(wanted, -stage_bound, stage_bound)) > fe)
        ++f_.schedule_limited_steps;
      previous = a;
    }
    step_ = -1;
    if (t.steps_size() == 0) return Fail("no steps");
    if (std::abs(t.impulse() - impulse) > tol * std::max(1.0, impulse))
      Fail("recorded impulse " + Num(t.impulse()) + " is not the sum " + Num(impulse));
    if (spent) ++f_.budget_spent;
    // The terminal state: outside a box only as a failure with the penalty.
    const bool outside = Outside(t.final_observation());
    if (outside) {
      ++f_.left_box;
      const pb::Step& last = t.steps(t.steps_size() - 1);
      const double expected = -std::abs(last.action()) * dt - c_.limit_penalty;
      if (!t.limit_violated()) Fail("terminal state outside a state limit, not flagged violated");
      if (t.reached_target()) Fail("terminal state outside a state limit counted as reached");
      if (std::abs(last.reward() - expected) > tol * std::abs(expected))
        Fail("last reward " + Num(last.reward()) + " is not -|a| dt - P = " + Num(expected));
    } else if (t.limit_violated()) {
      Fail("flagged limit_violated with the terminal state inside every state limit");
    }
  }

  // The binding figures; false (with a line each) for a constraint that never bound.
  bool AllBound() const {
    bool ok = true;
    auto need = [&](bool configured, long count, const char* what) {
      if (configured && count == 0) {
        std::printf("NOT BINDING: %s never happened\n", what);
        ok = false;
      }
    };
    need(c_.impulse_budget.has_value(), f_.budget_spent, "a trajectory that spent the budget");
    need(c_.slew_limit.has_value(), f_.slew_limited_steps, "a slew-limited step");
    need(!c_.state_limits.empty(), f_.left_box, "a trajectory that left a state limit");
    need(!c_.bound_schedule.empty(), f_.schedule_limited_steps, "a schedule-limited step");
    return ok;
  }

  const Figures& figures() const { return f_; }

 private:
  static std::string Num(double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    return b;
  }
  bool Outside(const google::protobuf::RepeatedField<double>& obs) const {
    for (size_t j = 0; j < index_.size(); ++j) {
      if (index_[j] >= obs.size()) return true;
      const double v = obs.Get(index_[j]);
      if (!(v >= c_.state_limits[j].lo && v <= c_.state_limits[j].hi)) return true;
    }
    return false;
  }
  // Counts a violation; prints the first 3 of each kind (the text before its numbers).
  void Fail(const std::string& what) {
    ++f_.violations_found;
    const std::string kind = what.substr(0, what.find_first_of("0123456789"));
    if (++printed_[kind] <= 3)
      std::printf("VIOLATION %s%s: %s\n", where_.c_str(),
                  step_ >= 0 ? (" step " + std::to_string(step_)).c_str() : "", what.c_str());
  }

  Constraints c_;
  bool against_config_;
  std::vector<int> index_;
  Figures f_;
  std::string where_;
  int step_ = -1;
  std::map<std::string, int> printed_;
};

}  // namespace

int main(int argc, char** argv) {
  bool require_binding = false, against_config = false;
  for (int i = 2; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--require-binding") {
      require_binding = true;
    } else if (flag == "--against-config") {
      against_config = true;
    } else {
      argc = 0;
    }
  }
  if (argc < 2) {
    std::fprintf(stderr, "usage: constraint_check RUN_DIR [--require-binding] [--against-config]\n");
    return 2;
  }
  const std::string dir = argv[1];
  try {
    const RunConfig run = ReadRunConfig(RunFile(dir, "config.toml"));
    if (!run.constraints.Any()) throw InputError("config.toml of '" + dir + "' has no constraints");
    const std::vector<pb::Trajectory> all = ReadTrajectories(RunFile(dir, "trajectories.pb"));
    if (all.empty()) throw InputError("no trajectories in '" + dir + "'");
    const SystemPtr system = SystemFromProto(all.front().system());
    Validate(run.constraints, *system);
    Checker checker(run.constraints, system->Variables(), against_config);
    for (size_t i = 0; i < all.size(); ++i) checker.Check(all[i], static_cast<long>(i));
    const Figures& f = checker.figures();
    std::printf(
        "checked %ld trajectories, %ld steps: %ld violations; budget spent in %ld trajectories "
        "(%ld steps held at 0), %ld slew-limited steps, %ld schedule-limited steps, %ld "
        "trajectories left a state limit; max impulse %.6g, max |a_k - a_k-1| %.6g\n",
        f.trajectories, f.steps, f.violations_found, f.budget_spent, f.budget_zeroed_steps,
        f.slew_limited_steps, f.schedule_limited_steps, f.left_box, f.max_impulse, f.max_slew);
    if (f.violations_found > 0) return 1;
    if (require_binding && !checker.AllBound()) return 1;
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "constraint_check: %s\n", e.what());
    return 2;
  }
}
