#include "common/run/run_dir.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <tuple>
#include <type_traits>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/util/delimited_message_util.h>
#include <toml++/toml.h>
#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/policy/network_proto.h"
#include "common/system_file.h"

namespace attractor {
namespace fs = std::filesystem;
namespace {

using Json = nlohmann::ordered_json;

// A TOML basic string: quoted, with backslash, quote and control characters escaped.
std::string TomlString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// A JSON file as read back, with typed key access that names the file and key.
struct JsonFile {
  std::string path;
  Json json;
  InputError Bad(const std::string& key, const std::string& what) const {
    return InputError("'" + path + "': " + key + " " + what);
  }
  template <class T>
  T Get(const std::string& key) const {
    if (!json.contains(key)) throw Bad(key, "is missing");
    try {
      return json[key].get<T>();
    } catch (const nlohmann::json::exception&) {
      throw Bad(key, "has the wrong type");
    }
  }
  // A number; null (a non-finite value written) reads as NaN.
  double Number(const std::string& key) const {
    if (json.contains(key) && json[key].is_null()) return std::nan("");
    return Get<double>(key);
  }
};

JsonFile ReadJsonFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path + "'");
  JsonFile f{path, Json::parse(in, nullptr, /*allow_exceptions=*/false)};
  if (f.json.is_discarded() || !f.json.is_object())
    throw InputError("'" + path + "' does not parse as a JSON object");
  return f;
}

std::string Dump(const Json& j) {
  // Invalid UTF-8 in a string is replaced, never an exception.
  return j.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n";
}

// The [constraints] table, numbers as their shortest round-trip text,
// limits and schedule in their flag syntax (common/constraints.h).
std::string ConstraintsToml(const Constraints& c) {
  auto num = [](double v) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
  };
  std::string t = "[constraints]\n";
  if (c.impulse_budget) t += "impulse_budget = " + num(*c.impulse_budget) + "\n";
  if (c.slew_limit) t += "slew_limit = " + num(*c.slew_limit) + "\n";
  if (!c.state_limits.empty()) {
    t += "state_limits = [";
    for (size_t i = 0; i < c.state_limits.size(); ++i)
      t += (i ? ", " : "") + TomlString(FormatStateLimit(c.state_limits[i]));
    t += "]\nlimit_penalty = " + num(c.limit_penalty) + "\n";
  }
  if (!c.bound_schedule.empty())
    t += "bound_schedule = " + TomlString(FormatBoundSchedule(c.bound_schedule)) + "\n";
  return t;
}

// config.toml's [constraints] (absent: none); InputError naming the file.
Constraints ReadConstraints(const toml::table& file, const std::string& path) {
  Constraints c;
  const auto t = file["constraints"];
  if (!t) return c;
  auto bad = [&](const std::string& key, const std::string& what) {
    return InputError("'" + path + "': [constraints] " + key + " " + what);
  };
  auto number = [&](const char* key) {
    const auto v = t[key].value<double>();
    if (!v) throw bad(key, "is not a number");
    return *v;
  };
  try {
    if (t["impulse_budget"]) c.impulse_budget = number("impulse_budget");
    if (t["slew_limit"]) c.slew_limit = number("slew_limit");
    if (t["limit_penalty"]) c.limit_penalty = number("limit_penalty");
    if (t["state_limits"]) {
      const toml::array* a = t["state_limits"].as_array();
      if (!a) throw bad("state_limits", "is not an array of \"NAME=LO:HI\" strings");
      for (const auto& e : *a) {
        const auto v = e.value<std::string>();
        if (!v) throw bad("state_limits", "holds a value that is not a string");
        c.state_limits.push_back(ParseStateLimit(*v));
      }
    }
    if (t["bound_schedule"]) {
      const auto v = t["bound_schedule"].value<std::string>();
      if (!v) throw bad("bound_schedule", "is not a \"T1:F1,T2:F2,...\" string");
      c.bound_schedule = ParseBoundSchedule(*v);
    }
  } catch (const InputError& e) {
    const std::string what = e.what();
    if (what.rfind("'" + path + "'", 0) == 0) throw;
    throw InputError("'" + path + "': [constraints] " + what);
  }
  return c;
}

}  // namespace

// ---- config.toml ----------------------------------------------------------

