#include "common/per_state_rk.h"

#include <arkode/arkode.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace attractor {
namespace {

// Dormand–Prince 5(4) (Hairer, Norsett, Wanner, Solving ODEs I, DOPRI5).
constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561,
                 a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                 a65 = -5103.0 / 18656;
constexpr double a71 = 35.0 / 384, a73 = 500.0 / 1113, a74 = 125.0 / 192, a75 = -2187.0 / 6784,
                 a76 = 11.0 / 84;
// Error weights: fifth- minus fourth-order solution.
constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                 e6 = 22.0 / 525, e7 = -1.0 / 40;

// Dormand–Prince 8(5,3) (DOP853; the coefficients as SciPy's
// dop853_coefficients.py has them from Hairer's dop853.f): stage times, and
// per stage the nonzero a_sj with the stages j they weigh (1-based in the
// comments).
constexpr double kDop853C[12] = {0.0,
                                 0.05260015195876773,
                                 0.0789002279381516,
                                 0.1183503419072274,
                                 0.2816496580927726,
                                 0.3333333333333333,
                                 0.25,
                                 0.3076923076923077,
                                 0.6512820512820513,
                                 0.6,
                                 0.8571428571428571,
                                 1.0};
// Stage 2: k1. 3: k1 k2. 4: k1 k3. 5: k1 k3 k4. 6..12: k1, then k4 on.
constexpr double kA2[] = {0.05260015195876773};
constexpr double kA3[] = {0.0197250569845379, 0.0591751709536137};
constexpr double kA4[] = {0.02958758547680685, 0.08876275643042054};
constexpr double kA5[] = {0.2413651341592667, -0.8845494793282861, 0.924834003261792};
constexpr double kA6[] = {0.037037037037037035, 0.17082860872947386, 0.12546768756682242};
constexpr double kA7[] = {0.037109375, 0.17025221101954405, 0.06021653898045596, -0.017578125};
constexpr double kA8[] = {0.03709200011850479, 0.17038392571223998, 0.10726203044637328,
                          -0.015319437748624402, 0.008273789163814023};
constexpr double kA9[] = {0.6241109587160757, -3.3608926294469414, -0.868219346841726,
                          27.59209969944671,  20.154067550477894,  -43.48988418106996};
constexpr double kA10[] = {0.47766253643826434,  -2.4881146199716677, -0.590290826836843,
                           21.230051448181193,   15.279233632882423,  -33.28821096898486,
                           -0.020331201708508627};
constexpr double kA11[] = {-0.9371424300859873, 5.186372428844064,  1.0914373489967295,
                           -8.149787010746927,  -18.52006565999696, 22.739487099350505,
                           2.4936055526796523,  -3.0467644718982196};
constexpr double kA12[] = {2.273310147516538, -10.53449546673725, -2.0008720582248625,
                           -17.9589318631188, 27.94888452941996,  -2.8589982771350235,
                           -8.87285693353063, 12.360567175794303, 0.6433927460157636};
// The solution, the 5th and the 3rd order error, all of k1, k6 .. k12.
constexpr double kB[] = {0.054293734116568765, 4.450312892752409,  1.8915178993145003,
                         -5.801203960010585,   0.3111643669578199, -0.1521609496625161,
                         0.20136540080403034,  0.04471061572777259};
constexpr double kE5[] = {0.01312004499419488, -1.2251564463762044,  -0.4957589496572502,
                          1.6643771824549864,  -0.35032884874997366, 0.3341791187130175,
                          0.08192320648511571, -0.022355307863886294};
constexpr double kE3[] = {-0.18980075407240762, 4.450312892752409,   1.8915178993145003,
                          -5.801203960010585,   -0.4226823213237919, -0.1521609496625161,
                          0.20136540080403034,  0.02265179219836082};

// Step-size control: safety, PI exponents, factor limits (DOPRI5's and
// DOP853's defaults).
struct Controller {
  double expo1, beta, min_factor, max_factor;
};
constexpr double kSafety = 0.9;
constexpr double kDp5Beta = 0.04;
constexpr Controller kDp5Control{0.2 - kDp5Beta * 0.75, kDp5Beta, 0.2, 10.0};
constexpr Controller kDop853Control{1.0 / 8, 0.0, 0.333, 6.0};
// A state whose step is rejected for a non-finite derivative this many
// times in a row fails; each retry quarters the step.
constexpr int kMaxNonFinite = 10;

// log2 and 2^y to about 1e-6 relative, branch-free and vectorizable: the step
// controller's powers need a few digits, and libm's pow does not vectorize.
// REQUIRES: x normal and positive; |y| < 1000.
inline double Log2Approx(double x) {
  const uint64_t bits = std::bit_cast<uint64_t>(x);
  const double e = static_cast<double>(static_cast<int64_t>(bits >> 52) - 1023);
  const double m = std::bit_cast<double>((bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL);
  // ln m = 2 atanh t, t = (m - 1) / (m + 1) in [0, 1/3).
  const double t = (m - 1.0) / (m + 1.0), t2 = t * t;
  const double ln = 2.0 * t * (1.0 + t2 * (1.0 / 3 + t2 * (1.0 / 5 + t2 * (1.0 / 7 + t2 / 9))));
  return e + ln * 1.4426950408889634;
}

inline double Exp2Approx(double y) {
  const double n = std::floor(y);
  const double f = (y - n) * 0.6931471805599453;  // 2^(y-n) = e^f, f in [0, ln 2)
  const double p =
      1.0 + f * (1.0 + f * (0.5 + f * (1.0 / 6 + f * (1.0 / 24 + f * (1.0 / 120 + f / 720)))));
  const uint64_t bits = static_cast<uint64_t>(static_cast<int64_t>(n) + 1023) << 52;
  return p * std::bit_cast<double>(bits);
}

// The step-size controller c for m states: error err[i] of step hs[i] (a
// rejection before it: rejected[i] = 1) gives accepted[i] (0 or 1), the next
// step hnew[i] and the PI memory facold[i]. A function of its own so that
// restrict lets the loop vectorize.
void Control(const Controller c, int m, const double* __restrict err, const double* __restrict hs,
             const double* __restrict rejected, double* __restrict facold, double* __restrict hnew,
             double* __restrict accepted) {
  for (int i = 0; i < m; ++i) {
    const double e = err[i];
    const bool finite = e <= DBL_MAX;
    const double le = Log2Approx(std::min(std::max(finite ? e : 1.0, 1e-300), 1e300));
    const double fac11 = Exp2Approx(c.expo1 * le);
    const bool accept = e <= 1.0;
    // Accepted: PI control; h grows at most max_factor times, and not right
    // after a rejection.
    double fac = Exp2Approx(c.expo1 * le - c.beta * Log2Approx(facold[i])) / kSafety;
    fac = std::min(std::max(fac, 1.0 / c.max_factor), 1.0 / c.min_factor);
    double hacc = hs[i] / fac;
    hacc = rejected[i] != 0.0 ? std::min(hacc, hs[i]) : hacc;
    // Rejected: shrink by at most 1 / min_factor; a non-finite step by 4x.
    const double hrej =
        finite ? hs[i] / std::min(1.0 / c.min_factor, fac11 / kSafety) : 0.25 * hs[i];
    hnew[i] = accept ? hacc : hrej;
    accepted[i] = accept ? 1.0 : 0.0;
    facold[i] = accept ? std::max(e, 1e-4) : facold[i];
  }
}

inline void SinCos(double a, double* s, double* c) {
  // pi/2 in three parts (fdlibm's pio2_1, pio2_2, pio2_3): k * part1 is exact
  // for |k| < 2^20.
  constexpr double kTwoOverPi = 0.63661977236758134308;
  constexpr double p1 = 1.57079632673412561417e+00, p2 = 6.07710050650619224932e-11,
                   p3 = 2.02226624871116645580e-21;
  const double k = std::floor(a * kTwoOverPi + 0.5);
  const double r = ((a - k * p1) - k * p2) - k * p3;  // |r| <= pi/4 (+ rounding)
  const double r2 = r * r;
  // Taylor series to r^15 and r^16: the first omitted terms are below 5e-17.
  const double sp =
      r + r * r2 *
              (-1.0 / 6 +
               r2 * (1.0 / 120 +
                     r2 * (-1.0 / 5040 +
                           r2 * (1.0 / 362880 +
                                 r2 * (-1.0 / 39916800 + r2 * (1.0 / 6227020800.0 +
                                                               r2 * (-1.0 / 1307674368000.0)))))));
  const double cp =
      1.0 - 0.5 * r2 +
      r2 * r2 *
          (1.0 / 24 +
           r2 * (-1.0 / 720 +
                 r2 * (1.0 / 40320 +
                       r2 * (-1.0 / 3628800 +
                             r2 * (1.0 / 479001600 +
                                   r2 * (-1.0 / 87178291200.0 + r2 * (1.0 / 20922789888000.0)))))));
  // Quadrant k mod 4 (exact in double): odd quadrants swap sine and cosine;
  // the signs follow. Single selects, so that the loops vectorize.
  const double q = k - 4.0 * std::floor(k * 0.25);
  const bool odd = (q == 1.0) | (q == 3.0);
  const double ss = q >= 2.0 ? -1.0 : 1.0;
  const double cs = (q == 1.0) | (q == 2.0) ? -1.0 : 1.0;
  *s = ss * (odd ? cp : sp);
  *c = cs * (odd ? sp : cp);
}

// out[e] = y[e] + h[e] * sum_q a[q] k[q][e] for e < n: one pass, the sum
// unrolled (Q is known), vectorized over e.
template <size_t Q>
void Combine(size_t n, const double* __restrict y, const double* __restrict h, const double (&a)[Q],
             const std::array<const double*, Q>& k, double* __restrict out) {
  for (size_t e = 0; e < n; ++e) {
    double sum = 0.0;
    for (size_t q = 0; q < Q; ++q) sum += a[q] * k[q][e];
    out[e] = y[e] + h[e] * sum;
  }
}

// err[i] = max over the d components of slot i of w (m * d values).
void MaxPerSlot(int m, int d, const double* w, double* err) {
  for (int i = 0; i < m; ++i) err[i] = w[i * d];
  for (int j = 1; j < d; ++j)
    for (int i = 0; i < m; ++i) err[i] = std::max(err[i], w[i * d + j]);
}

}  // namespace

void PerStateSinCos(double a, double* s, double* c) { SinCos(a, s, c); }

bool IsPerStateMethod(const std::string& method) {
  return method == "dp5-per-state" || method == "dop853-per-state";
}

PerStateRk::PerStateRk(const DynamicalSystem& system, const IntegratorOptions& options)
    : system_(system),
      options_(options),
      dop853_(options.method == "dop853-per-state"),
      stages_(dop853_ ? 13 : 7),
      dim_(system.Dim()),
      omega_(system.ForcingFrequency()) {}

void PerStateRk::Advance(std::span<double> x, std::span<const double> phase0,
                         std::span<const double> u, std::span<const double> duration) {
  const int n = static_cast<int>(phase0.size());
  double dmax = 0.0;
  for (double d : duration) dmax = std::max(dmax, d);
  n_ = n;
  phase0_.assign(phase0.begin(), phase0.end());
  u_.assign(u.begin(), u.end());
  scale_.resize(n);
  t_.assign(n, 0.0);
  tend_.assign(duration.begin(), duration.end());
  h_.resize(n);
  facold_.assign(n, 1e-4);
  k1_.resize(static_cast<size_t>(n) * dim_);
  steps_.assign(n, 0);
  index_.clear();
  for (int i = 0; i < n; ++i) {
    scale_[i] = dmax > 0.0 ? duration[i] / dmax : 0.0;
    h_[i] = options_.initial_step > 0.0 ? std::min(options_.initial_step, duration[i]) : 0.0;
    if (duration[i] > 0.0) index_.push_back(i);
  }
  Run(x, /*fresh=*/true);
}

void PerStateRk::Continue(std::span<double> x, double duration) {
  index_.clear();
  for (int i = 0; i < n_; ++i) {
    if (scale_[i] == 0.0) continue;
    tend_[i] += scale_[i] * duration;
    steps_[i] = 0;
    index_.push_back(i);
  }
  Run(x, /*fresh=*/false);
}

void PerStateRk::Rhs(int m, const double* tt, const double* y, double* dydt) {
  if (omega_ > 0.0) {
    const double w = omega_;
    const double* phase0 = sphase_.data();
    double *sn = ssin_.data(), *cs = scos_.data();
    for (int i = 0; i < m; ++i) SinCos(phase0[i] + w * tt[i], &sn[i], &cs[i]);
  }
  system_.Rhs(m, y, su_.data(), scos_.data(), ssin_.data(), sones_.data(), dydt);
  stats_.rhs_evals += m;
}

void PerStateRk::RhsAtStepEnd(int m, const double* y, double* dydt) {
  // The last stage was at t + h already: its sines and cosines are the end's
  // but where a last step lands on its end time instead.
  for (int i = 0; i < m; ++i) {
    if (!slast_[i]) continue;
    stt_[i] = stend_[i];
    if (omega_ > 0.0) SinCos(sphase_[i] + omega_ * stend_[i], &ssin_[i], &scos_[i]);
  }
  system_.Rhs(m, y, su_.data(), scos_.data(), ssin_.data(), sones_.data(), dydt);
  stats_.rhs_evals += m;
}

void PerStateRk::Fail(const std::string& cause) {
  n_ = -1;  // nothing to continue
  throw std::runtime_error(cause);
}

void PerStateRk::Run(std::span<double> x, bool fresh) {
  const int d = dim_;
  int m = static_cast<int>(index_.size());
  stats_.calls += 1;
  if (m == 0) return;
  const size_t md = static_cast<size_t>(m) * d;
  for (auto* v :
       {&st_, &stend_, &sh_, &sfacold_, &sphase_, &su_, &stt_, &scos_, &ssin_, &serr_, &shnew_})
    v->resize(m);
  sones_.assign(m, 1.0);
  saccept_.resize(m);
  srejected_.assign(m, 0);
  slast_.resize(m);
  ssteps_.resize(m);
  snonfinite_.assign(m, 0);
  for (auto* v : {&sy_, &shx_, &synew_, &sacc_}) v->resize(md);
  if (dop853_) sacc3_.resize(md);
  for (int s = 0; s < stages_; ++s) sk_[s].resize(md);
  for (int s = 0; s + 2 < stages_; ++s) stmp_[s].resize(md);

  // Load the active states into slots.
  for (int i = 0; i < m; ++i) {
    const int k = index_[i];
    st_[i] = t_[k];
    stend_[i] = tend_[k];
    sh_[i] = h_[k];
    sfacold_[i] = facold_[k];
    sphase_[i] = phase0_[k];
    su_[i] = u_[k];
    ssteps_[i] = steps_[k];
    for (int j = 0; j < d; ++j) {
      sy_[i * d + j] = x[static_cast<size_t>(k) * d + j];
      sk_[0][i * d + j] = k1_[static_cast<size_t>(k) * d + j];
    }
  }
  const double rtol = options_.rtol, atol = options_.atol;
  // Tolerances below what double precision resolves at a state's values.
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < d; ++j) {
      const double y = std::abs(sy_[i * d + j]);
      if (DBL_EPSILON * y > atol + rtol * y)
        Fail("integration failed: " + IntegrationFailureCause(ARK_TOO_MUCH_ACC, options_));
    }

