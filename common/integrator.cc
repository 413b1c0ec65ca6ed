#include "common/integrator.h"

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "common/errors.h"
#include "common/per_state_rk.h"

namespace attractor {
namespace {

// Max norm of the weighted error: max_i |e_i w_i|. Replaces SUNDIALS' RMS norm
// so that one badly resolved state in a large batch cannot hide behind the rest.
sunrealtype MaxWeightedNorm(N_Vector e, N_Vector w) {
  const sunindextype n = NV_LENGTH_S(e);
  const sunrealtype* ed = NV_DATA_S(e);
  const sunrealtype* wd = NV_DATA_S(w);
  sunrealtype m = 0.0;
  for (sunindextype i = 0; i < n; ++i) m = std::max(m, std::abs(ed[i] * wd[i]));
  return m;
}

void Check(int flag, const char* what) {
  if (flag < 0) throw std::runtime_error(std::string("SUNDIALS: ") + what + " failed (flag " +
                                         std::to_string(flag) + ")");
}

enum class Method { kErk, kCvodeAdams };

}  // namespace

// ARKODE and CVODE share these flag values (declared in per_state_rk.h).
std::string IntegrationFailureCause(int flag, const IntegratorOptions& o) {
  char tol[96];
  std::snprintf(tol, sizeof tol, "[integrator] rtol = %g, atol = %g", o.rtol, o.atol);
  switch (flag) {
    case ARK_TOO_MUCH_WORK:
      return "more than [integrator] max_steps = " + std::to_string(o.max_steps) +
             " steps before the next sample: the state diverged, or the system is too stiff for " +
             o.method;
    case ARK_TOO_MUCH_ACC:
      return std::string("too much accuracy requested: ") + tol +
             " are below what double precision can resolve (raise them)";
    case ARK_ERR_FAILURE:
      return std::string("the error test failed repeatedly (step size at its minimum) with ") + tol +
             ": the state diverged, or the tolerances are too tight";
    case CV_CONV_FAILURE:
      return "the corrector did not converge (" + o.method + "): the system may be stiff";
    default:
      return "state diverged or too many steps";
  }
}

std::string DescribeState(const DynamicalSystem& system, const double* x, double u, double phi) {
  const std::vector<std::string> names = system.Variables();
  std::string s;
  char buf[64];
  for (int j = 0; j < system.Dim(); ++j) {
    std::snprintf(buf, sizeof buf, "%s=%g, ", j < static_cast<int>(names.size()) ? names[j].c_str()
                                                                                 : "?", x[j]);
    s += buf;
  }
  if (system.Forced()) {
    std::snprintf(buf, sizeof buf, "phi=%g, ", phi);
    s += buf;
  }
  std::snprintf(buf, sizeof buf, "a=%g", u);
  return s + buf;
}

std::string DynamicalSystem::ExplainNonFinite(const double* x, double u, double phi) const {
  return "right-hand side of '" + Name() + "' is not finite at " + DescribeState(*this, x, u, phi);
}

void Validate(const IntegratorOptions& o) {
  if (o.method != "dp5" && !IsPerStateMethod(o.method) && o.method != "fehlberg8" &&
      o.method != "cvode-adams")
    throw InputError("unknown integrator method '" + o.method +
                     "' (known: dp5-per-state, dop853-per-state, dp5, fehlberg8, cvode-adams)");
  if (!(o.rtol > 0.0) || !std::isfinite(o.rtol))
    throw InputError("integrator rtol must be a finite number > 0");
  if (!(o.atol > 0.0) || !std::isfinite(o.atol))
    throw InputError("integrator atol must be a finite number > 0");
  if (o.max_steps <= 0) throw InputError("integrator max_steps must be > 0");
  if (!(o.initial_step >= 0.0) || !std::isfinite(o.initial_step))
    throw InputError("integrator initial_step must be a finite number >= 0");
}

double AdvancePhase(double phase0, double omega, double t) {
  double p = std::fmod(phase0 + omega * t, 2.0 * M_PI);
  if (p < 0.0) p += 2.0 * M_PI;
  if (p >= 2.0 * M_PI) p = 0.0;
  return p;
}

struct BatchIntegrator::Impl {
  SUNContext ctx = nullptr;
  Method method = Method::kErk;
  int erk_table = ARKODE_DORMAND_PRINCE_7_4_5;
  double t = 0.0;  // solver time reached by the last call
  void* mem = nullptr;
  N_Vector y = nullptr;
  SUNNonlinearSolver nls = nullptr;
  int n = -1;  // batch size the solver memory is built for
  IntegratorStats stats;
  IntegratorOptions options;  // for the failure messages
  // The per-state methods (none of the SUNDIALS members are used then).
  std::unique_ptr<PerStateRk> per_state;
  std::vector<double> durations;  // Advance's with one duration for all

