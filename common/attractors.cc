#include "common/attractors.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <stdexcept>

#include "common/errors.h"
#include "common/format.h"
#include "common/rng.h"

namespace attractor {
namespace {

// A state followed period by period, with its recent stroboscopic points.
struct Tracked {
  int sample = 0;
  std::deque<std::vector<double>> history;  // newest last
};

// Smallest k <= max_period with |P_n - P_{n-k}| < tol and |P_{n-1} - P_{n-1-k}| < tol.
int SettledPeriod(const std::deque<std::vector<double>>& h, int max_period, double tol) {
  const int n = static_cast<int>(h.size());
  const int dim = static_cast<int>(h.back().size());
  for (int k = 1; k <= max_period; ++k) {
    if (n < k + 2) break;
    if (StateDistance(h[n - 1].data(), h[n - 1 - k].data(), dim) < tol &&
        StateDistance(h[n - 2].data(), h[n - 2 - k].data(), dim) < tol)
      return k;
  }
  return 0;
}

// "delta=-1, alpha=-1, ..." (%g), for messages about a system that diverged.
std::string ParamsText(const DynamicalSystem& sys) {
  std::string out;
  for (const Param& p : sys.Params()) {
    char v[32];
    std::snprintf(v, sizeof v, "%g", p.value);
    out += (out.empty() ? "" : ", ") + p.name + "=" + v;
  }
  return out.empty() ? "none" : out;
}

// A state this far (in domain widths) from the domain's centre has escaped
// (diverged): it has no bounded attractor. Checked once per period, so that a
// divergence stops being integrated at once, before the integrator exhausts
// max_steps on it.
constexpr double kEscapeWidths = 100.0;

bool Escaped(const Domain& domain, const double* x, int dim) {
  for (int j = 0; j < dim; ++j) {
    const double c = 0.5 * (domain[j].lo + domain[j].hi), w = domain[j].hi - domain[j].lo;
    if (!(std::abs(x[j] - c) <= kEscapeWidths * w)) return true;
  }
  return false;
}

// Runs states period by period until each settles (returns its period and last
// points), escapes the domain (period 0, diverged) or the horizon passes
// (period 0). x: states at phase 0.
struct Settled {
  int period = 0;
  bool diverged = false;
  std::vector<std::vector<double>> points;
  std::vector<double> last;  // the state when it settled or the horizon passed
};
std::vector<Settled> RunUntilSettled(BatchIntegrator& integ, const Domain& domain,
                                     std::vector<double> x, int max_period, double tol,
                                     double horizon) {
  const auto& sys = integ.system();
  const int dim = sys.Dim();
  const double period = sys.SamplingPeriod();
  const int n = static_cast<int>(x.size()) / dim;
  std::vector<Settled> out(n);
  std::vector<Tracked> active(n);
  for (int i = 0; i < n; ++i) {
    active[i].sample = i;
    active[i].history.emplace_back(x.begin() + i * dim, x.begin() + (i + 1) * dim);
  }
  const long max_periods = static_cast<long>(std::ceil(horizon / period));
  for (long it = 0; it < max_periods && !active.empty(); ++it) {
    const int m = static_cast<int>(active.size());
    std::vector<double> xs(static_cast<size_t>(m) * dim), zeros(m, 0.0);
    for (int i = 0; i < m; ++i)
      std::copy(active[i].history.back().begin(), active[i].history.back().end(),
                xs.begin() + i * dim);
    try {
      integ.Advance(xs, zeros, zeros, period);
    } catch (const InputError&) {
      throw;
    } catch (const std::runtime_error& e) {  // a failed integration: which system, which parameters
      throw std::runtime_error(std::string(e.what()) + " (system '" + sys.Name() +
                               "' with parameters " + ParamsText(sys) + ")");
    }
    std::vector<Tracked> still;
    for (int i = 0; i < m; ++i) {
      auto& t = active[i];
      t.history.emplace_back(xs.begin() + i * dim, xs.begin() + (i + 1) * dim);
      if (Escaped(domain, xs.data() + static_cast<size_t>(i) * dim, dim)) {
        out[t.sample].diverged = true;
        out[t.sample].last = t.history.back();
        continue;
      }
      if (static_cast<int>(t.history.size()) > 2 * max_period + 2) t.history.pop_front();
      const int k = SettledPeriod(t.history, max_period, tol);
      out[t.sample].last = t.history.back();
      if (k > 0) {
        out[t.sample].period = k;
        out[t.sample].points.assign(t.history.end() - k, t.history.end());
      } else {
        still.push_back(std::move(t));
      }
    }
    active = std::move(still);
  }
  for (const auto& t : active) out[t.sample].last = t.history.back();
  return out;
}

// ---- limit cycles of autonomous systems ------------------------------------

// Distance from p to the closed polyline through points (a sampled cycle).
double DistanceToCycle(const double* p, const std::vector<std::vector<double>>& points) {
  const int dim = static_cast<int>(points[0].size());
  double best = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < points.size(); ++k) {
    const auto& a = points[k];
    const auto& b = points[(k + 1) % points.size()];
    double ab2 = 0.0, apab = 0.0;
    for (int j = 0; j < dim; ++j) {
      ab2 += (b[j] - a[j]) * (b[j] - a[j]);
      apab += (p[j] - a[j]) * (b[j] - a[j]);
    }
    const double s = ab2 > 0.0 ? std::clamp(apab / ab2, 0.0, 1.0) : 0.0;
    double d2 = 0.0;
    for (int j = 0; j < dim; ++j) {
      const double q = a[j] + s * (b[j] - a[j]);
      d2 += (p[j] - q) * (p[j] - q);
    }
    best = std::min(best, d2);
  }
  return std::sqrt(best);
}

// The uncontrolled flow f(p).
std::vector<double> Flow(const DynamicalSystem& sys, const std::vector<double>& p) {
  std::vector<double> f(p.size());
  const double zero = 0.0, one = 1.0;
  sys.Rhs(1, p.data(), &zero, &one, &zero, &one, f.data());
  return f;
}

void FreeAdvance(BatchIntegrator& integ, std::vector<double>& x, double duration) {
  const double zero = 0.0;
  integ.Advance(x, std::span<const double>(&zero, 1), std::span<const double>(&zero, 1), duration);
}

// The first return of the flow from p to the hyperplane through p normal to
// f(p), crossing it the way the flow leaves p: {time, point}, or time 0 when
// there is none within max_time. h: the step between crossing checks.
std::pair<double, std::vector<double>> FirstReturn(BatchIntegrator& integ,
                                                   const std::vector<double>& p, double h,
                                                   double max_time) {
  const std::vector<double> n = Flow(integ.system(), p);
  auto side = [&](const std::vector<double>& y) {
    double s = 0.0;
    for (size_t j = 0; j < p.size(); ++j) s += (y[j] - p[j]) * n[j];
    return s;
  };
  std::vector<double> y = p, prev = p;
  double t = 0.0;
  for (; t < max_time; t += h) {
    prev = y;
    FreeAdvance(integ, y, h);
    // A crossing from below, once away from p.
    if (t > 0.0 && side(prev) < 0.0 && side(y) >= 0.0) {
      double lo = 0.0, hi = h;
      for (int it = 0; it < 40; ++it) {
        const double mid = 0.5 * (lo + hi);
        std::vector<double> z = prev;
        FreeAdvance(integ, z, mid);
        (side(z) < 0.0 ? lo : hi) = mid;
      }
      std::vector<double> z = prev;
      FreeAdvance(integ, z, hi);
      return {t + hi, z};
    }
  }
  return {0.0, {}};
}

// Largest distance between two points of a sampled cycle.
double CycleDiameter(const std::vector<std::vector<double>>& points) {
  double d = 0.0;
  for (const auto& p : points)
    for (const auto& q : points)
      d = std::max(d, StateDistance(p.data(), q.data(), static_cast<int>(p.size())));
  return d;
}

// The limit cycle through (or approached from) p: period and samples points
// along it, or period 0 when the returns do not converge.
struct Cycle {
  double time = 0.0;
  std::vector<std::vector<double>> points;
};
Cycle FindCycle(BatchIntegrator& integ, std::vector<double> p, double max_time, double tol,
                int samples) {
  const int dim = static_cast<int>(p.size());
  const double h = integ.system().SamplingPeriod() / 50.0;
  for (int r = 0; r < 20; ++r) {
    auto [time, q] = FirstReturn(integ, p, h, max_time);
    if (time <= 0.0) return {};
    const double moved = StateDistance(q.data(), p.data(), dim);
    p = q;
    if (moved < tol) {
      Cycle c;
      c.time = time;
      std::vector<double> y = p;
      for (int k = 0; k < samples; ++k) {
        c.points.push_back(y);
        FreeAdvance(integ, y, time / samples);
      }
      return c;
    }
  }
  return {};
}

// Whether two orbits of equal period are the same (some point of b near a's first).
bool SameOrbit(const std::vector<std::vector<double>>& a, const std::vector<std::vector<double>>& b,
               double tol) {
  if (a.size() != b.size()) return false;
  for (const auto& q : b)
    if (StateDistance(a[0].data(), q.data(), static_cast<int>(q.size())) < tol) return true;
  return false;
}

// Reduces an orbit to its minimal period: a "period-k" orbit whose points
// repeat after d | k steps (a period-1 orbit approached on a spiral that turns
// about 2 pi / k per period looks like one) is the period-d orbit.
void ReduceToMinimalPeriod(Settled& s, double tol) {
  const int k = s.period;
  for (int d = 1; d < k; ++d) {
    if (k % d != 0) continue;
    bool repeats = true;
    for (int i = 0; i + d < k && repeats; ++i)
      repeats = StateDistance(s.points[i].data(), s.points[i + d].data(),
                         static_cast<int>(s.points[i].size())) < tol;
    if (repeats) {
      s.period = d;
      s.points.resize(d);
      return;
    }
  }
}

// Whether the state p stays within tol of itself over a seventh of the
// sampling period (a fixed point does; a cycle through p does not).
bool MovesLessThan(BatchIntegrator& integ, const std::vector<double>& p, double tol) {
  std::vector<double> x = p;
  const double zero = 0.0;
  integ.Advance(x, std::span<const double>(&zero, 1), std::span<const double>(&zero, 1),
                integ.system().SamplingPeriod() / 7.0);
  return StateDistance(x.data(), p.data(), static_cast<int>(p.size())) < tol;
}

}  // namespace