std::string ConfigTomlText(const RunConfig& c) {
  std::ostringstream cfg;
  cfg << "# effective configuration of this run\n[run]\nalgo = " << TomlString(c.algo)
      << "\nfrom = " << TomlString(c.from) << "\nto = " << TomlString(c.to) << "\nseed = " << c.seed
      << "\nepisodes = " << c.episodes << "\nbounds = [";
  for (size_t i = 0; i < c.bounds.size(); ++i) cfg << (i ? ", " : "") << c.bounds[i];
  cfg << "]\neval_rollouts = " << c.eval_rollouts << "\nupdates_per_step = " << c.updates_per_step
      << "\nreward = " << TomlString(c.reward);
  if (!c.variant.empty()) cfg << "\nvariant = " << TomlString(c.variant);
  if (c.eval_start != "basin") cfg << "\neval_start = " << TomlString(c.eval_start);
  if (c.ddpg_preact_penalty != 0.0) {
    std::ostringstream v;
    v << std::setprecision(12) << c.ddpg_preact_penalty;
    cfg << "\nddpg_preact_penalty = " << v.str();
  }
  for (const auto& [key, value, paper] :
       {std::tuple{"t1", c.t1, EpisodeConfig{}.t1}, std::tuple{"t2", c.t2, EpisodeConfig{}.t2},
        std::tuple{"success_reward", c.success_reward, EpisodeConfig{}.success_reward}})
    if (value != paper) {
      std::ostringstream v;
      v << std::setprecision(12) << value;
      cfg << "\n" << key << " = " << v.str();
    }
  if (!c.init_policy.empty()) cfg << "\ninit_policy = " << TomlString(c.init_policy);
  if (!c.init_critic.empty()) cfg << "\ninit_critic = " << TomlString(c.init_critic);
  cfg << "\n[noise]\nkind = " << TomlString(c.noise.kind) << "\ntheta = " << c.noise.theta
      << "\nsigma = " << c.noise.sigma << "\n";
  if (c.cem)
    cfg << "[cem]\nelite_fraction = " << c.cem->elite_fraction
        << "\narchive_episodes = " << c.cem->archive_episodes
        << "\ntarget = " << TomlString(c.cem->target) << "\n";
  if (c.cem) {
    const RunConfig::Cem d;
    if (c.cem->elite != d.elite) cfg << "elite = " << TomlString(c.cem->elite) << "\n";
    if (c.cem->rho != d.rho) {
      std::ostringstream v;
      v << std::setprecision(12) << c.cem->rho;
      cfg << "rho = " << v.str() << "\n";
    }
    if (c.cem->adam != d.adam) cfg << "adam = " << TomlString(c.cem->adam) << "\n";
    if (c.cem->no_success != d.no_success)
      cfg << "no_success = " << TomlString(c.cem->no_success) << "\n";
    if (c.cem->start != d.start) cfg << "start = " << TomlString(c.cem->start) << "\n";
  }
  if (c.constraints.Any()) cfg << ConstraintsToml(c.constraints);
  if (!c.randomize.empty()) {
    cfg << "[randomize]\n# each episode draws these parameters uniformly from LO:HI (absolute)\n"
        << "ranges = [";
    for (size_t i = 0; i < c.randomize.size(); ++i)
      cfg << (i ? ", " : "") << TomlString(FormatParamRange(c.randomize[i]));
    cfg << "]\n";
  }
  cfg << "[system]\nname = " << TomlString(c.system_name) << "\n";
  return cfg.str();
}

RunConfig ReadRunConfig(const std::string& path) {
  toml::table file;
  try {
    file = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw InputError("cannot read '" + path + "' line " + std::to_string(e.source().begin.line) +
                     ": " + std::string(e.description()));
  }
  const auto run = file["run"];
  auto bad = [&](const std::string& key, const char* what) {
    return InputError("'" + path + "': [run] " + key + " " + what);
  };
  auto text = [&](const char* key) {
    if (!run[key]) throw bad(key, "missing");
    const auto v = run[key].value<std::string>();
    if (!v || v->empty()) throw bad(key, "is not a non-empty string");
    return *v;
  };
  auto integer = [&](const char* key) {
    if (!run[key]) throw bad(key, "missing");
    const auto v = run[key].value<int64_t>();
    if (!v || *v < 0) throw bad(key, "is not an integer >= 0");
    return *v;
  };
  RunConfig c;
  c.algo = text("algo");
  c.from = text("from");
  c.to = text("to");
  if (run["variant"]) c.variant = text("variant");
  if (run["reward"]) {
    const auto v = run["reward"].value<std::string>();
    if (!v) throw bad("reward", "is not a string");
    c.reward = *v;
  }
  c.seed = static_cast<uint64_t>(integer("seed"));
  c.episodes = static_cast<int>(integer("episodes"));
  const toml::array* bounds = run["bounds"].as_array();
  if (!bounds) throw bad("bounds", "missing (an array of numbers)");
  c.bounds.clear();
  for (const auto& b : *bounds) {
    const auto v = b.value<double>();
    if (!v || !(*v > 0) || !std::isfinite(*v)) throw bad("bounds", "holds a value that is not > 0");
    c.bounds.push_back(*v);
  }
  if (c.bounds.empty()) throw bad("bounds", "is empty");
  auto finite_number = [&](const char* key, double* out, bool zero_ok) {
    if (!run[key]) return;
    const auto v = run[key].value<double>();
    if (!v || !std::isfinite(*v) || *v < 0 || (*v == 0 && !zero_ok))
      throw bad(key, zero_ok ? "is not a finite number >= 0" : "is not a finite number > 0");
    *out = *v;
  };
  finite_number("t1", &c.t1, true);
  finite_number("t2", &c.t2, false);
  finite_number("success_reward", &c.success_reward, false);
  if (run["eval_rollouts"]) c.eval_rollouts = static_cast<int>(integer("eval_rollouts"));
  if (auto name = file["system"]["name"].value<std::string>()) c.system_name = *name;
  c.constraints = ReadConstraints(file, path);
  if (const auto t = file["randomize"]; t) {
    const toml::array* a = t["ranges"].as_array();
    if (!a)
      throw InputError("'" + path + "': [randomize] ranges is not an array of \"NAME=LO:HI\"");
    for (const auto& v : *a) {
      const auto text = v.value<std::string>();
      if (!text)
        throw InputError("'" + path + "': [randomize] ranges holds a value that is not a string");
      c.randomize.push_back(ParseAbsoluteParamRange(*text));
    }
  }
  return c;
}

