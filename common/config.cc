#include "common/config.h"

#include <algorithm>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include <toml++/toml.h>

#include "common/atomic_file.h"
#include "common/attractors.h"
#include "common/errors.h"
#include "common/expression.h"
#include "common/systems.h"

namespace attractor {
namespace {

std::string TypeName(const toml::node& node) {
  std::ostringstream s;
  s << node.type();
  return s.str();
}

// "config file 'PATH':LINE: " for messages about one node.
std::string Where(const std::string& path, const toml::node& node) {
  return "config file '" + path + "':" + std::to_string(node.source().begin.line) + ": ";
}

double Number(const std::string& path, const std::string& key, const toml::node& node) {
  if (const auto* v = node.as_floating_point()) return v->get();
  if (const auto* v = node.as_integer()) return static_cast<double>(v->get());
  throw InputError(Where(path, node) + key + " must be a number (got " + TypeName(node) + ")");
}

std::string String(const std::string& path, const std::string& key, const toml::node& node) {
  if (const auto* v = node.as_string()) return v->get();
  throw InputError(Where(path, node) + key + " must be a string (got " + TypeName(node) + ")");
}

const toml::table* Section(const std::string& path, const toml::table& root,
                           const std::string& name) {
  const toml::node* node = root.get(name);
  if (!node) return nullptr;
  if (const auto* t = node->as_table()) return t;
  throw InputError(Where(path, *node) + "[" + name + "] must be a table (got " + TypeName(*node) +
                   ")");
}


}  // namespace

std::pair<std::string, double> ParseParamAssignment(const std::string& text) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos)
    throw InputError("bad parameter assignment '" + text + "': expected NAME=VALUE");
  const std::string name = text.substr(0, eq);
  const std::string value = text.substr(eq + 1);
  if (name.empty()) throw InputError("bad parameter assignment '" + text + "': empty name");
  const char* first = value.data();
  const char* last = value.data() + value.size();
  if (first != last && *first == '+' && last - first > 1 && first[1] != '-') ++first;
  double v = 0.0;
  const auto [end, ec] = std::from_chars(first, last, v);
  if (value.empty() || ec != std::errc() || end != last)
    throw InputError("bad parameter assignment '" + text + "': value of '" + name +
                     "' is not a number");
  if (!std::isfinite(v))
    throw InputError("bad parameter assignment '" + text + "': value of '" + name +
                     "' must be finite");
  return {name, v};
}

std::pair<std::string, Interval> ParseDomainAssignment(const std::string& text) {
  const size_t eq = text.find('=');
  const size_t colon = text.find(':', eq == std::string::npos ? 0 : eq);
  if (eq == std::string::npos || eq == 0 || colon == std::string::npos)
    throw InputError("bad domain interval '" + text + "': expected NAME=LO:HI");
  const std::string name = text.substr(0, eq);
  auto number = [&](const std::string& s) {
    double v = 0.0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v))
      throw InputError("bad domain interval '" + text + "': '" + s + "' is not a finite number");
    return v;
  };
  Interval iv;
  iv.name = name;
  iv.lo = number(text.substr(eq + 1, colon - eq - 1));
  iv.hi = number(text.substr(colon + 1));
  return {name, iv};
}

Domain ResolveDomain(const DynamicalSystem& system, const SystemConfig& config) {
  Domain d = system.DefaultDomain();
  for (const auto& [name, bounds] : config.domain) {
    Interval* found = nullptr;
    std::string known;
    for (auto& iv : d) {
      known += (known.empty() ? "" : ", ") + iv.name;
      if (iv.name == name) found = &iv;
    }
    if (!found)
      throw InputError("unknown domain coordinate '" + name + "' (known: " + known + ")");
    found->lo = bounds.first;
    found->hi = bounds.second;
  }
  ValidateDomain(d, system);
  return d;
}

SystemConfig LoadConfigFile(const std::string& path) {
  const std::string text = ReadWholeFile(path, "config file");
  toml::table root;
  try {
    root = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    std::string what(e.description());
    for (char& c : what)
      if (c == '\n' || c == '\r') c = ' ';
    throw InputError("config file '" + path + "':" + std::to_string(e.source().begin.line) + ":" +
                     std::to_string(e.source().begin.column) + ": " + what);
  }
  SystemConfig config;
  if (const toml::table* system = Section(path, root, "system"); system && system->get("variables")) {
    config.name = path;
    return config;
  }
  // Only the known sections: a misspelt one would otherwise be ignored. A
  // run's config.toml (common/run/run_dir.h) also holds [run], [noise], [cem]
  // and [constraints]: read elsewhere, ignored here.
  const std::vector<std::string> known = {"system", "integrator", "domain",      "run",
                                          "noise",  "cem",        "constraints", "randomize"};
  if (root.empty())
    throw InputError("config file '" + path + "' is empty (expected [system], [integrator] or "
                     "[domain])");
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (std::find(known.begin(), known.end(), k) != known.end()) continue;
    const std::string near = ClosestName(k, known);
    throw InputError(Where(path, node) + "unknown section [" + k + "]" +
                     (near.empty() ? " (known: [system], [integrator], [domain], and a run's "
                                     "[run], [noise], [cem], [constraints], [randomize])"
                                   : " (did you mean [" + near + "]?)"));
  }
  if (const toml::table* system = Section(path, root, "system")) {
    for (const auto& [key, node] : *system) {
      const std::string k(key.str());
      if (k == "name")
        config.name = String(path, "[system] name", node);
      else
        config.params[k] = Number(path, "[system] " + k, node);
    }
  }
  if (const toml::table* integ = Section(path, root, "integrator")) {
    IntegratorOptions& o = config.integrator;
    for (const auto& [key, node] : *integ) {
      const std::string k(key.str());
      const std::string full = "[integrator] " + k;
      if (k == "method") {
        o.method = String(path, full, node);
      } else if (k == "rtol") {
        o.rtol = Number(path, full, node);
      } else if (k == "atol") {
        o.atol = Number(path, full, node);
      } else if (k == "initial_step") {
        o.initial_step = Number(path, full, node);
      } else if (k == "max_steps") {
        const auto* v = node.as_integer();
        if (!v)
          throw InputError(Where(path, node) + full + " must be an integer (got " + TypeName(node) +
                           ")");
        o.max_steps = static_cast<long>(v->get());
      } else {
        throw InputError(Where(path, node) + "unknown key " + full +
                         " (known: method, rtol, atol, initial_step, max_steps)");
      }
    }
  }
  if (const toml::table* domain = Section(path, root, "domain")) {
    for (const auto& [key, node] : *domain) {
      const std::string k(key.str());
      const toml::array* a = node.as_array();
      if (!a || a->size() != 2)
        throw InputError(Where(path, node) + "[domain] " + k + " must be [lo, hi]");
      config.domain[k] = {Number(path, "[domain] " + k, (*a)[0]),
                          Number(path, "[domain] " + k, (*a)[1])};
    }
  }
  return config;
}

SystemPtr BuildSystem(const SystemConfig& config) { return MakeSystem(config.name, config.params); }

}  // namespace attractor
