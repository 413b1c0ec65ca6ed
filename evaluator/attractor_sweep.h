// Attractors along a parameter (`attractor-evaluator attractors --sweep`),
// the pure part: the sweep's text and values, and the continuation of
// attractors from one value to the next (which attractor at value v+1 is which
// at value v, and the branches' names). No simulation here.
//
// Matching rule (in the spirit of Attractors.jl's continuation of attractors:
// match by distance in state space, an unmatched attractor is a new one, a
// vanished one is never reused). Between consecutive values v and v+1, a pair
// (a at v, b at v+1) is a candidate when both are of the same kind and period
// (forced: the same period in forcing periods; autonomous: both fixed points
// or both limit cycles) and their distance is at most
//   match_tol * max(1, |max_abs(a)|, |max_abs(b)|)
// (|.| the Euclidean norm of the per-variable max |value|: the attractors'
// scale, at least 1 as the naming rule's relative comparison has it). The
// distance is the symmetric Hausdorff distance between the attractors' points
// (stroboscopic points, the fixed point, or the limit cycle as a closed
// polyline; DistanceTo in common/attractors.h). Candidates are taken nearest
// first (greedy; ties by the index at v, then at v+1), each attractor at most
// once. A matched attractor continues the branch of its partner; an unmatched
// one starts a new branch; a branch with no partner at v+1 ends there and is
// never continued later. So a branch is present at a contiguous run of values.
//
// Naming rule: at the first value with the largest number of attractors, the
// branches present are named by the attractors' naming rule (OrderAndName in
// common/attractors.h) applied to their attractors there, so the default
// Duffing's two branches are SA and LA as in plain `attractors`, even at
// values where only one of them exists. The other branches (absent at that
// value) are named A<k+1>, A<k+2>, ... (k: the branches named so far), in
// order of the first value they exist at, then by the naming rule's order
// among those starting at the same value. Branches are listed in that order.
#pragma once

#include <string>
#include <vector>

#include "common/attractors.h"

namespace attractor {

// NAME=LO:HI:N: N values of parameter NAME evenly spaced from LO to HI.
struct SweepSpec {
  std::string parameter;
  double lo = 0.0;
  double hi = 0.0;
  int count = 0;
};

inline constexpr int kMaxSweepValues = 1000;
inline constexpr double kDefaultMatchTol = 0.5;

// Parses "NAME=LO:HI:N". Throws InputError (one line, quoting text) when it is
// malformed, LO or HI is not a finite number, LO >= HI, or N is not an
// integer in [2, kMaxSweepValues]. Does not check that NAME is a parameter of
// any system.
SweepSpec ParseSweepSpec(const std::string& text);

// The spec's N values: lo + (hi - lo) i / (N - 1) for i = 0..N-1, rounded to
// 12 significant digits (so 0.2:1.6:15 gives 0.3, not 0.30000000000000004);
// the first is lo and the last hi exactly. REQUIRES lo < hi, both finite,
// count >= 2 (what ParseSweepSpec accepts).
std::vector<double> SweepValues(const SweepSpec& spec);

// Symmetric Hausdorff distance between the points of a and b (a limit cycle's
// points as its closed polyline). REQUIRES points of one dimension, both
// non-empty.
double AttractorDistance(const Attractor& a, const Attractor& b);

// A branch: one attractor followed across consecutive values.
struct Branch {
  std::string name;
  int first = 0;  // index of the first value it exists at
  int last = 0;   // index of the last (inclusive)
};

struct Continuation {
  std::vector<Branch> branches;  // in naming order (above)
  // branch[v][i]: the index in branches of sets[v].attractors[i].
  std::vector<std::vector<int>> branch;
};

// Matches the attractors of consecutive values and names the branches by the
// rules above. sets[v]: the attractors found at value v (their names are
// ignored); forced: whether the system is forced (for the SA/LA names).
// REQUIRES match_tol > 0 and finite (throws std::invalid_argument otherwise),
// every attractor's points non-empty and of one dimension.
Continuation ContinueAttractors(const std::vector<AttractorSet>& sets, bool forced,
                                double match_tol = kDefaultMatchTol);

}  // namespace attractor