  // Per-call inputs read by the RHS callback.
  const DynamicalSystem* system = nullptr;
  double omega = 0.0;
  bool uniform_scale = true;
  std::vector<double> cos0, sin0, u, scale, cos_phi, sin_phi;
  // Why the last non-finite derivative of this Evolve call was not finite
  // (DynamicalSystem::ExplainNonFinite), or empty.
  std::string nonfinite;

  ~Impl() { FreeSolver(); if (ctx) SUNContext_Free(&ctx); }

  void FreeSolver() {
    if (mem) {
      if (method == Method::kErk) ERKStepFree(&mem);
      else CVodeFree(&mem);
    }
    if (nls) SUNNonlinSolFree(nls);
    if (y) N_VDestroy(y);
    mem = nullptr;
    nls = nullptr;
    y = nullptr;
    n = -1;
  }

  // Integrates from t to tout (a stop time: no interpolation) and copies the
  // solution to x.
  void Evolve(double tout, std::span<double> x) {
    sunrealtype tret = 0.0;
    int flag;
    long s0 = 0, e0 = 0, s1 = 0, e1 = 0;
    nonfinite.clear();
    if (method == Method::kErk) {
      ERKStepGetNumSteps(mem, &s0);
      ERKStepGetNumRhsEvals(mem, &e0);
      Check(ERKStepSetStopTime(mem, tout), "ERKStepSetStopTime");
      flag = ERKStepEvolve(mem, tout, y, &tret, ARK_NORMAL);
      ERKStepGetNumSteps(mem, &s1);
      ERKStepGetNumRhsEvals(mem, &e1);
    } else {
      CVodeGetNumSteps(mem, &s0);
      CVodeGetNumRhsEvals(mem, &e0);
      Check(CVodeSetStopTime(mem, tout), "CVodeSetStopTime");
      flag = CVode(mem, tout, y, &tret, CV_NORMAL);
      CVodeGetNumSteps(mem, &s1);
      CVodeGetNumRhsEvals(mem, &e1);
    }
    stats.steps += s1 - s0;
    stats.rhs_evals += e1 - e0;
    stats.calls += 1;
    if (flag < 0) {
      // Rebuilt on the next Advance: the solver may be in an unusable state.
      FreeSolver();
      if (!nonfinite.empty())
        throw std::runtime_error(nonfinite + " (integration failed, SUNDIALS flag " +
                                 std::to_string(flag) + ")");
      throw std::runtime_error("integration failed (SUNDIALS flag " + std::to_string(flag) +
                               "): " + IntegrationFailureCause(flag, options));
    }
    t = tout;
    std::copy(NV_DATA_S(y), NV_DATA_S(y) + NV_LENGTH_S(y), x.begin());
  }

  // SUNDIALS' own messages are multi-line blocks on stderr; a failure reaches
  // the caller as one exception (the flag, and the state it failed at).
  static void QuietErrors(int, const char*, const char*, char*, void*) {}

