// Exploration noise on the normalized action, one process per environment,
// restarted with every episode (the paper's "initialize a random process").
//   ou:       n <- n + theta (0 - n) + sigma N(0, 1)   (per control step)
//   gaussian: n  = sigma N(0, 1), independent per step
//   none:     n  = 0
// The applied action is clip(bound * (pi(s) + n), -bound, bound). Default: OU
// theta 0.15, sigma 0.3: white noise of the same size almost never leaves an
// attractor at F = 4, correlated noise does (measured; README).
#pragma once

#include <cstdint>
#include <string>

#include "common/errors.h"
#include "common/rng.h"

namespace attractor {

struct NoiseConfig {
  std::string kind = "ou";  // ou, gaussian or none
  double theta = 0.15;      // OU mean reversion per step, in (0, 1]
  double sigma = 0.3;       // per-step standard deviation (normalized action units), >= 0
};

inline void Validate(const NoiseConfig& c) {
  if (c.kind != "ou" && c.kind != "gaussian" && c.kind != "none")
    throw InputError("unknown noise kind '" + c.kind + "' (known: ou, gaussian, none)");
  if (!(c.sigma >= 0.0)) throw InputError("noise sigma must be >= 0");
  if (!(c.theta > 0.0 && c.theta <= 1.0)) throw InputError("noise theta must be in (0, 1]");
}

// Not thread-safe; one per environment.
class ExplorationNoise {
 public:
  ExplorationNoise(const NoiseConfig& config, uint64_t seed) : c_(config), rng_(seed) {}
  double Next() {
    if (c_.kind == "none") return 0.0;
    const double z = rng_.Normal();
    if (c_.kind == "gaussian") return c_.sigma * z;
    n_ += -c_.theta * n_ + c_.sigma * z;
    return n_;
  }

 private:
  NoiseConfig c_;
  Rng rng_;
  double n_ = 0.0;
};

}  // namespace attractor