// ---- eval.csv, summary.json, policy files ---------------------------------

namespace {

// The first 13 columns, in the order of the first eval.csv.
constexpr const char* kCurveColumns[] = {
    "stage",       "bound",          "episode",           "global_episode",
    "env_steps",   "policy_version", "success",           "verified_success",
    "mean_return", "std_return",     "mean_control_time", "mean_impulse",
    "wall_seconds"};

}  // namespace

std::string EvalCsvHeader(const std::vector<std::string>& limited_variables) {
  std::string h;
  for (const char* c : kCurveColumns) h += std::string(h.empty() ? "" : ",") + c;
  h += ",max_impulse,limit_violation_fraction";
  for (const auto& v : limited_variables) h += ",max_abs_" + v;
  return h + "\n";
}

std::string EvalCsvLine(const EvalRow& row) {
  std::ostringstream csv;
  csv << std::setprecision(10);
  csv << row.stage << ',' << row.bound << ',' << row.episode << ',' << row.global_episode << ','
      << row.env_steps << ',' << row.policy_version << ',' << row.eval.success << ','
      << row.eval.verified_success << ',' << row.eval.mean_return << ',' << row.eval.std_return
      << ',' << row.eval.mean_control_time << ',' << row.eval.mean_impulse << ','
      << row.wall_seconds << ',' << row.eval.max_impulse << ','
      << row.eval.limit_violation_fraction;
  for (double m : row.eval.max_abs) csv << ',' << m;
  csv << '\n';
  return csv.str();
}

std::string EvalCsvText(const std::vector<EvalRow>& rows) {
  std::vector<std::string> limited;
  for (const auto& row : rows)
    if (row.evaluated) {
      limited = row.eval.limited_variables;
      break;
    }
  std::string csv = EvalCsvHeader(limited);
  for (const auto& row : rows)
    if (row.evaluated) csv += EvalCsvLine(row);
  return csv;
}

namespace {

std::vector<CurveRow> ReadCurveRows(const std::string& path, bool allow_empty) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path + "'");
  std::stringstream whole;
  whole << in.rdbuf();
  const std::string text = whole.str();
  // The header: column names, the first 13 required.
  const size_t header_end = text.find('\n');
  if (header_end == std::string::npos)
    throw InputError("'" + path + "' is not an eval.csv (header)");
  std::vector<std::string> names;
  std::stringstream hs(text.substr(0, header_end));
  for (std::string name; std::getline(hs, name, ',');) names.push_back(name);
  std::map<std::string, size_t> column;
  for (size_t i = 0; i < names.size(); ++i) column.emplace(names[i], i);
  for (const char* required : kCurveColumns)
    if (!column.count(required))
      throw InputError("'" + path + "' is not an eval.csv (header: no column " + required + ")");
  std::vector<CurveRow> rows;
  size_t pos = header_end + 1;
  for (int n = 2; pos < text.size(); ++n) {
    const size_t eol = text.find('\n', pos);
    const std::string where = "'" + path + "' line " + std::to_string(n);
    if (eol == std::string::npos) throw InputError(where + ": truncated (no end of line)");
    const std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    std::vector<double> v;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) {
      char* end = nullptr;
      v.push_back(std::strtod(cell.c_str(), &end));
      if (cell.empty() || *end != '\0' || !std::isfinite(v.back()))
        throw InputError(where + ": '" + cell + "' is not a number");
    }
    if (v.size() != names.size())
      throw InputError(where + ": expected " + std::to_string(names.size()) + " columns, got " +
                       std::to_string(v.size()));
    auto at = [&](const char* name) { return v[column.at(name)]; };
    auto optional = [&](const char* name) {
      const auto it = column.find(name);
      return it == column.end() ? 0.0 : v[it->second];
    };
    CurveRow r;
    r.stage = static_cast<int>(at("stage"));
    r.bound = at("bound");
    r.episode = static_cast<int>(at("episode"));
    r.global_episode = static_cast<int>(at("global_episode"));
    r.env_steps = at("env_steps");
    r.success = at("success");
    r.verified = at("verified_success");
    r.ret = at("mean_return");
    r.ret_std = at("std_return");
    r.time = at("mean_control_time");
    r.impulse = at("mean_impulse");
    r.wall = at("wall_seconds");
    r.max_impulse = optional("max_impulse");
    r.limit_violation_fraction = optional("limit_violation_fraction");
    for (size_t i = 0; i < names.size(); ++i)
      if (names[i].rfind("max_abs_", 0) == 0) r.max_abs.emplace_back(names[i].substr(8), v[i]);
    {  // exact: versions carry the learner's incarnation in bits 40 and up
      std::stringstream cells(line);
      std::string cell;
      for (size_t i = 0; i <= column.at("policy_version"); ++i) std::getline(cells, cell, ',');
      const auto res = std::from_chars(cell.data(), cell.data() + cell.size(), r.policy_version);
      if (res.ec != std::errc() || res.ptr != cell.data() + cell.size())
        throw InputError(where + ": policy_version '" + cell + "' is not a whole number");
    }
    r.line = n;
    if (r.stage < 0 || r.episode < 1 || r.global_episode < 1 || r.bound <= 0)
      throw InputError(where + ": stage, episode or bound out of range");
    rows.push_back(r);
  }
  if (rows.empty() && !allow_empty) throw InputError("'" + path + "' has no episodes");
  return rows;
}

}  // namespace