  static int RhsCallback(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) {
    auto* self = static_cast<Impl*>(user_data);
    const int n = static_cast<int>(self->cos0.size());
    if (self->uniform_scale) {
      // One angle for the whole batch: cos(p0 + th) = cos p0 cos th - sin p0 sin th.
      const double th = self->omega * self->scale[0] * t;
      const double c = std::cos(th), s = std::sin(th);
      for (int i = 0; i < n; ++i) {
        self->cos_phi[i] = self->cos0[i] * c - self->sin0[i] * s;
        self->sin_phi[i] = self->sin0[i] * c + self->cos0[i] * s;
      }
    } else {
      for (int i = 0; i < n; ++i) {
        const double th = self->omega * self->scale[i] * t;
        const double c = std::cos(th), s = std::sin(th);
        self->cos_phi[i] = self->cos0[i] * c - self->sin0[i] * s;
        self->sin_phi[i] = self->sin0[i] * c + self->cos0[i] * s;
      }
    }
    self->system->Rhs(n, NV_DATA_S(y), self->u.data(), self->cos_phi.data(),
                      self->sin_phi.data(), self->scale.data(), NV_DATA_S(ydot));
    const double* yd = NV_DATA_S(ydot);
    for (sunindextype i = 0, m = NV_LENGTH_S(y); i < m; ++i)
      if (!std::isfinite(yd[i])) {
        self->Explain(static_cast<int>(i / self->system->Dim()), NV_DATA_S(y));
        return 1;  // recoverable: step is retried smaller
      }
    return 0;
  }

  // Records why state k's derivative (at the phases just computed) is not finite.
  void Explain(int k, const double* y) {
    double phi = 0.0;
    if (system->Forced()) {
      phi = std::atan2(sin_phi[k], cos_phi[k]);
      if (phi < 0.0) phi += 2.0 * M_PI;
    }
    nonfinite = system->ExplainNonFinite(y + static_cast<size_t>(k) * system->Dim(), u[k], phi);
  }

  void BuildSolver(int batch, int dim, const IntegratorOptions& o) {
    FreeSolver();
    options = o;
    y = N_VNew_Serial(static_cast<sunindextype>(batch) * dim, ctx);
    if (!y) throw std::runtime_error("SUNDIALS: N_VNew_Serial failed");
    y->ops->nvwrmsnorm = MaxWeightedNorm;
    N_VConst(0.0, y);
    if (method == Method::kErk) {
      mem = ERKStepCreate(RhsCallback, 0.0, y, ctx);
      if (!mem) throw std::runtime_error("SUNDIALS: ERKStepCreate failed");
      Check(ERKStepSetUserData(mem, this), "ERKStepSetUserData");
      Check(ERKStepSetErrHandlerFn(mem, QuietErrors, nullptr), "ERKStepSetErrHandlerFn");
      Check(ERKStepSStolerances(mem, o.rtol, o.atol), "ERKStepSStolerances");
      Check(ERKStepSetTableNum(mem, static_cast<ARKODE_ERKTableID>(erk_table)),
            "ERKStepSetTableNum");
      Check(ERKStepSetMaxNumSteps(mem, o.max_steps), "ERKStepSetMaxNumSteps");
    } else {
      mem = CVodeCreate(CV_ADAMS, ctx);
      if (!mem) throw std::runtime_error("SUNDIALS: CVodeCreate failed");
      Check(CVodeInit(mem, RhsCallback, 0.0, y), "CVodeInit");
      Check(CVodeSetUserData(mem, this), "CVodeSetUserData");
      Check(CVodeSetErrHandlerFn(mem, QuietErrors, nullptr), "CVodeSetErrHandlerFn");
      Check(CVodeSStolerances(mem, o.rtol, o.atol), "CVodeSStolerances");
      Check(CVodeSetMaxNumSteps(mem, o.max_steps), "CVodeSetMaxNumSteps");
      nls = SUNNonlinSol_FixedPoint(y, 0, ctx);
      if (!nls) throw std::runtime_error("SUNDIALS: SUNNonlinSol_FixedPoint failed");
      Check(CVodeSetNonlinearSolver(mem, nls), "CVodeSetNonlinearSolver");
    }
    n = batch;
  }
};

BatchIntegrator::BatchIntegrator(SystemPtr system, IntegratorOptions options)
    : system_(std::move(system)), options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  Validate(options_);
  Check(SUNContext_Create(nullptr, &impl_->ctx), "SUNContext_Create");
  impl_->system = system_.get();
  impl_->omega = system_->ForcingFrequency();
  if (IsPerStateMethod(options_.method))
    impl_->per_state = std::make_unique<PerStateRk>(*system_, options_);
  else if (options_.method == "cvode-adams") impl_->method = Method::kCvodeAdams;
  else if (options_.method == "fehlberg8") impl_->erk_table = ARKODE_FEHLBERG_13_7_8;
}

