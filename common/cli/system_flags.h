// Command-line pieces every executable shares (CLI11, header-only): the system
// and integrator flags, their resolution over a --config file, and the one-line
// error convention (program: message, exit 2).
#pragma once

#include <charconv>
#include <cstdint>

#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/config.h"

namespace attractor::cli {

// Unsigned 64-bit options (seeds): a decimal whole number that fits, written
// exactly. CLI11 would wrap "-1" around and saturate a number beyond 2^64 - 1.
inline const CLI::Validator kNonNegative(
    [](std::string& s) -> std::string {
      uint64_t v = 0;
      const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
      if (s.empty() || ec != std::errc() || end != s.data() + s.size())
        return "must be a whole number in [0, 18446744073709551615], got '" + s + "'";
      return "";
    },
    "");

// Flags for the system (--system, --config, --param, --domain) and the integrator.
struct SystemFlags {
  std::string system;
  std::string config;
  std::vector<std::string> params;
  std::vector<std::string> domain;
  double rtol = 0.0, atol = 0.0;
  std::string method;
  CLI::Option* rtol_opt = nullptr;
  CLI::Option* atol_opt = nullptr;
  CLI::Option* method_opt = nullptr;
};

inline std::string Str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// with_domain: also add --domain NAME=LO:HI (sampling domain overrides).
// integrator_flags: the names of the integrator flag (`basins build` keeps
// --method for its basin method and takes --integrator only).
inline void AddSystemFlags(CLI::App* app, SystemFlags& f, bool with_domain = false,
                           const std::string& integrator_flags = "--method,--integrator") {
  const IntegratorOptions d;
  app->add_option("--system", f.system,
                  "the dynamical system: a built-in name (duffing, the default) or a system "
                  "file (TOML: variables, equations, parameters, domain; README 'Bring your own "
                  "system'); overrides the config file")
      ->type_name("NAME|FILE");
  app->add_option("--config", f.config,
                  "TOML config file ([system] name and parameters, [integrator], [domain]); "
                  "command-line flags override it")
      ->type_name("FILE");
  app->add_option("--param", f.params,
                  "system parameter, repeatable (duffing: delta alpha beta gamma omega; a "
                  "system file: its [system] parameters); overrides the config file")
      ->type_name("NAME=VALUE")
      ->allow_extra_args(false);
  if (with_domain)
    app->add_option("--domain", f.domain,
                    "sampling domain interval, repeatable (duffing: x v phi; a system file: its "
                    "variables, and phi if forced); overrides the config")
        ->type_name("NAME=LO:HI")
        ->allow_extra_args(false);
  f.rtol_opt = app->add_option(
      "--rtol", f.rtol,
      "integrator relative tolerance for every simulation (default " + Str(d.rtol) + ")");
  f.atol_opt = app->add_option(
      "--atol", f.atol,
      "integrator absolute tolerance for every simulation (default " + Str(d.atol) + ")");
  f.method_opt = app->add_option(
      integrator_flags, f.method, "integrator: dp5-per-state, dop853-per-state, dp5, fehlberg8 or cvode-adams (default " + d.method + ")");
}

// Defaults, then the config file, then the command line.
inline SystemConfig Resolve(const SystemFlags& f) {
  SystemConfig c = f.config.empty() ? SystemConfig{} : LoadConfigFile(f.config);
  if (!f.system.empty()) c.name = f.system;
  for (const std::string& text : f.params) {
    const auto [name, value] = ParseParamAssignment(text);
    c.params[name] = value;
  }
  for (const std::string& text : f.domain) {
    const auto [name, iv] = ParseDomainAssignment(text);
    c.domain[name] = {iv.lo, iv.hi};
  }
  if (f.rtol_opt->count()) c.integrator.rtol = f.rtol;
  if (f.atol_opt->count()) c.integrator.atol = f.atol;
  if (f.method_opt->count()) c.integrator.method = f.method;
  return c;
}

inline std::string OneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

// Prints "program: message" on one line to stderr; returns exit status 2.
inline int Fail(const char* program, const std::string& message) {
  std::cerr << program << ": " << OneLine(message) << std::endl;
  return 2;
}

// Parses the command line. Returns -1 to go on, else the exit status: 0 for
// --help, 2 (after one line on stderr) for bad flags.
inline int Parse(CLI::App& app, int argc, const char* const* argv, const char* program) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    return Fail(program, e.what());
  }
  return -1;
}

}  // namespace attractor::cli