  if (fresh) {
    Rhs(m, st_.data(), sy_.data(), sk_[0].data());
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < d; ++j)
        if (!std::isfinite(sk_[0][i * d + j]))
          Fail(system_.ExplainNonFinite(&sy_[i * d], su_[i], omega_ > 0.0 ? sphase_[i] : 0.0) +
               " (integration failed at the start of the interval)");
    EstimateInitialSteps(m);
  }

  while (m > 0) {
    // The step of each slot; the last one lands on its end time exactly.
    for (int i = 0; i < m; ++i) {
      const double rem = stend_[i] - st_[i];
      const bool last = st_[i] + 1.01 * sh_[i] >= stend_[i];
      sh_[i] = last ? rem : sh_[i];
      slast_[i] = last;
    }
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < d; ++j) shx_[i * d + j] = sh_[i];

    if (dop853_) {
      Dop853Step(m);
    } else {
      Dp5Step(m);
    }
    const double* yn = synew_.data();
    double* k1 = sk_[0].data();
    const double* knew = sk_[stages_ - 1].data();
    const double* err = serr_.data();

    // The controller: accept or reject, and the next step size.
    Control(dop853_ ? kDop853Control : kDp5Control, m, err, sh_.data(), srejected_.data(),
            sfacold_.data(), shnew_.data(), saccept_.data());
    stats_.steps += m;
    for (int i = 0; i < m; ++i) {
      snonfinite_[i] = err[i] <= DBL_MAX ? 0 : snonfinite_[i] + 1;
      const bool accepted = saccept_[i] != 0.0;
      // A state that is not done fails when its next step underflows or it
      // ran out of steps; named by its non-finite derivative if its last
      // attempt had one (the stage data are still this step's).
      if (!(accepted && slast_[i])) {
        const double t = accepted ? st_[i] + sh_[i] : st_[i];
        const bool tiny =
            !(shnew_[i] > 4.0 * DBL_EPSILON * std::max(std::abs(t), std::abs(stend_[i])));
        const bool out_of_steps = ssteps_[i] + 1 > options_.max_steps;
        if (snonfinite_[i] >= kMaxNonFinite || (snonfinite_[i] > 0 && (tiny || out_of_steps)))
          FailNonFinite(i);
        if (tiny) Fail("integration failed: " + IntegrationFailureCause(ARK_ERR_FAILURE, options_));
      }
      if (++ssteps_[i] > options_.max_steps)
        Fail("integration failed: " + IntegrationFailureCause(ARK_TOO_MUCH_WORK, options_));
      srejected_[i] = saccept_[i] != 0.0 ? 0.0 : 1.0;
      if (saccept_[i] == 0.0) {
        sh_[i] = shnew_[i];
        continue;
      }
      st_[i] = slast_[i] ? stend_[i] : st_[i] + sh_[i];
      sh_[i] = shnew_[i];
      for (int j = 0; j < d; ++j) {
        sy_[i * d + j] = yn[i * d + j];
        k1[i * d + j] = knew[i * d + j];
      }
    }

    // Finished slots: save them and fill the hole with the last slot.
    for (int i = 0; i < m;) {
      if (!(saccept_[i] != 0.0 && slast_[i])) {
        ++i;
        continue;
      }
      const int k = index_[i];
      t_[k] = st_[i];
      h_[k] = sh_[i];
      facold_[k] = sfacold_[i];
      steps_[k] = ssteps_[i];
      for (int j = 0; j < d; ++j) {
        x[static_cast<size_t>(k) * d + j] = sy_[i * d + j];
        k1_[static_cast<size_t>(k) * d + j] = k1[i * d + j];
      }
      MoveSlot(m - 1, i);
      --m;
    }
  }
}

