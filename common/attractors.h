// Attractors of the uncontrolled system, found from the dynamics: random states
// are simulated freely until their stroboscopic map (the state sampled at
// forcing phase phi = 0, once per forcing period) converges, and the settled
// points are grouped into orbits. Nothing here knows any attractor's location.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/dynamical_system.h"
#include "common/integrator.h"

namespace attractor {

struct Attractor {
  std::string name;  // by amplitude: "SA", "LA" for two; "A1".."Ak" otherwise
  int period = 1;    // in forcing periods (a period-k orbit has k points)
  // Stroboscopic points at phi = 0: period entries of Dim() values each.
  std::vector<std::vector<double>> points;
  double max_abs_x = 0.0;  // max |x_0| over the orbit (first state coordinate)
  int samples = 0;         // discovery samples that settled on it
};

struct AttractorSet {
  std::vector<Attractor> attractors;
  int discovery_samples = 0;   // random states simulated
  int undecided_samples = 0;   // of which did not settle within the horizon
  // Index of the attractor named name, or -1.
  int Find(const std::string& name) const;
  // Names joined by ", " (for messages).
  std::string Names() const;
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

// Finds the attractors; sorted by max_abs_x ascending and named.
AttractorSet DiscoverAttractors(SystemPtr system, const DiscoveryOptions& options = {});

// Max |x_0| along the orbit through stroboscopic point p (period k), sampled
// samples_per_period times per forcing period.
double OrbitMaxAbs(BatchIntegrator& integrator, const std::vector<double>& p, int period,
                   int samples_per_period);

// Euclidean distance between two states of dimension dim.
double StateDistance(const double* a, const double* b, int dim);

// Advances each state to its next phase phi = 0 (by (2 pi - phi) / omega, or
// not at all when phi = 0). x: n * Dim() values; phase: n phases in [0, 2 pi).
void AdvanceToPhaseZero(BatchIntegrator& integrator, std::vector<double>& x,
                        const std::vector<double>& phase);

}  // namespace attractor