std::vector<CurveRow> ReadCurve(const std::string& path) {
  return ReadCurveRows(path, /*allow_empty=*/false);
}

std::vector<EvalRow> ReadEvalRows(const std::string& path) {
  std::vector<EvalRow> out;
  for (const CurveRow& c : ReadCurveRows(path, /*allow_empty=*/true)) {
    if (!out.empty() &&
        (c.global_episode <= out.back().global_episode || c.stage < out.back().stage))
      throw InputError("'" + path + "' line " + std::to_string(c.line) +
                       ": episode out of order (global episode " +
                       std::to_string(c.global_episode) + " after " +
                       std::to_string(out.back().global_episode) + ")");
    EvalRow r;
    r.stage = c.stage;
    r.bound = c.bound;
    r.episode = c.episode;
    r.global_episode = c.global_episode;
    r.env_steps = static_cast<long>(c.env_steps);
    r.policy_version = c.policy_version;
    r.evaluated = true;
    r.wall_seconds = c.wall;
    r.eval.success = c.success;
    r.eval.verified_success = c.verified;
    r.eval.mean_return = c.ret;
    r.eval.std_return = c.ret_std;
    r.eval.mean_control_time = c.time;
    r.eval.mean_impulse = c.impulse;
    r.eval.max_impulse = c.max_impulse;
    r.eval.limit_violation_fraction = c.limit_violation_fraction;
    for (const auto& [name, value] : c.max_abs) {
      r.eval.limited_variables.push_back(name);
      r.eval.max_abs.push_back(value);
    }
    out.push_back(std::move(r));
  }
  return out;
}

namespace {

// {"x": max |x|, ...} over the evaluation's state-limited variables.
Json MaxAbsJson(const EvalResult& e) {
  Json j = Json::object();
  for (size_t i = 0; i < e.limited_variables.size() && i < e.max_abs.size(); ++i)
    j[e.limited_variables[i]] = e.max_abs[i];
  return j;
}

}  // namespace

std::string SummaryJson(const RunConfig& c, const RunResult& r) {
  Json stages = Json::array();
  for (const auto& s : r.stages)
    stages.push_back({{"bound", s.bound},
                      {"success", s.success},
                      {"verified_success", s.verified_success},
                      {"episodes", s.episodes},
                      {"env_steps", s.env_steps},
                      {"episodes_to_90", s.episodes_to_90},
                      {"env_steps_to_90", s.env_steps_to_90},
                      {"mean_return", s.final_eval.mean_return},
                      {"mean_control_time", s.final_eval.mean_control_time},
                      {"mean_impulse", s.final_eval.mean_impulse},
                      {"max_impulse", s.final_eval.max_impulse},
                      {"limit_violation_fraction", s.final_eval.limit_violation_fraction},
                      {"max_abs", MaxAbsJson(s.final_eval)}});
  const Json js = {{"algo", c.algo},
                   {"from", c.from},
                   {"to", c.to},
                   {"seed", c.seed},
                   {"eval_rollouts", c.eval_rollouts},
                   {"wall_seconds", r.wall_seconds},
                   {"rejected", r.rejected},
                   {"refused_updates", r.refused_updates},
                   {"status", r.status},
                   {"reason", r.reason},
                   {"stages", stages}};
  return Dump(js);
}

RunSummary ReadSummary(const std::string& path) {
  const JsonFile f = ReadJsonFile(path);
  RunSummary r;
  r.algo = f.Get<std::string>("algo");
  r.from = f.Get<std::string>("from");
  r.to = f.Get<std::string>("to");
  r.seed = f.Get<uint64_t>("seed");
  r.eval_rollouts = f.Get<int>("eval_rollouts");
  r.wall_seconds = f.Number("wall_seconds");
  r.rejected = f.Get<int64_t>("rejected");
  r.refused_updates = f.Get<int64_t>("refused_updates");
  if (f.json.contains("status")) r.status = f.Get<std::string>("status");
  if (f.json.contains("reason")) r.reason = f.Get<std::string>("reason");
  if (!f.json.contains("stages") || !f.json["stages"].is_array())
    throw f.Bad("stages", "is missing or not an array");
  for (const Json& j : f.json["stages"]) {
    const JsonFile st{path + " stages[" + std::to_string(r.stages.size()) + "]", j};
    SummaryStage s;
    s.bound = st.Number("bound");
    s.success = st.Number("success");
    s.verified_success = st.Number("verified_success");
    s.episodes = st.Get<int>("episodes");
    s.env_steps = st.Get<long>("env_steps");
    s.episodes_to_90 = st.Get<int>("episodes_to_90");
    s.env_steps_to_90 = st.Get<long>("env_steps_to_90");
    s.mean_return = st.Number("mean_return");
    s.mean_control_time = st.Number("mean_control_time");
    s.mean_impulse = st.Number("mean_impulse");
    r.stages.push_back(s);
  }
  return r;
}

std::string PolicyFileName(double bound) {
  std::ostringstream name;
  name << "policy-F" << bound << ".pb";
  return name.str();
}

