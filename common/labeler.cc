#include "common/labeler.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/errors.h"

namespace attractor {
void Validate(const LabelerOptions& o) {
  if (!(o.horizon > 0.0)) throw InputError("labeler horizon must be > 0");
  if (!(o.capture_radius > 0.0)) throw InputError("labeler capture_radius must be > 0");
  if (o.capture_periods < 1) throw InputError("labeler capture_periods must be >= 1");
  if (o.batch < 1) throw InputError("labeler batch must be >= 1");
  Validate(o.integrator);
}

GroundTruthLabeler::GroundTruthLabeler(SystemPtr system, AttractorSet attractors,
                                       LabelerOptions options)
    : system_(system),
      attractors_(std::move(attractors)),
      options_(options),
      radius_(options.capture_radius),
      integrator_(system, options.integrator) {
  Validate(options_);
  if (attractors_.attractors.empty()) throw InputError("labeler needs at least one attractor");
  const int dim = system_->Dim();
  const auto& as = attractors_.attractors;
  for (size_t a = 0; a < as.size(); ++a)
    for (size_t b = a + 1; b < as.size(); ++b)
      for (const auto& p : as[a].points)
        for (const auto& q : as[b].points)
          radius_ = std::min(radius_, 0.1 * StateDistance(p.data(), q.data(), dim));
}

void GroundTruthLabeler::Classify(std::span<const double> obs, std::span<int> labels) {
  std::vector<attractor::Label> out(labels.size());
  Label(obs, out);
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = out[i].attractor;
}

void GroundTruthLabeler::Label(std::span<const double> obs, std::span<attractor::Label> out) {
  const size_t od = system_->ObsDim();
  if (obs.size() != out.size() * od)
    throw std::invalid_argument("GroundTruthLabeler::Label: obs and out sizes differ");
  for (size_t s = 0; s < out.size(); s += options_.batch) {
    const size_t m = std::min<size_t>(options_.batch, out.size() - s);
    LabelChunk(obs.subspan(s * od, m * od), out.subspan(s, m));
  }
}

void GroundTruthLabeler::LabelChunk(std::span<const double> obs,
                                    std::span<attractor::Label> out) {
  const int dim = system_->Dim();
  const int n = static_cast<int>(out.size());
  const double omega = system_->ForcingFrequency();
  const double period = system_->SamplingPeriod();
  const int od = system_->ObsDim();

  // Bring every state to phase 0 (forced systems), remembering the time that took.
  std::vector<double> x(static_cast<size_t>(n) * dim), phase(n), t0(n, 0.0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < dim; ++j) x[i * dim + j] = obs[i * od + j];
    phase[i] = ObsPhase(*system_, &obs[i * od]);
    if (!std::isfinite(phase[i]))
      throw std::invalid_argument("GroundTruthLabeler: non-finite observation");
    if (!system_->Forced()) continue;
    double p = std::fmod(phase[i], 2.0 * M_PI);
    if (p < 0.0) p += 2.0 * M_PI;
    t0[i] = p == 0.0 ? 0.0 : (2.0 * M_PI - p) / omega;
  }
  AdvanceToPhaseZero(integrator_, x, phase);

  struct Active {
    int index;
    int candidate = kUndecided;  // attractor currently captured by
    int captured = 0;            // consecutive captured, contracting periods
    double distance = 0.0;       // to the candidate at the last period
  };
  std::vector<Active> active;
  for (int i = 0; i < n; ++i) {
    out[i] = {kUndecided, t0[i]};
    active.push_back({i});
  }
  const auto& as = attractors_.attractors;
  double t = 0.0;
  // States in the solver: the active ones plus captured ones not yet dropped.
  // The solver is restarted only when fewer than half of them are still active.
  std::vector<int> in_solver;
  std::vector<double> xs;
  bool first = true, restart = true;
  while (!active.empty()) {
    if (!first) {
      if (t + period > options_.horizon + 1e-9) break;
      if (restart) {
        in_solver.clear();
        for (const auto& a : active) in_solver.push_back(a.index);
        const int m = static_cast<int>(in_solver.size());
        xs.resize(static_cast<size_t>(m) * dim);
        for (int k = 0; k < m; ++k) std::copy_n(&x[in_solver[k] * dim], dim, &xs[k * dim]);
        std::vector<double> zeros(m, 0.0);
        integrator_.Advance(xs, zeros, zeros, period);
        restart = false;
      } else {
        integrator_.Continue(xs, period);
      }
      for (size_t k = 0; k < in_solver.size(); ++k)
        std::copy_n(&xs[k * dim], dim, &x[in_solver[k] * dim]);
      t += period;
    }
    first = false;
    std::vector<Active> still;
    for (auto& a : active) {
      const double* p = &x[a.index * dim];
      int near = kUndecided;
      double dist = 0.0;
      for (size_t k = 0; k < as.size() && near == kUndecided; ++k) {
        if (as[k].cycle_time > 0.0) {
          if ((dist = DistanceTo(p, as[k])) < radius_) near = static_cast<int>(k);
          continue;
        }
        for (const auto& q : as[k].points)
          if ((dist = StateDistance(p, q.data(), dim)) < radius_) {
            near = static_cast<int>(k);
            break;
          }
      }
      // Captured: near the same attractor again and closer than last period
      // (for a period-k orbit the nearest point changes; the distance to the
      // orbit still shrinks on a stable attractor).
      // (A state already on the attractor, within integration noise, counts.)
      // The distance to a sampled limit cycle's polyline does not shrink
      // monotonically along the cycle: there, staying near counts.
      const bool cycle = near != kUndecided && as[near].cycle_time > 0.0;
      if (near != kUndecided && near == a.candidate &&
          (cycle || dist < a.distance || dist < 1e-6)) {
        ++a.captured;
      } else {
        a.candidate = near;
        a.captured = near == kUndecided ? 0 : 1;
      }
      a.distance = dist;
      if (a.captured >= options_.capture_periods) {
        out[a.index] = {a.candidate, t0[a.index] + t};
      } else {
        still.push_back(a);
      }
    }
    active = std::move(still);
    if (2 * active.size() < in_solver.size()) restart = true;
  }
  for (const auto& a : active) out[a.index] = {kUndecided, t0[a.index] + t};
}

}  // namespace attractor
