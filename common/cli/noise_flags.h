// The exploration-noise flags of the executables (CLI11, header-only).
#pragma once

#include <CLI/CLI.hpp>

#include "common/rollout/noise.h"

namespace attractor {

inline void AddNoiseFlags(CLI::App* app, NoiseConfig& noise) {
  app->add_option("--noise", noise.kind,
                  "exploration noise: ou, gaussian, forcing (sigma sin(omega t + psi), the "
                  "system's forcing frequency, a random phase per episode) or none")
      ->capture_default_str();
  app->add_option("--noise-sigma", noise.sigma,
                  "noise standard deviation per step (a / F); forcing: the amplitude")
      ->capture_default_str();
  app->add_option("--noise-theta", noise.theta, "OU mean reversion per step")
      ->capture_default_str();
}

}  // namespace attractor