double StateDistance(const double* a, const double* b, int dim) {
  double s = 0.0;
  for (int j = 0; j < dim; ++j) s += (a[j] - b[j]) * (a[j] - b[j]);
  return std::sqrt(s);
}

double DistanceTo(const double* p, const Attractor& a) {
  if (a.cycle_time > 0.0) return DistanceToCycle(p, a.points);
  double best = std::numeric_limits<double>::infinity();
  for (const auto& q : a.points)
    best = std::min(best, StateDistance(p, q.data(), static_cast<int>(q.size())));
  return best;
}

int AttractorSet::Find(const std::string& name) const {
  for (size_t i = 0; i < attractors.size(); ++i)
    if (attractors[i].name == name) return static_cast<int>(i);
  return -1;
}

int AttractorSet::Require(const std::string& name, const std::string& role) const {
  const int i = Find(name);
  if (i < 0) throw InputError("unknown " + role + " attractor '" + name + "' (known: " + Names() + ")");
  return i;
}

std::string AttractorSet::Names() const {
  std::string s;
  for (const auto& a : attractors) s += (s.empty() ? "" : ", ") + a.name;
  return s;
}

std::string AttractorSet::DivergedNote() const {
  if (diverged_samples == 0) return "";
  return "; " + std::to_string(diverged_samples) + " of " + std::to_string(discovery_samples) +
         " samples diverged (no bounded attractor with the parameters " + parameters +
         ": check --param and [system])";
}