MlpPolicy LoadPolicy(const std::string& path, const Domain& domain) {
  pb::NetworkParams params;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path + "'");
  if (!params.ParseFromIstream(&in)) throw InputError("'" + path + "' does not parse");
  try {
    return MlpPolicy(MlpFromProto(params), ObservationScaler(domain));
  } catch (const InputError& e) {
    throw InputError("'" + path + "': " + e.what());
  }
}

std::optional<double> PolicyFileBound(const std::string& path) {
  const std::string name = fs::path(path).filename().string();
  const std::string prefix = "policy-F", suffix = ".pb";
  if (name.size() <= prefix.size() + suffix.size() || !name.starts_with(prefix) ||
      !name.ends_with(suffix))
    return std::nullopt;
  const char* begin = name.data() + prefix.size();
  const char* end = name.data() + name.size() - suffix.size();
  double bound = 0.0;
  const auto [ptr, ec] = std::from_chars(begin, end, bound);
  if (ec != std::errc() || ptr != end || !std::isfinite(bound)) return std::nullopt;
  return bound;
}

namespace {

// The name of the system a config.toml's [system] name designates: a
// built-in name as it is; a system file's [system] name if it reads, else
// its file name without .toml.
std::string DesignatedSystemName(const std::string& name_or_path) {
  if (!IsSystemFile(name_or_path)) return name_or_path;
  try {
    return LoadSystemFile(name_or_path, {})->Name();
  } catch (const InputError&) {
    return fs::path(name_or_path).stem().string();
  }
}

}  // namespace

MlpPolicy LoadPolicyFor(const std::string& path, const DynamicalSystem& system,
                        const Domain& domain) {
  // The run's config.toml, if the file sits in a run directory.
  const fs::path config = fs::path(path).parent_path() / "config.toml";
  std::error_code ec;
  if (fs::is_regular_file(config, ec)) {
    const std::string trained_on = ReadRunConfig(config.string()).system_name;
    if (DesignatedSystemName(trained_on) != system.Name())
      throw InputError("policy file '" + path + "' was trained on system '" + trained_on +
                       "' (its run's config.toml), not '" + system.Name() + "'");
  }
  MlpPolicy policy = LoadPolicy(path, domain);
  const int width = policy.network().input_size();
  if (width != system.ObsDim()) {
    std::string names;
    for (const Interval& c : domain) names += (names.empty() ? "" : ",") + c.name;
    throw InputError("policy file '" + path + "' takes " + std::to_string(width) +
                     " observations, system '" + system.Name() + "' has " +
                     std::to_string(system.ObsDim()) + " (" + names + ")");
  }
  return policy;
}

namespace {
std::string G10(double v) {
  std::ostringstream o;
  o << std::setprecision(10) << v;
  return o.str();
}
}  // namespace

std::string RobustnessCsvText(const std::vector<RobustnessRow>& rows) {
  std::ostringstream out;
  out << "bound,perturbation,parameter,value,plant_value,rollouts,success,verified_success,"
         "verified_ci95_lo,verified_ci95_hi,mean_control_time,mean_impulse,note\n";
  for (const auto& r : rows) {
    std::string note = r.note;
    if (!note.empty()) {
      std::string q = "\"";
      for (char c : note) q += c == '"' ? std::string("\"\"") : std::string(1, c);
      note = q + "\"";
    }
    out << G10(r.bound) << ',' << r.perturbation << ',' << r.parameter << ',' << G10(r.value) << ','
        << G10(r.plant_value) << ',' << r.rollouts << ',' << G10(r.success) << ','
        << G10(r.verified_success) << ',' << G10(r.verified_lo) << ',' << G10(r.verified_hi) << ','
        << G10(r.mean_control_time) << ',' << G10(r.mean_impulse) << ',' << note << '\n';
  }
  return out.str();
}

std::string RobustnessJson(const RobustnessReport& report) {
  Json rows = Json::array();
  for (const auto& r : report.rows)
    rows.push_back({{"bound", r.bound},
                    {"perturbation", r.perturbation},
                    {"parameter", r.parameter},
                    {"value", r.value},
                    {"plant_value", r.plant_value},
                    {"rollouts", r.rollouts},
                    {"success", r.success},
                    {"verified_success", r.verified_success},
                    {"verified_ci95_lo", r.verified_lo},
                    {"verified_ci95_hi", r.verified_hi},
                    {"mean_control_time", r.mean_control_time},
                    {"mean_impulse", r.mean_impulse},
                    {"note", r.note}});
  Json j = {{"system", report.system},
            {"algo", report.algo},
            {"from", report.from},
            {"to", report.to},
            {"rollouts", report.rollouts},
            {"seed", report.seed},
            {"wall_seconds", report.wall_seconds},
            {"rows", rows}};
  return j.dump(2) + "\n";
}

void CheckNoRobustness(const std::string& dir) {
  for (const char* f : {"robustness.csv", "robustness.json"})
    if (std::filesystem::exists(RunFile(dir, f)))
      throw InputError("'" + dir + "' already holds " + f + "; move it away to measure again");
}

void WriteRobustness(const std::string& dir, const RobustnessReport& report) {
  CheckNoRobustness(dir);
  WriteFileAtomically(RunFile(dir, "robustness.csv"), RobustnessCsvText(report.rows));
  WriteFileAtomically(RunFile(dir, "robustness.json"), RobustnessJson(report));
}

