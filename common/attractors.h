// Attractors of the uncontrolled system, found from the dynamics: random states
// are simulated freely until their sampled map converges, and the settled
// points are grouped into orbits. The sampled map of a forced system is the
// stroboscopic map (the state at forcing phase phi = 0, once per forcing
// period): a period-k orbit is k points. An autonomous system is sampled once
// per SamplingPeriod(): a stable fixed point is one point that does not move.
// Nothing here knows any attractor's location.
//
// An autonomous system's samples that the sampled map does not settle on a
// point are followed to a limit cycle: the first returns of the flow to the
// section through the state normal to the flow converge (within 1e-7) to a
// point of the cycle, whose return time is the cycle's period.
//
// Names, a stable rule: the attractors are ordered by their max |value| of
// each variable in the variables' order (values within 0.1% of each other
// count as equal and the next variable decides), then by their centroid (the
// mean of their points, variable by variable, again within 0.1%), then by
// period. Two attractors of a forced system whose max |first variable|
// differs are named "SA" (small amplitude) and "LA" (large), the paper's
// names; any other set is named "A1".."Ak" in that order (so the two wells of
// a symmetric double well are A1, the left one, and A2).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/dynamical_system.h"
#include "common/integrator.h"

namespace attractor {

struct Attractor {
  std::string name;  // see the naming rule above
  // Forced: the orbit's period in forcing periods (it has that many points).
  // Autonomous: 0, a fixed point (one point), or 1, a limit cycle.
  int period = 1;
  // Forced: the stroboscopic points at phi = 0; autonomous: the fixed point,
  // or kCycleSamples points along the limit cycle, equally spaced in time.
  // Dim() values each.
  std::vector<std::vector<double>> points;
  // Max |value| of each state variable over the orbit (Dim() values).
  std::vector<double> max_abs;
  int samples = 0;  // discovery samples that settled on it
  // An autonomous limit cycle's period in time units; 0 otherwise.
  double cycle_time = 0.0;
};

inline constexpr int kCycleSamples = 64;

// Distance from state p (Dim() values) to the attractor: to its nearest point
// (fixed points, forced orbits) or to the closed polyline through its points
// (limit cycles).
double DistanceTo(const double* p, const Attractor& attractor);

struct AttractorSet {
  std::vector<Attractor> attractors;
  int discovery_samples = 0;   // random states simulated
  int undecided_samples = 0;   // of which did not settle within the horizon
  int diverged_samples = 0;    // of those, escaped 100 domain widths from the domain (unbounded)
  std::string parameters = {};  // the system's parameters, "delta=0.1, ..." (for messages)
  // Index of the attractor named name, or -1.
  int Find(const std::string& name) const;
  // Index of the attractor named name; throws InputError "unknown <role>
  // attractor 'NAME' (known: ...)" (role: "initial" or "target").
  int Require(const std::string& name, const std::string& role) const;
  // Names joined by ", " (for messages).
  std::string Names() const;
  // For a message about too few attractors: "; N of M samples diverged (no
  // bounded attractor with the parameters delta=-1, ...: check --param and
  // [system])", or "" if none diverged.
  std::string DivergedNote() const;
};

struct DiscoveryOptions {
  int samples = 200;          // random initial states from the domain
  uint64_t seed = 1;
  Domain domain;              // empty: the system's default domain
  double horizon = 3000.0;    // max free-simulation time per sample
  double settle_tol = 1e-3;   // |P_n - P_{n-k}| below this (twice) = settled
  double refine_tol = 1e-10;  // convergence of a representative orbit
  double merge_tol = 1e-3;    // refined orbits closer than this are one attractor
  int max_period = 8;         // longest orbit looked for, in forcing periods
  int max_abs_samples = 4000; // points per forcing period when measuring max|x|
  IntegratorOptions integrator;
};

// Throws InputError on bad options (non-positive counts, tolerances, domain).
void Validate(const DiscoveryOptions& options, const DynamicalSystem& system);
// Throws InputError on an empty or inverted domain or a wrong dimension.
void ValidateDomain(const Domain& domain, const DynamicalSystem& system);

// Finds the attractors; ordered and named by the rule above.
AttractorSet DiscoverAttractors(SystemPtr system, const DiscoveryOptions& options = {});

// Orders and names the attractors of set by the rule above (forced: whether
// the system is forced, for the SA/LA names).
void OrderAndName(AttractorSet& set, bool forced);

// Max |value| of each variable along the orbit through stroboscopic point p
// (period k), sampled samples_per_period times per forcing period; for an
// autonomous system (a fixed point), |p|.
std::vector<double> OrbitMaxAbs(BatchIntegrator& integrator, const std::vector<double>& p,
                                int period, int samples_per_period);

// Euclidean distance between two states of dimension dim.
double StateDistance(const double* a, const double* b, int dim);

// Advances each state to its next phase phi = 0 (by (2 pi - phi) / omega, or
// not at all when phi = 0). x: n * Dim() values; phase: n phases in [0, 2 pi).
// No-op for an autonomous system.
void AdvanceToPhaseZero(BatchIntegrator& integrator, std::vector<double>& x,
                        const std::vector<double>& phase);

}  // namespace attractor