void ValidateDomain(const Domain& d, const DynamicalSystem& sys) {
  if (static_cast<int>(d.size()) != sys.ObsDim())
    throw InputError("domain has " + std::to_string(d.size()) + " intervals; " + sys.Name() +
                     " needs " + std::to_string(sys.ObsDim()) +
                     (sys.Forced() ? " (state and phase)" : " (one per variable)"));
  for (const auto& iv : d) {
    if (!std::isfinite(iv.lo) || !std::isfinite(iv.hi))
      throw InputError("domain interval '" + iv.name + "' must be finite");
    if (!(iv.hi > iv.lo))
      throw InputError("domain interval '" + iv.name + "' is empty or inverted: [" +
                       std::to_string(iv.lo) + ", " + std::to_string(iv.hi) + "]");
    // The phase is taken mod 2 pi: a wider interval, or one outside [-2 pi, 2 pi],
    // would sample (and label) the same states under other names.
    constexpr double kTwoPi = 6.283185307179586;
    if (iv.periodic && (iv.hi - iv.lo > kTwoPi * (1 + 1e-12) || iv.lo < -kTwoPi * (1 + 1e-12) ||
                        iv.hi > kTwoPi * (1 + 1e-12)))
      throw InputError("domain interval '" + iv.name + "' = [" + ShortestNumber(iv.lo) + ", " +
                       ShortestNumber(iv.hi) +
                       "] is a phase (mod 2 pi): it must be at most 2 pi wide, within [-2 pi, 2 pi]");
  }
}