void WriteResults(const std::string& dir, const RunConfig& c, const RunResult& r) {
  WriteFileAtomically(RunFile(dir, "eval.csv"), EvalCsvText(r.curve));
  for (const auto& s : r.stages)
    if (s.policy.layer_sizes_size() > 0)
      WriteFileAtomically(RunFile(dir, PolicyFileName(s.bound)), s.policy.SerializeAsString());
  WriteFileAtomically(RunFile(dir, "summary.json"), SummaryJson(c, r));
}

std::string ProgressLine(const EvalRow& row, long steps_per_second) {
  char line[320];
  if (!row.evaluated)
    std::snprintf(line, sizeof line, "[F=%g episode %d] version %llu  env steps %ld (%ld/s)  %.1fs",
                  row.bound, row.episode, static_cast<unsigned long long>(row.policy_version),
                  row.env_steps, steps_per_second, row.wall_seconds);
  else
    std::snprintf(line, sizeof line,
                  "[F=%g episode %d] success %.2f verified %.2f return %.1f +- %.1f  "
                  "env steps %ld (%ld/s)  %.1fs",
                  row.bound, row.episode, row.eval.success, row.eval.verified_success,
                  row.eval.mean_return, row.eval.std_return, row.env_steps, steps_per_second,
                  row.wall_seconds);
  return line;
}

std::string SuccessTable(const RunConfig& c, const RunResult& r) {
  std::ostringstream out;
  char line[256];
  std::snprintf(line, sizeof line, "%s %s->%s, %d evaluation rollouts, %.1f s\n", c.algo.c_str(),
                c.from.c_str(), c.to.c_str(), c.eval_rollouts, r.wall_seconds);
  out << line;
  out << "bound  success  verified  episodes  env_steps  episodes_to_90  control_time  impulse\n";
  for (const auto& s : r.stages) {
    std::snprintf(line, sizeof line, "%5g  %7.2f  %8.2f  %8d  %9ld  %14d  %12.2f  %7.2f\n", s.bound,
                  s.success, s.verified_success, s.episodes, s.env_steps, s.episodes_to_90,
                  s.final_eval.mean_control_time, s.final_eval.mean_impulse);
    out << line;
  }
  return out.str();
}

// ---- trajectories.pb -------------------------------------------------------

void CheckNoTrajectoryLog(const std::string& path) {
  if (fs::exists(path))
    throw InputError("run directory '" + fs::path(path).parent_path().string() +
                     "' already holds a run (" + fs::path(path).filename().string() +
                     "); choose another --run-dir");
}

TrajectoryLog::TrajectoryLog(const std::string& path, bool append) : path_(path) {
  if (!append) CheckNoTrajectoryLog(path);
  out_.open(path, std::ios::binary | (append ? std::ios::app : std::ios::trunc));
  if (!out_) throw InputError("cannot write '" + path + "'");
}

void TrajectoryLog::Write(const pb::Trajectory& t) {
  if (!google::protobuf::util::SerializeDelimitedToOstream(t, &out_))
    throw std::runtime_error("cannot write a trajectory to '" + path_ + "'");
  ++written_;
}

void TrajectoryLog::Flush() {
  out_.flush();
  if (!out_) throw std::runtime_error("cannot write '" + path_ + "'");
}

std::vector<pb::Trajectory> ReadTrajectories(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path + "'");
  google::protobuf::io::IstreamInputStream stream(&in);
  std::vector<pb::Trajectory> out;
  for (;;) {
    pb::Trajectory t;
    bool clean_eof = false;
    if (!google::protobuf::util::ParseDelimitedFromZeroCopyStream(&t, &stream, &clean_eof)) {
      if (clean_eof) break;
      throw InputError("'" + path + "': record " + std::to_string(out.size() + 1) +
                       " does not parse (truncated or not a trajectories.pb)");
    }
    out.push_back(std::move(t));
  }
  return out;
}

// ---- pending-policies.pb ----------------------------------------------------

void AppendPendingPolicy(const std::string& path, const pb::PolicySnapshot& snapshot) {
  std::ofstream out(path, std::ios::binary | std::ios::app);
  if (!out || !google::protobuf::util::SerializeDelimitedToOstream(snapshot, &out) || !out.flush())
    throw std::runtime_error("cannot write '" + path + "'");
}

void WritePendingPolicies(const std::string& path, const std::vector<pb::PolicySnapshot>& pending) {
  if (pending.empty()) {
    std::error_code ec;
    fs::remove(path, ec);
    return;
  }
  std::ostringstream text;
  for (const auto& s : pending)
    if (!google::protobuf::util::SerializeDelimitedToOstream(s, &text))
      throw std::runtime_error("cannot serialize a pending policy for '" + path + "'");
  WriteFileAtomically(path, text.str());
}

