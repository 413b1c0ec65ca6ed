// Configuration shared by the executables: the system (name and parameters by
// name) and the integrator options, read from a TOML file and overridden from
// the command line.
//
// Config file (TOML; every section and key is optional):
//   [system]
//   name = "duffing"        # a name known to MakeSystem, or a system file
//                           # (path ending in .toml or containing '/')
//   gamma = 1.0             # parameters by name; integers are accepted
//   [integrator]
//   method = "dop853-per-state" # see IntegratorOptions
//   rtol = 1e-9
//   atol = 1e-9
//   initial_step = 0.05
//   max_steps = 200000      # an integer
//   [domain]                # sampling domain overrides, by coordinate name
//   x = [-5.0, 5.0]         # [lo, hi]; Duffing's names: x, v, phi
// A system file itself (common/system_file.h: its [system] has `variables`)
// given as the config file means name = that file, nothing else.
// The sections of a run's config.toml ([run], [noise], [cem], [constraints])
// are ignored here (they belong to other components); any other section is an
// error naming the nearest known one, as are unknown keys inside [integrator]. Unknown parameter names in
// [system] are reported by MakeSystem (BuildSystem).
//
// Precedence: command-line flags (--param NAME=VALUE, --rtol, ...) override the
// config file, which overrides the built-in defaults. A later --param for the
// same name overrides an earlier one.
#pragma once

#include <map>
#include <string>
#include <utility>

#include "common/dynamical_system.h"
#include "common/integrator.h"

namespace attractor {

// Parses "NAME=VALUE" (VALUE a finite decimal or scientific number). Throws
// InputError with a one-line message quoting text on a missing '=', an empty
// name, or a value that is not entirely a finite number.
std::pair<std::string, double> ParseParamAssignment(const std::string& text);

// Parses "NAME=LO:HI" (a --domain flag). Throws InputError quoting text when it
// is malformed or a bound is not a finite number.
std::pair<std::string, Interval> ParseDomainAssignment(const std::string& text);

struct SystemConfig {
  std::string name = "duffing";
  std::map<std::string, double> params;  // overrides of the system's defaults
  IntegratorOptions integrator;
  // Overrides of the default domain's intervals, by coordinate name.
  std::map<std::string, std::pair<double, double>> domain;
};

// The system's default domain with config.domain applied. Throws InputError
// naming an unknown coordinate, or an empty or inverted interval.
Domain ResolveDomain(const DynamicalSystem& system, const SystemConfig& config);

// Reads a config file (format above) over the defaults. Throws InputError:
// "cannot read config file 'PATH': reason" when it cannot be read, the file,
// line, column and parser message on a TOML syntax error, an empty file, an
// unknown section (with the nearest known name), or the key on a value of
// the wrong type. Does not validate values (see BuildSystem and
// Validate(IntegratorOptions)).
SystemConfig LoadConfigFile(const std::string& path);

// MakeSystem(config.name, config.params); the caller validates
// config.integrator with Validate(IntegratorOptions).
SystemPtr BuildSystem(const SystemConfig& config);

}  // namespace attractor
