// attractor-evaluator: attractors, ground-truth basin labels and single
// episodes of a forced dynamical system. Thin front end over commands.h.
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/config.h"
#include "common/errors.h"
#include "evaluator/commands.h"

namespace {

using attractor::SystemConfig;

constexpr char kProgram[] = "attractor-evaluator";

// Unsigned options: CLI11 would wrap "-1" around.
const CLI::Validator kNonNegative(
    [](std::string& s) { return s.find('-') == std::string::npos ? "" : "must be >= 0"; }, "");

// Flags every subcommand shares: the system and the integrator.
struct SystemFlags {
  std::string config;
  std::vector<std::string> params;
  double rtol = 0.0, atol = 0.0;
  std::string method;
  CLI::Option* rtol_opt = nullptr;
  CLI::Option* atol_opt = nullptr;
  CLI::Option* method_opt = nullptr;
};

std::string Str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void AddSystemFlags(CLI::App* app, SystemFlags& f) {
  const attractor::IntegratorOptions d;
  app->add_option("--config", f.config,
                  "TOML config file ([system] name and parameters, [integrator]); "
                  "command-line flags override it")
      ->type_name("FILE");
  app->add_option("--param", f.params,
                  "system parameter, repeatable (duffing: delta alpha beta gamma omega); "
                  "overrides the config file")
      ->type_name("NAME=VALUE")
      ->allow_extra_args(false);
  f.rtol_opt = app->add_option(
      "--rtol", f.rtol,
      "integrator relative tolerance for every simulation (default " + Str(d.rtol) + ")");
  f.atol_opt = app->add_option(
      "--atol", f.atol,
      "integrator absolute tolerance for every simulation (default " + Str(d.atol) + ")");
  f.method_opt = app->add_option(
      "--method", f.method, "integrator: dp5, fehlberg8 or cvode-adams (default " + d.method + ")");
}

// Defaults, then the config file, then the command line.
SystemConfig Resolve(const SystemFlags& f) {
  SystemConfig c = f.config.empty() ? SystemConfig{} : attractor::LoadConfigFile(f.config);
  for (const std::string& text : f.params) {
    const auto [name, value] = attractor::ParseParamAssignment(text);
    c.params[name] = value;
  }
  if (f.rtol_opt->count()) c.integrator.rtol = f.rtol;
  if (f.atol_opt->count()) c.integrator.atol = f.atol;
  if (f.method_opt->count()) c.integrator.method = f.method;
  return c;
}

std::string OneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

int Fail(const std::string& message) {
  std::cerr << kProgram << ": " << OneLine(message) << std::endl;
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Attractors, ground-truth basin labels and single episodes of a forced system.",
               kProgram};
  app.require_subcommand(1);

  attractor::AttractorsCommand attractors;
  SystemFlags attractors_flags;
  CLI::App* attractors_cmd = app.add_subcommand(
      "attractors", "Find the attractors of the uncontrolled system and their basin fractions");
  AddSystemFlags(attractors_cmd, attractors_flags);
  attractors_cmd->add_option("--samples", attractors.samples, "random initial states")
      ->capture_default_str();
  attractors_cmd->add_option("--seed", attractors.seed, "random seed")
      ->check(kNonNegative)
      ->capture_default_str();
  attractors_cmd->add_flag("--json", attractors.json, "print one JSON object");

  attractor::LabelCommand label;
  SystemFlags label_flags;
  CLI::App* label_cmd = app.add_subcommand(
      "label",
      "Read observations 'x v phi' from stdin (one per line; blank and # lines skipped) and print "
      "'NAME TIME' per line: the attractor the free system settles on (or 'undecided') and the "
      "simulated time until the decision");
  AddSystemFlags(label_cmd, label_flags);
  label_cmd->add_option("--horizon", label.horizon, "max free-simulation time per observation")
      ->capture_default_str();
  label_cmd->add_flag("--json", label.json, "print one JSON object");

  attractor::EpisodeCommand episode;
  SystemFlags episode_flags;
  CLI::App* episode_cmd = app.add_subcommand(
      "episode",
      "Run one episode with a constant action and the ground-truth labeler as target-basin test; "
      "print CSV 'step,t,x,v,phi,action,reward': row 0 is the Phase-2 start (action and reward "
      "empty), then one row per control step, t = time since Phase 2 began; then the comment "
      "lines '# s0=x,v,phi phase1=T1' and '# reached=0|1 steps=N return=R'");
  AddSystemFlags(episode_cmd, episode_flags);
  episode_cmd->add_option("--from", episode.from, "initial attractor")->capture_default_str();
  episode_cmd->add_option("--to", episode.to, "target attractor")->capture_default_str();
  episode_cmd->add_option("--bound", episode.episode.bound, "action bound F (> 0)")
      ->capture_default_str();
  episode_cmd->add_option("--dt", episode.episode.dt, "control step (> 0)")->capture_default_str();
  episode_cmd->add_option("--t1", episode.episode.t1, "Phase 1 base duration (>= 0)")
      ->capture_default_str();
  episode_cmd->add_option("--t2", episode.episode.t2, "Phase 2 time limit (> 0)")
      ->capture_default_str();
  episode_cmd->add_option("--seed", episode.seed, "episode seed (initial state, Phase 1 length)")
      ->check(kNonNegative)
      ->capture_default_str();
  episode_cmd->add_option("--action", episode.action, "constant action, clipped to [-F, F]")
      ->type_name("U")
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    return Fail(e.what());
  }

  try {
    if (attractors_cmd->parsed()) {
      attractors.system = Resolve(attractors_flags);
      attractor::RunAttractors(attractors, std::cout);
    } else if (label_cmd->parsed()) {
      label.system = Resolve(label_flags);
      attractor::RunLabel(label, std::cin, std::cout);
    } else if (episode_cmd->parsed()) {
      episode.system = Resolve(episode_flags);
      attractor::RunEpisode(episode, std::cout);
    }
  } catch (const attractor::InputError& e) {
    return Fail(e.what());
  } catch (const std::exception& e) {
    std::cerr << kProgram << ": error: " << OneLine(e.what()) << std::endl;
    return 1;
  }
  return 0;
}