std::vector<pb::PolicySnapshot> ReadPendingPolicies(const std::string& path, int* cut) {
  std::vector<pb::PolicySnapshot> out;
  if (!fs::exists(path)) return out;
  const std::string text = ReadWholeFile(path);
  google::protobuf::io::ArrayInputStream stream(text.data(), static_cast<int>(text.size()));
  for (;;) {
    pb::PolicySnapshot s;
    bool clean_eof = false;
    const int64_t at = stream.ByteCount();
    if (!google::protobuf::util::ParseDelimitedFromZeroCopyStream(&s, &stream, &clean_eof)) {
      if (clean_eof) break;
      // A record cut by the end of the file: the last append did not finish.
      google::protobuf::io::ArrayInputStream probe(text.data() + at,
                                                   static_cast<int>(text.size() - at));
      google::protobuf::io::CodedInputStream coded(&probe);
      uint32_t size = 0;
      if (!coded.ReadVarint32(&size) || static_cast<uint64_t>(coded.CurrentPosition()) + size >
                                            static_cast<uint64_t>(text.size() - at)) {
        if (cut) ++*cut;
        break;
      }
      throw InputError("'" + path + "': record " + std::to_string(out.size() + 1) +
                       " does not parse (not a pending-policies.pb)");
    }
    out.push_back(std::move(s));
  }
  return out;
}

// ---- dds.json, evaluator.json ---------------------------------------------

std::string DdsJson(const DdsRunStats& s) {
  Json per_actor = Json::object();
  for (const auto& [id, n] : s.used_per_actor) per_actor[std::to_string(id)] = n;
  const Json js = {{"trajectories", s.trajectories},
                   {"used", s.used},
                   {"stale", s.stale},
                   {"stale_other_stage", s.stale_other_stage},
                   {"rejected", s.rejected},
                   {"used_env_steps", s.used_env_steps},
                   {"updates", s.updates},
                   {"updates_per_env_step", s.UpdatesPerEnvStep()},
                   {"publications", s.publications},
                   {"mean_staleness", s.mean_staleness},
                   {"max_staleness", s.max_staleness},
                   {"mean_staleness_updates", s.mean_staleness_updates},
                   {"mean_link_lag", s.mean_link_lag},
                   {"max_actors", s.max_actors},
                   {"max_foreign_writers", s.max_foreign_writers},
                   {"foreign_writers", s.foreign_writers},
                   {"lost", s.lost},
                   {"go_on", s.go_on},
                   {"used_per_actor", per_actor},
                   {"used_other_actors", s.used_other_actors},
                   {"queued", s.queued}};
  if (!s.running && s.last_rejection.empty() && s.rejected_by_reason.empty() && s.writers.empty())
    return Dump(js);
  Json more = js;
  if (!s.writers.empty()) {
    Json w = Json::array();
    for (const auto& x : s.writers)
      w.push_back({{"writer", x.writer},
                   {"name", x.name},
                   {"sender_id", x.sender_id},
                   {"received", x.received},
                   {"first_sequence", x.first_sequence},
                   {"last_sequence", x.last_sequence}});
    more["writers"] = std::move(w);
  }
  if (!s.last_rejection.empty()) more["last_rejection"] = s.last_rejection;
  if (!s.rejected_by_reason.empty()) more["rejected_by_reason"] = s.rejected_by_reason;
  if (s.running) more["running"] = true;
  return Dump(more);
}

namespace {

// An optional {"name": count >= 0, ...} object of a JSON file; empty when absent.
std::map<std::string, int64_t> OptionalCounts(const JsonFile& f, const char* key) {
  std::map<std::string, int64_t> out;
  if (!f.json.contains(key)) return out;
  const Json& by = f.json[key];
  if (!by.is_object()) throw f.Bad(key, "is not an object");
  for (const auto& [name, n] : by.items()) {
    if (!n.is_number_integer() || n.get<int64_t>() < 0)
      throw f.Bad(key, "has a bad entry '" + name + "'");
    out[name] = n.get<int64_t>();
  }
  return out;
}

}  // namespace

DdsRunStats ReadDdsJson(const std::string& path) {
  const JsonFile f = ReadJsonFile(path);
  DdsRunStats s;
  s.trajectories = f.Get<int64_t>("trajectories");
  s.used = f.Get<int64_t>("used");
  s.stale = f.Get<int64_t>("stale");
  // Absent in dds.json files of runs made before it was written.
  if (f.json.contains("stale_other_stage"))
    s.stale_other_stage = f.Get<int64_t>("stale_other_stage");
  s.rejected = f.Get<int64_t>("rejected");
  s.used_env_steps = f.Get<int64_t>("used_env_steps");
  s.updates = f.Get<int64_t>("updates");
  s.publications = f.Get<int64_t>("publications");
  s.mean_staleness = f.Number("mean_staleness");
  s.max_staleness = f.Get<int>("max_staleness");
  s.mean_staleness_updates = f.Number("mean_staleness_updates");
  // Absent in dds.json files of runs made before it was written.
  if (f.json.contains("mean_link_lag")) s.mean_link_lag = f.Number("mean_link_lag");
  s.max_actors = f.Get<int>("max_actors");
  // Absent in dds.json files of runs made before they were written.
  if (f.json.contains("max_foreign_writers"))
    s.max_foreign_writers = f.Get<int>("max_foreign_writers");
  if (f.json.contains("lost")) s.lost = f.Get<int64_t>("lost");
  if (f.json.contains("queued")) s.queued = f.Get<int64_t>("queued");
  s.foreign_writers = OptionalCounts(f, "foreign_writers");
  s.go_on = f.Get<int64_t>("go_on");
  s.used_other_actors = f.Get<int64_t>("used_other_actors");
  s.running = f.json.contains("running") && f.Get<bool>("running");
  if (f.json.contains("last_rejection")) s.last_rejection = f.Get<std::string>("last_rejection");
  const Json& per = f.json.contains("used_per_actor") ? f.json["used_per_actor"] : Json();
  if (!per.is_object()) throw f.Bad("used_per_actor", "is not an object");
  for (const auto& [id, n] : per.items()) {
    uint32_t actor = 0;
    const auto r = std::from_chars(id.data(), id.data() + id.size(), actor);
    if (r.ec != std::errc() || r.ptr != id.data() + id.size() || !n.is_number_integer())
      throw f.Bad("used_per_actor", "has a bad entry '" + id + "'");
    s.used_per_actor[actor] = n.get<int64_t>();
  }
  s.rejected_by_reason = OptionalCounts(f, "rejected_by_reason");
  return s;
}