void Validate(const DiscoveryOptions& o, const DynamicalSystem& sys) {
  if (o.samples <= 0) throw InputError("discovery samples must be > 0");
  if (!(o.horizon > 0.0)) throw InputError("discovery horizon must be > 0");
  if (!(o.settle_tol > 0.0) || !(o.refine_tol > 0.0) || !(o.merge_tol > 0.0))
    throw InputError("discovery tolerances must be > 0");
  if (o.max_period <= 0) throw InputError("discovery max_period must be > 0");
  if (o.max_abs_samples < 16) throw InputError("discovery max_abs_samples must be >= 16");
  if (!o.domain.empty()) ValidateDomain(o.domain, sys);
  Validate(o.integrator);
}

void AdvanceToPhaseZero(BatchIntegrator& integ, std::vector<double>& x,
                        const std::vector<double>& phase) {
  if (!integ.system().Forced()) return;
  const double omega = integ.system().ForcingFrequency();
  std::vector<double> d(phase.size()), u(phase.size(), 0.0);
  for (size_t i = 0; i < phase.size(); ++i) {
    const double p = std::fmod(phase[i], 2.0 * M_PI);
    d[i] = p == 0.0 ? 0.0 : (2.0 * M_PI - (p < 0.0 ? p + 2.0 * M_PI : p)) / omega;
  }
  integ.Advance(x, phase, u, d);
}

std::vector<double> OrbitMaxAbs(BatchIntegrator& integ, const std::vector<double>& p, int period,
                                int samples_per_period) {
  const double omega = integ.system().ForcingFrequency();
  const double dt = integ.system().SamplingPeriod() / samples_per_period;
  std::vector<double> x = p, m(p.size());
  for (size_t j = 0; j < p.size(); ++j) m[j] = std::abs(p[j]);
  double phase = 0.0;
  const double u = 0.0;
  for (int s = 0; s < period * samples_per_period; ++s) {
    integ.Advance(x, std::span<const double>(&phase, 1), std::span<const double>(&u, 1), dt);
    phase = AdvancePhase(phase, omega, dt);
    for (size_t j = 0; j < p.size(); ++j) m[j] = std::max(m[j], std::abs(x[j]));
  }
  return m;
}