void PerStateRk::Dp5Step(int m) {
  const int d = dim_;
  const size_t n = static_cast<size_t>(m) * d;
  const double rtol = options_.rtol, atol = options_.atol;
  const double* h = shx_.data();
  const double* y = sy_.data();
  double* k1 = sk_[0].data();
  double *k2 = sk_[1].data(), *k3 = sk_[2].data(), *k4 = sk_[3].data(), *k5 = sk_[4].data(),
         *k6 = sk_[5].data(), *k7 = sk_[6].data();
  double* yn = synew_.data();
  auto stage_time = [&](double c) {
    for (int i = 0; i < m; ++i) stt_[i] = st_[i] + c * sh_[i];
  };
  double* y2 = stmp_[0].data();
  for (size_t e = 0; e < n; ++e) y2[e] = y[e] + h[e] * (a21 * k1[e]);
  stage_time(c2);
  Rhs(m, stt_.data(), y2, k2);
  double* y3 = stmp_[1].data();
  for (size_t e = 0; e < n; ++e) y3[e] = y[e] + h[e] * (a31 * k1[e] + a32 * k2[e]);
  stage_time(c3);
  Rhs(m, stt_.data(), y3, k3);
  double* y4 = stmp_[2].data();
  for (size_t e = 0; e < n; ++e) y4[e] = y[e] + h[e] * (a41 * k1[e] + a42 * k2[e] + a43 * k3[e]);
  stage_time(c4);
  Rhs(m, stt_.data(), y4, k4);
  double* y5 = stmp_[3].data();
  for (size_t e = 0; e < n; ++e)
    y5[e] = y[e] + h[e] * (a51 * k1[e] + a52 * k2[e] + a53 * k3[e] + a54 * k4[e]);
  stage_time(c5);
  Rhs(m, stt_.data(), y5, k5);
  double* y6 = stmp_[4].data();
  for (size_t e = 0; e < n; ++e)
    y6[e] = y[e] + h[e] * (a61 * k1[e] + a62 * k2[e] + a63 * k3[e] + a64 * k4[e] + a65 * k5[e]);
  stage_time(1.0);
  Rhs(m, stt_.data(), y6, k6);
  for (size_t e = 0; e < n; ++e)
    yn[e] = y[e] + h[e] * (a71 * k1[e] + a73 * k3[e] + a74 * k4[e] + a75 * k5[e] + a76 * k6[e]);
  RhsAtStepEnd(m, yn, k7);

  // Weighted error, max norm over each state's components; NaN counts as
  // infinite (a step that is not finite).
  double* w = sacc_.data();
  for (size_t e = 0; e < n; ++e) {
    const double err =
        h[e] * (e1 * k1[e] + e3 * k3[e] + e4 * k4[e] + e5 * k5[e] + e6 * k6[e] + e7 * k7[e]);
    const double r = std::abs(err) / (atol + rtol * std::max(std::abs(y[e]), std::abs(yn[e])));
    w[e] = r != r ? HUGE_VAL : r;
  }
  MaxPerSlot(m, d, w, serr_.data());
}

