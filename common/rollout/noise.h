// Exploration noise on the normalized action, one process per environment,
// restarted with every episode (the paper's "initialize a random process").
//   ou:       n <- n + theta (0 - n) + sigma N(0, 1)   (per control step)
//   gaussian: n  = sigma N(0, 1), independent per step
//   forcing:  n  = sigma sin(omega t + psi), t the control time, omega the
//             system's forcing frequency, the phase psi uniform in [0, 2 pi)
//             per episode (theta is not used): a drive at the forcing
//             frequency with a random phase (forced systems only; README
//             "Bring your own system", A1 -> A4)
//   none:     n  = 0
// The applied action is clip(bound * (pi(s) + n), -bound, bound). Default: OU
// theta 0.15, sigma 0.3: white noise of the same size almost never leaves an
// attractor at F = 4, correlated noise does (measured; README).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "common/dynamical_system.h"
#include "common/errors.h"
#include "common/rng.h"

namespace attractor {

struct NoiseConfig {
  std::string kind = "ou";  // ou, gaussian, forcing or none
  double theta = 0.15;      // OU mean reversion per step, in (0, 1]
  // Per-step standard deviation (normalized action units), >= 0; forcing: the amplitude.
  double sigma = 0.3;
  // forcing: omega dt, radians per control step. Set by the RolloutWorker
  // from its system and episode.
  double phase_step = 0.0;
};

inline void Validate(const NoiseConfig& c) {
  if (c.kind != "ou" && c.kind != "gaussian" && c.kind != "forcing" && c.kind != "none")
    throw InputError("unknown noise kind '" + c.kind + "' (known: ou, gaussian, forcing, none)");
  if (!(c.sigma >= 0.0)) throw InputError("noise sigma must be >= 0");
  if (!(c.theta > 0.0 && c.theta <= 1.0)) throw InputError("noise theta must be in (0, 1]");
}

// Validate(c), and a kind the system can run: forcing needs a forced one.
inline void Validate(const NoiseConfig& c, const DynamicalSystem& system) {
  Validate(c);
  if (c.kind == "forcing" && !system.Forced())
    throw InputError("noise 'forcing' needs a forced system ('" + system.Name() +
                     "' is autonomous)");
}

// Not thread-safe; one per environment.
class ExplorationNoise {
 public:
  ExplorationNoise(const NoiseConfig& config, uint64_t seed) : c_(config), rng_(seed) {
    if (c_.kind == "forcing") n_ = rng_.Uniform(0.0, 2.0 * M_PI);  // psi
  }
  double Next() {
    if (c_.kind == "none") return 0.0;
    if (c_.kind == "forcing") return c_.sigma * std::sin(n_ + c_.phase_step * steps_++);
    const double z = rng_.Normal();
    if (c_.kind == "gaussian") return c_.sigma * z;
    n_ += -c_.theta * n_ + c_.sigma * z;
    return n_;
  }

 private:
  NoiseConfig c_;
  Rng rng_;
  double n_ = 0.0;     // ou: the process; forcing: psi
  int64_t steps_ = 0;  // forcing: control steps so far
};

}  // namespace attractor