namespace {

// a < b beyond 0.1% (of the larger magnitude, at least 1e-3 absolute): -1,
// b < a: 1, else 0.
int CompareRelative(double a, double b) {
  const double tol = 1e-3 * std::max({1.0, std::abs(a), std::abs(b)});
  return a < b - tol ? -1 : (b < a - tol ? 1 : 0);
}

std::vector<double> Centroid(const Attractor& a) {
  std::vector<double> c(a.points.empty() ? 0 : a.points[0].size(), 0.0);
  for (const auto& p : a.points)
    for (size_t j = 0; j < c.size(); ++j) c[j] += p[j] / a.points.size();
  return c;
}

}  // namespace

void OrderAndName(AttractorSet& set, bool forced) {
  auto before = [](const Attractor& a, const Attractor& b) {
    for (size_t j = 0; j < a.max_abs.size() && j < b.max_abs.size(); ++j)
      if (int c = CompareRelative(a.max_abs[j], b.max_abs[j])) return c < 0;
    const auto ca = Centroid(a), cb = Centroid(b);
    for (size_t j = 0; j < ca.size() && j < cb.size(); ++j)
      if (int c = CompareRelative(ca[j], cb[j])) return c < 0;
    return a.period < b.period;
  };
  auto& as = set.attractors;
  std::stable_sort(as.begin(), as.end(), before);
  const bool paper_names = forced && as.size() == 2 && !as[0].max_abs.empty() &&
                           CompareRelative(as[0].max_abs[0], as[1].max_abs[0]) != 0;
  for (size_t i = 0; i < as.size(); ++i)
    as[i].name = paper_names ? (i == 0 ? "SA" : "LA") : "A" + std::to_string(i + 1);
}