void PerStateRk::Dop853Step(int m) {
  const int d = dim_;
  const size_t n = static_cast<size_t>(m) * d;
  const double rtol = options_.rtol, atol = options_.atol;
  const double* h = shx_.data();
  const double* y = sy_.data();
  const double* k[13];
  for (int s = 0; s < 13; ++s) k[s] = sk_[s].data();
  // Stage s (2..12) from the stages its row weighs, at t + c_s h.
  auto stage = [&](int s, auto&& a, auto&& ks) {
    double* ys = stmp_[s - 2].data();
    Combine(n, y, h, a, ks, ys);
    for (int i = 0; i < m; ++i) stt_[i] = st_[i] + kDop853C[s - 1] * sh_[i];
    Rhs(m, stt_.data(), ys, sk_[s - 1].data());
  };
  using P = const double*;
  stage(2, kA2, std::array<P, 1>{k[0]});
  stage(3, kA3, std::array<P, 2>{k[0], k[1]});
  stage(4, kA4, std::array<P, 2>{k[0], k[2]});
  stage(5, kA5, std::array<P, 3>{k[0], k[2], k[3]});
  stage(6, kA6, std::array<P, 3>{k[0], k[3], k[4]});
  stage(7, kA7, std::array<P, 4>{k[0], k[3], k[4], k[5]});
  stage(8, kA8, std::array<P, 5>{k[0], k[3], k[4], k[5], k[6]});
  stage(9, kA9, std::array<P, 6>{k[0], k[3], k[4], k[5], k[6], k[7]});
  stage(10, kA10, std::array<P, 7>{k[0], k[3], k[4], k[5], k[6], k[7], k[8]});
  stage(11, kA11, std::array<P, 8>{k[0], k[3], k[4], k[5], k[6], k[7], k[8], k[9]});
  stage(12, kA12, std::array<P, 9>{k[0], k[3], k[4], k[5], k[6], k[7], k[8], k[9], k[10]});
  // The new states and their derivatives (the next step's first stage).
  const std::array<P, 8> kb{k[0], k[5], k[6], k[7], k[8], k[9], k[10], k[11]};
  double* yn = synew_.data();
  Combine(n, y, h, kB, kb, yn);
  RhsAtStepEnd(m, yn, sk_[12].data());

  // The 5th and 3rd order error estimates (without the factor h), weighted,
  // max norm over each state's components; NaN counts as infinite.
  double *w5 = sacc_.data(), *w3 = sacc3_.data();
  for (size_t e = 0; e < n; ++e) {
    double s5 = 0.0, s3 = 0.0;
    for (size_t q = 0; q < kb.size(); ++q) {
      s5 += kE5[q] * kb[q][e];
      s3 += kE3[q] * kb[q][e];
    }
    const double sc = atol + rtol * std::max(std::abs(y[e]), std::abs(yn[e]));
    const double r5 = std::abs(s5) / sc, r3 = std::abs(s3) / sc;
    w5[e] = r5 != r5 ? HUGE_VAL : r5;
    w3[e] = r3 != r3 ? HUGE_VAL : r3;
  }
  double* err = serr_.data();
  double* err3 = shnew_.data();  // scratch: the controller writes it afterwards
  MaxPerSlot(m, d, w5, err);
  MaxPerSlot(m, d, w3, err3);
  // err5^2 / sqrt(err5^2 + 0.01 err3^2), times h: hypot does not overflow.
  for (int i = 0; i < m; ++i) {
    const double e5 = err[i], e3 = err3[i];
    if (!(e5 <= DBL_MAX && e3 <= DBL_MAX)) {
      err[i] = HUGE_VAL;
      continue;
    }
    const double denom = std::hypot(e5, 0.1 * e3);
    err[i] = denom > 0.0 ? sh_[i] * e5 * (e5 / denom) : 0.0;
  }
}