BatchIntegrator::~BatchIntegrator() = default;

IntegratorStats BatchIntegrator::stats() const {
  return impl_->per_state ? impl_->per_state->stats() : impl_->stats;
}

void BatchIntegrator::Advance(std::span<double> x, std::span<const double> phase0,
                              std::span<const double> u, double duration) {
  std::vector<double>& d = impl_->durations;  // kept: a control step does not allocate it
  d.assign(phase0.size(), duration);
  Advance(x, phase0, u, d);
}

void BatchIntegrator::Advance(std::span<double> x, std::span<const double> phase0,
                              std::span<const double> u, std::span<const double> duration) {
  const int dim = system_->Dim();
  const int n = static_cast<int>(phase0.size());
  if (static_cast<int>(u.size()) != n || static_cast<int>(duration.size()) != n ||
      static_cast<int>(x.size()) != n * dim)
    throw std::invalid_argument("BatchIntegrator::Advance: mismatched batch sizes");
  if (n == 0) return;
  double dmax = 0.0;
  for (double d : duration) {
    if (!(d >= 0.0) || !std::isfinite(d))
      throw std::invalid_argument("BatchIntegrator::Advance: duration must be finite and >= 0");
    dmax = std::max(dmax, d);
  }
  if (dmax == 0.0) return;
  Impl& m = *impl_;
  if (m.per_state) {
    m.per_state->Advance(x, phase0, u, duration);
    return;
  }
  if (m.n != n) m.BuildSolver(n, dim, options_);

  m.cos0.resize(n);
  m.sin0.resize(n);
  m.u.assign(u.begin(), u.end());
  m.scale.resize(n);
  m.cos_phi.resize(n);
  m.sin_phi.resize(n);
  m.uniform_scale = true;
  for (int i = 0; i < n; ++i) {
    m.cos0[i] = std::cos(phase0[i]);
    m.sin0[i] = std::sin(phase0[i]);
    m.scale[i] = duration[i] == dmax ? 1.0 : duration[i] / dmax;
    if (m.scale[i] != 1.0) m.uniform_scale = false;
  }
  std::copy(x.begin(), x.end(), NV_DATA_S(m.y));

  // The first step depends only on this call's inputs (never on earlier calls),
  // so a call's result does not depend on what the integrator did before.
  const double h0 = options_.initial_step > 0.0 ? std::min(options_.initial_step, dmax) : 0.0;
  if (m.method == Method::kErk) {
    Check(ERKStepReInit(m.mem, Impl::RhsCallback, 0.0, m.y), "ERKStepReInit");
    Check(ERKStepSetInitStep(m.mem, h0), "ERKStepSetInitStep");
  } else {
    Check(CVodeReInit(m.mem, 0.0, m.y), "CVodeReInit");
    Check(CVodeSetInitStep(m.mem, h0), "CVodeSetInitStep");
  }
  m.t = 0.0;
  m.Evolve(dmax, x);
}

void BatchIntegrator::Continue(std::span<double> x, double duration) {
  Impl& m = *impl_;
  const long states = m.per_state ? (m.per_state->has_states() ? m.per_state->size() : -1) : m.n;
  if (states < 0 || static_cast<long>(x.size()) != states * system_->Dim())
    throw std::invalid_argument("BatchIntegrator::Continue: no matching Advance before");
  if (!(duration > 0.0) || !std::isfinite(duration))
    throw std::invalid_argument("BatchIntegrator::Continue: duration must be finite and > 0");
  if (m.per_state) m.per_state->Continue(x, duration);
  else m.Evolve(m.t + duration, x);
}

}  // namespace attractor