AttractorSet DiscoverAttractors(SystemPtr system, const DiscoveryOptions& o) {
  Validate(o, *system);
  const int dim = system->Dim();
  const Domain domain = o.domain.empty() ? system->DefaultDomain() : o.domain;
  BatchIntegrator integ(system, o.integrator);

  // Random states of the domain, brought to phase 0.
  Rng rng(o.seed);
  std::vector<double> x(static_cast<size_t>(o.samples) * dim), phase(o.samples, 0.0);
  for (int i = 0; i < o.samples; ++i) {
    for (int j = 0; j < dim; ++j) x[i * dim + j] = rng.Uniform(domain[j].lo, domain[j].hi);
    if (system->Forced()) phase[i] = rng.Uniform(domain[dim].lo, domain[dim].hi);
  }
  AdvanceToPhaseZero(integ, x, phase);
  const auto settled = RunUntilSettled(integ, domain, x, o.max_period, o.settle_tol, o.horizon);

  // Group coarse orbits; one representative per group. An autonomous
  // system's samples that the sampled map does not settle on one point are
  // limit-cycle candidates (their last states, with their counts).
  struct Group {
    Settled rep;
    int count = 0;
  };
  std::vector<Group> groups;
  std::vector<std::pair<std::vector<double>, int>> cycle_candidates;
  int undecided = 0, diverged = 0;
  for (const auto& s : settled) {
    if (s.diverged) {
      ++undecided;
      ++diverged;
      continue;
    }
    if (!system->Forced() && s.period != 1) {
      cycle_candidates.push_back({s.last, 1});
      continue;
    }
    if (s.period == 0) {
      ++undecided;
      continue;
    }
    bool merged = false;
    for (auto& g : groups)
      if (SameOrbit(g.rep.points, s.points, 100.0 * o.settle_tol)) {
        ++g.count;
        merged = true;
        break;
      }
    if (!merged) groups.push_back({s, 1});
  }

  // Refine each representative to refine_tol by further simulation.
  std::vector<double> reps;
  for (const auto& g : groups) reps.insert(reps.end(), g.rep.points.back().begin(),
                                           g.rep.points.back().end());
  const auto refined = RunUntilSettled(integ, domain, reps, o.max_period, o.refine_tol, o.horizon);

  AttractorSet set;
  set.discovery_samples = o.samples;
  set.undecided_samples = undecided;
  for (size_t g = 0; g < groups.size(); ++g) {
    Settled r = refined[g].period > 0 ? refined[g] : groups[g].rep;
    ReduceToMinimalPeriod(r, o.merge_tol);
    // Autonomous: a point that the sampled map keeps is a fixed point if the
    // state also stays there between samples (else an orbit whose period
    // divides the sampling period, kept as a period-1 orbit).
    const bool fixed_point = !system->Forced() && r.period == 1 &&
                             MovesLessThan(integ, r.points[0], o.merge_tol);
    if (!system->Forced() && !fixed_point) {
      cycle_candidates.push_back({r.points[0], groups[g].count});
      continue;
    }
    bool merged = false;
    for (auto& a : set.attractors)
      if (SameOrbit(a.points, r.points, o.merge_tol)) {
        a.samples += groups[g].count;
        merged = true;
        break;
      }
    if (merged) continue;
    Attractor a;
    a.period = fixed_point ? 0 : r.period;
    a.points = r.points;
    a.samples = groups[g].count;
    a.max_abs = fixed_point ? OrbitMaxAbs(integ, a.points[0], 0, o.max_abs_samples)
                            : OrbitMaxAbs(integ, a.points[0], a.period, o.max_abs_samples);
    set.attractors.push_back(std::move(a));
  }
  // Limit cycles: each candidate joins a cycle it lies near, or its own
  // cycle is found by first returns to a section.
  const double max_cycle_time = 100.0 * system->SamplingPeriod();
  for (const auto& [state, count] : cycle_candidates) {
    bool merged = false;
    for (auto& a : set.attractors)
      if (a.cycle_time > 0.0 &&
          DistanceToCycle(state.data(), a.points) < 100.0 * o.settle_tol) {
        a.samples += count;
        merged = true;
        break;
      }
    if (merged) continue;
    Cycle c = FindCycle(integ, state, max_cycle_time, o.refine_tol * 1e3, kCycleSamples);
    if (c.time <= 0.0) {
      undecided += count;
      continue;
    }
    // A "cycle" narrower than merge_tol is a focus approached on a spiral
    // (its sampled map turned by about 2 pi / k per period): a fixed point.
    if (CycleDiameter(c.points) < o.merge_tol) {
      std::vector<double> centre(dim, 0.0);
      for (const auto& q : c.points)
        for (int j = 0; j < dim; ++j) centre[j] += q[j] / c.points.size();
      bool known = false;
      for (auto& a : set.attractors)
        if (a.period == 0 && StateDistance(a.points[0].data(), centre.data(), dim) < o.merge_tol) {
          a.samples += count;
          known = true;
          break;
        }
      if (!known) {
        Attractor a;
        a.period = 0;
        a.points = {centre};
        a.samples = count;
        a.max_abs = OrbitMaxAbs(integ, centre, 0, o.max_abs_samples);
        set.attractors.push_back(std::move(a));
      }
      continue;
    }
    Attractor a;
    a.period = 1;
    a.cycle_time = c.time;
    a.points = std::move(c.points);
    a.samples = count;
    a.max_abs = OrbitMaxAbs(integ, a.points[0], 0, o.max_abs_samples);
    for (const auto& q : a.points)
      for (int j = 0; j < dim; ++j) a.max_abs[j] = std::max(a.max_abs[j], std::abs(q[j]));
    set.attractors.push_back(std::move(a));
  }
  set.undecided_samples = undecided;
  set.diverged_samples = diverged;
  set.parameters = ParamsText(*system);
  OrderAndName(set, system->Forced());
  return set;
}

}  // namespace attractor