void PerStateRk::MoveSlot(int from, int to) {
  if (from == to) return;
  const int d = dim_;
  index_[to] = index_[from];
  st_[to] = st_[from];
  stend_[to] = stend_[from];
  sh_[to] = sh_[from];
  sfacold_[to] = sfacold_[from];
  sphase_[to] = sphase_[from];
  su_[to] = su_[from];
  ssteps_[to] = ssteps_[from];
  srejected_[to] = srejected_[from];
  snonfinite_[to] = snonfinite_[from];
  saccept_[to] = saccept_[from];
  slast_[to] = slast_[from];
  for (int j = 0; j < d; ++j) {
    sy_[to * d + j] = sy_[from * d + j];
    sk_[0][to * d + j] = sk_[0][from * d + j];
  }
}

void PerStateRk::EstimateInitialSteps(int m) {
  // Hairer's starting step (DOPRI5 hinit) for the slots without one.
  const int d = dim_;
  bool any = false;
  for (int i = 0; i < m; ++i) any = any || sh_[i] == 0.0;
  if (!any) return;
  const double rtol = options_.rtol, atol = options_.atol;
  std::vector<double> h0(m);
  for (int i = 0; i < m; ++i) {
    double dnf = 0.0, dny = 0.0;
    for (int j = 0; j < d; ++j) {
      const double sk = atol + rtol * std::abs(sy_[i * d + j]);
      dnf = std::max(dnf, std::abs(sk_[0][i * d + j]) / sk);
      dny = std::max(dny, std::abs(sy_[i * d + j]) / sk);
    }
    double h = (dnf <= 1e-10 || dny <= 1e-10) ? 1e-6 : 0.01 * dny / dnf;
    h0[i] = std::min(h, stend_[i] - st_[i]);
    for (int j = 0; j < d; ++j) stmp_[0][i * d + j] = sy_[i * d + j] + h0[i] * sk_[0][i * d + j];
    stt_[i] = st_[i] + h0[i];
  }
  Rhs(m, stt_.data(), stmp_[0].data(), sk_[1].data());
  for (int i = 0; i < m; ++i) {
    if (sh_[i] != 0.0) continue;
    double der2 = 0.0, dnf = 0.0;
    for (int j = 0; j < d; ++j) {
      const double sk = atol + rtol * std::abs(sy_[i * d + j]);
      der2 = std::max(der2, std::abs(sk_[1][i * d + j] - sk_[0][i * d + j]) / sk);
      dnf = std::max(dnf, std::abs(sk_[0][i * d + j]) / sk);
    }
    der2 /= h0[i];
    const double der = std::max(der2, dnf);
    const double h1 =
        der <= 1e-15 ? std::max(1e-6, h0[i] * 1e-3) : std::pow(0.01 / der, dop853_ ? 1.0 / 8 : 0.2);
    double h = std::min(100.0 * h0[i], h1);
    if (!std::isfinite(h) || !(h > 0.0)) h = h0[i];
    sh_[i] = std::min(h, stend_[i] - st_[i]);
  }
}

void PerStateRk::FailNonFinite(int i) {
  // The first stage whose derivative was not finite names the state.
  const int d = dim_;
  constexpr double kDp5C[7] = {0.0, c2, c3, c4, c5, 1.0, 1.0};
  for (int s = 1; s < stages_; ++s)
    for (int j = 0; j < d; ++j)
      if (!std::isfinite(sk_[s][i * d + j])) {
        const bool last = s == stages_ - 1;
        const double* y = last ? &synew_[i * d] : &stmp_[s - 1][i * d];
        const double c = last ? 1.0 : (dop853_ ? kDop853C[s] : kDp5C[s]);
        double phi = 0.0;
        if (omega_ > 0.0) {
          phi = std::fmod(sphase_[i] + omega_ * (st_[i] + c * sh_[i]), 2.0 * M_PI);
          if (phi < 0.0) phi += 2.0 * M_PI;
        }
        Fail(system_.ExplainNonFinite(y, su_[i], phi) +
             " (integration failed: still not finite after the step was quartered " +
             std::to_string(kMaxNonFinite) + " times)");
      }
  Fail("integration failed: the state became non-finite (the error estimate is NaN or infinite)");
}

}  // namespace attractor