std::string EvaluatorJson(const EvaluatorCounts& r) {
  const Json js = {{"received", r.received},
                   {"evaluated", r.evaluated},
                   {"skipped", r.skipped_versions.size()},
                   {"rejected", r.rejected},
                   {"rewinds", r.rewinds},
                   {"rewound_rows", r.rewound_rows},
                   {"finished", r.finished},
                   {"skipped_versions", r.skipped_versions},
                   {"resumes", r.resumes},
                   {"already_evaluated", r.already_evaluated},
                   {"missed_episodes", r.missed_episodes},
                   {"run_id", r.run_id},
                   {"algo", r.algo},
                   {"from", r.from},
                   {"to", r.to},
                   {"seed", r.seed},
                   {"episodes", r.episodes},
                   {"eval_rollouts", r.eval_rollouts},
                   {"every_episode", r.every_episode}};
  return Dump(js);
}

EvaluatorCounts ReadEvaluatorJson(const std::string& path) {
  const JsonFile f = ReadJsonFile(path);
  EvaluatorCounts c;
  c.received = f.Get<int64_t>("received");
  c.evaluated = f.Get<int64_t>("evaluated");
  c.rejected = f.Get<int64_t>("rejected");
  c.rewinds = f.Get<int>("rewinds");
  c.rewound_rows = f.Get<int64_t>("rewound_rows");
  c.finished = f.Get<bool>("finished");
  c.skipped_versions = f.Get<std::vector<uint64_t>>("skipped_versions");
  auto optional = [&f](const char* key, auto& into) {
    if (f.json.contains(key)) into = f.Get<std::decay_t<decltype(into)>>(key);
  };
  optional("resumes", c.resumes);
  optional("already_evaluated", c.already_evaluated);
  optional("missed_episodes", c.missed_episodes);
  optional("run_id", c.run_id);
  optional("algo", c.algo);
  optional("from", c.from);
  optional("to", c.to);
  optional("seed", c.seed);
  optional("episodes", c.episodes);
  optional("eval_rollouts", c.eval_rollouts);
  optional("every_episode", c.every_episode);
  return c;
}

// ---- the directory ----------------------------------------------------------

std::vector<std::string> OwnedFiles(RunWriter writer) {
  switch (writer) {
    case RunWriter::kInProcessLearner:
      return {"config.toml", "checkpoint.pb", "eval.csv", "summary.json"};
    case RunWriter::kLearner:
      return {"config.toml", "checkpoint.pb"};
    case RunWriter::kEvaluator:
      return {"eval.csv", "summary.json"};
  }
  return {};
}

void CheckNoRun(const std::string& dir, RunWriter writer) {
  for (const std::string& f : OwnedFiles(writer)) {
    if (!fs::exists(fs::path(dir) / f)) continue;
    if (writer == RunWriter::kEvaluator)
      throw InputError("run directory '" + dir + "' already holds evaluations (" + f +
                       "); choose another --run-dir");
    throw InputError("run directory '" + dir + "' already holds a run (" + f +
                     "); choose another --run-dir" +
                     (writer == RunWriter::kLearner ? " or --resume it" : ""));
  }
}

void CheckRunDirectoryWritable(const std::string& dir) {
  fs::path existing = fs::absolute(fs::path(dir));
  std::error_code ec;
  while (!fs::exists(existing, ec) && existing.has_parent_path() &&
         existing != existing.parent_path())
    existing = existing.parent_path();
  if (!fs::is_directory(existing, ec))
    throw InputError("run directory '" + dir + "' is not writable: '" + existing.string() +
                     "' is not a directory");
  try {
    CheckWritableDirectory((existing / "probe").string());
  } catch (const InputError& e) {
    throw InputError("run directory '" + dir + "' is not writable: " + e.what());
  }
}

void CreateRunDirectory(const std::string& dir, RunWriter writer) {
  CheckNoRun(dir, writer);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError("cannot create run directory '" + dir + "': " + ec.message());
  CheckRunDirectoryWritable(dir);
}

void CheckResumable(const std::string& dir, const std::string& config_toml) {
  for (const std::string& f : OwnedFiles(RunWriter::kLearner))
    if (!fs::exists(fs::path(dir) / f))
      throw InputError("--resume: run directory '" + dir + "' has no " + f);
  if (ReadWholeFile(RunFile(dir, "config.toml")) != config_toml)
    throw InputError("--resume: run directory '" + dir +
                     "' holds a run with another configuration (config.toml differs from this "
                     "command's)");
  CheckRunDirectoryWritable(dir);
}

std::string RunFile(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

}  // namespace attractor
