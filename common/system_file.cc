#include "common/system_file.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <sstream>

#include <toml++/toml.h>

#include "common/atomic_file.h"
#include "common/errors.h"

namespace attractor {
namespace {

std::string G17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

std::string TypeName(const toml::node& node) {
  std::ostringstream s;
  s << node.type();
  return s.str();
}

// Messages about one place of the text: "ORIGIN:LINE: what".
class Reader {
 public:
  explicit Reader(std::string origin) : origin_(std::move(origin)) {}

  [[noreturn]] void Fail(const std::string& what) const { throw InputError(origin_ + ": " + what); }
  [[noreturn]] void Fail(const toml::source_region& at, const std::string& what) const {
    if (at.begin.line == 0) Fail(what);
    throw InputError(origin_ + ":" + std::to_string(at.begin.line) + ": " + what);
  }
  [[noreturn]] void Fail(const toml::node& at, const std::string& what) const {
    Fail(at.source(), what);
  }

  double Number(const toml::node& node, const std::string& what) const {
    double v;
    if (const auto* f = node.as_floating_point())
      v = f->get();
    else if (const auto* i = node.as_integer())
      v = static_cast<double>(i->get());
    else
      Fail(node, what + " must be a number (got " + TypeName(node) + ")");
    if (!std::isfinite(v)) Fail(node, what + " must be finite (got " + G17(v) + ")");
    return v;
  }
  std::string String(const toml::node& node, const std::string& what) const {
    if (const auto* s = node.as_string()) return s->get();
    Fail(node, what + " must be a string (got " + TypeName(node) + ")");
  }
  const toml::table& Table(const toml::node& node, const std::string& what) const {
    if (const auto* t = node.as_table()) return *t;
    Fail(node, what + " must be a table (got " + TypeName(node) + ")");
  }
  // Refuses a key outside known, with a hint for a near miss.
  void Known(const toml::key& key, const std::vector<std::string>& known,
             const std::string& where) const {
    const std::string k(key.str());
    if (std::find(known.begin(), known.end(), k) != known.end()) return;
    const std::string near = ClosestName(k, known);
    Fail(key.source(),
         "unknown key '" + k + "' in " + where +
             (near.empty() ? " (known: " + Join(known) + ")" : " (did you mean '" + near + "'?)"));
  }

 private:
  std::string origin_;
};

bool ValidSystemName(const std::string& name) {
  return !name.empty() && name[0] != '.' && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}

// Why name cannot be a variable or parameter, or "".
std::string ReservedWhy(const std::string& name) {
  if (name == "phi") return "the forcing phase phi";
  if (name == "a") return "the control input a";
  if (IsReservedName(name)) return "the function " + name + "()";
  return "";
}


}  // namespace

FileSystem::FileSystem(const std::string& text, const std::string& origin,
                       const std::map<std::string, double>& overrides) {
  const Reader r(origin);
  toml::table root;
  try {
    root = toml::parse(text);
  } catch (const toml::parse_error& e) {
    std::string what(e.description());
    for (char& c : what)
      if (c == '\n' || c == '\r') c = ' ';
    throw InputError(origin + ":" + std::to_string(e.source().begin.line) + ":" +
                     std::to_string(e.source().begin.column) + ": " + what);
  }
  const std::vector<std::string> sections = {"system", "equations", "domain"};
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (std::find(sections.begin(), sections.end(), k) != sections.end()) continue;
    const std::string near = ClosestName(k, sections);
    r.Fail(key.source(),
           "unknown " +
               std::string(node.is_table() ? "section [" + k + "]" : "top-level key '" + k + "'") +
               (near.empty() ? " (known: [system], [equations], [domain])"
                             : " (did you mean [" + near + "]?)"));
  }
  const toml::node* system_node = root.get("system");
  if (!system_node) r.Fail("no [system] section");
  const toml::table& system = r.Table(*system_node, "[system]");

  // [system]: the keys, then what they name.
  const std::vector<std::string> keys = {"name", "variables", "parameters", "forcing_frequency",
                                         "sampling_period"};
  for (const auto& [key, node] : system) r.Known(key, keys, "[system]");
  const toml::node* name_node = system.get("name");
  if (!name_node) r.Fail(*system_node, "[system] needs a name");
  name_ = r.String(*name_node, "[system] name");
  if (!ValidSystemName(name_))
    r.Fail(*name_node, "system name '" + name_ +
                           "' must be letters, digits, '_', '-' or '.', not starting with '.'");

  const toml::node* vars_node = system.get("variables");
  if (!vars_node) r.Fail(*system_node, "[system] needs variables = [\"x\", ...]");
  const toml::array* vars = vars_node->as_array();
  if (!vars) r.Fail(*vars_node, "[system] variables must be an array of names");
  if (vars->empty()) r.Fail(*vars_node, "[system] variables is empty");
  if (vars->size() > static_cast<size_t>(kMaxFileSystemVariables))
    r.Fail(*vars_node, "[system] variables: " + std::to_string(vars->size()) +
                           " variables, at most " + std::to_string(kMaxFileSystemVariables));
  for (const toml::node& v : *vars) {
    const std::string name = r.String(v, "[system] variables entry");
    if (!IsIdentifier(name))
      r.Fail(v, "variable '" + name + "' is not a name (letters, digits, '_'; not a digit first)");
    if (const std::string why = ReservedWhy(name); !why.empty())
      r.Fail(v, "variable '" + name + "' is reserved: " + why);
    if (std::find(variables_.begin(), variables_.end(), name) != variables_.end())
      r.Fail(v, "duplicate variable '" + name + "'");
    variables_.push_back(name);
  }

  if (const toml::node* p = system.get("parameters")) {
    for (const auto& [key, node] : r.Table(*p, "[system] parameters")) {
      const std::string name(key.str());
      if (!IsIdentifier(name)) r.Fail(key.source(), "parameter '" + name + "' is not a name");
      if (const std::string why = ReservedWhy(name); !why.empty())
        r.Fail(key.source(), "parameter '" + name + "' shadows " + why);
      if (std::find(variables_.begin(), variables_.end(), name) != variables_.end())
        r.Fail(key.source(), "parameter '" + name + "' shadows the variable '" + name + "'");
      params_.push_back({name, r.Number(node, "parameter '" + name + "'"), ""});
    }
  }
  std::vector<std::string> param_names;
  for (const auto& p : params_) param_names.push_back(p.name);
  for (const auto& [name, value] : overrides) {
    auto it = std::find_if(params_.begin(), params_.end(),
                           [&](const Param& p) { return p.name == name; });
    if (it == params_.end())
      throw InputError("unknown parameter '" + name + "' of system '" + name_ + "' (known: " +
                       (param_names.empty() ? std::string("none") : Join(param_names)) + ")");
    if (!std::isfinite(value))
      throw InputError("parameter '" + name + "' of system '" + name_ + "' must be finite");
    it->value = value;
  }

  const toml::node* forcing = system.get("forcing_frequency");
  const toml::node* sampling = system.get("sampling_period");
  if (forcing) {
    if (const auto* s = forcing->as_string()) {
      forcing_ = s->get();
      auto it = std::find_if(params_.begin(), params_.end(),
                             [&](const Param& p) { return p.name == forcing_; });
      if (it == params_.end())
        r.Fail(*forcing, "forcing_frequency '" + forcing_ + "' is not a parameter (known: " +
                             (param_names.empty() ? std::string("none") : Join(param_names)) + ")");
      omega_ = it->value;
      if (!(omega_ > 0.0))
        r.Fail(*forcing, "forcing_frequency " + forcing_ + " = " + G17(omega_) + " must be > 0");
    } else {
      omega_ = r.Number(*forcing, "forcing_frequency");
      if (!(omega_ > 0.0)) r.Fail(*forcing, "forcing_frequency = " + G17(omega_) + " must be > 0");
    }
    if (sampling)
      r.Fail(*sampling,
             "sampling_period is for autonomous systems only (a forced system is "
             "sampled once per forcing period)");
  } else if (sampling) {
    sampling_period_ = r.Number(*sampling, "sampling_period");
    if (!(sampling_period_ > 0.0))
      r.Fail(*sampling, "sampling_period = " + G17(sampling_period_) + " must be > 0");
  }

  // [equations]: one per variable, parsed against the names.
  ExprSymbols symbols{variables_, param_names, omega_ > 0.0};
  const toml::node* eq_node = root.get("equations");
  if (!eq_node) r.Fail("no [equations] section (one right-hand side per variable)");
  const toml::table& eqs = r.Table(*eq_node, "[equations]");
  for (const auto& [key, node] : eqs)
    if (std::find(variables_.begin(), variables_.end(), key.str()) == variables_.end())
      r.Fail(key.source(), "equation for unknown variable '" + std::string(key.str()) +
                               "' (variables: " + Join(variables_) + ")");
  for (const auto& v : variables_) {
    const toml::node* e = eqs.get(v);
    if (!e) r.Fail(*eq_node, "no equation for variable '" + v + "' in [equations]");
    const std::string expr = r.String(*e, "equation " + v);
    try {
      equations_.push_back(Expression::Parse(expr, symbols));
    } catch (const ExpressionError& err) {
      r.Fail(*e,
             "equation " + v + ", column " + std::to_string(err.column()) + ": " + err.message());
    }
  }

  // [domain]: [lo, hi] per variable; phi is appended.
  const toml::node* dom_node = root.get("domain");
  if (!dom_node) r.Fail("no [domain] section (v = [lo, hi] per variable)");
  const toml::table& dom = r.Table(*dom_node, "[domain]");
  for (const auto& [key, node] : dom) {
    const std::string k(key.str());
    if (k == "phi")
      r.Fail(key.source(), "[domain] phi: the phase's domain is always [0, 2 pi); remove it");
    if (std::find(variables_.begin(), variables_.end(), k) == variables_.end())
      r.Fail(key.source(),
             "domain for unknown variable '" + k + "' (variables: " + Join(variables_) + ")");
  }
  for (const auto& v : variables_) {
    const toml::node* d = dom.get(v);
    if (!d) r.Fail(*dom_node, "no domain for variable '" + v + "' (add " + v + " = [lo, hi])");
    const toml::array* a = d->as_array();
    if (!a || a->size() != 2) r.Fail(*d, "domain " + v + " must be [lo, hi]");
    const double lo = r.Number((*a)[0], "domain " + v + " lo");
    const double hi = r.Number((*a)[1], "domain " + v + " hi");
    if (!(hi > lo))
      r.Fail(*d, "domain " + v + " = [" + G17(lo) + ", " + G17(hi) + "] is empty or inverted");
    domain_.push_back({v, lo, hi, false});
  }
  if (omega_ > 0.0) domain_.push_back({"phi", 0.0, 2.0 * std::numbers::pi, true});

  std::vector<double> values;
  for (const auto& p : params_) values.push_back(p.value);
  program_ = ExprProgram(equations_, values);

  // The canonical text: this same format, current values, no comments.
  std::string& d = definition_;
  d = "[system]\nname = \"" + name_ + "\"\nvariables = [";
  for (size_t j = 0; j < variables_.size(); ++j) d += (j ? ", \"" : "\"") + variables_[j] + "\"";
  d += "]\nparameters = {";
  for (size_t k = 0; k < params_.size(); ++k)
    d += (k ? ", " : " ") + params_[k].name + " = " + G17(params_[k].value) +
         (k + 1 == params_.size() ? " " : "");
  d += "}\n";
  if (omega_ > 0.0)
    d += "forcing_frequency = " + (forcing_.empty() ? G17(omega_) : "\"" + forcing_ + "\"") + "\n";
  else
    d += "sampling_period = " + G17(sampling_period_) + "\n";
  d += "[equations]\n";
  for (size_t j = 0; j < variables_.size(); ++j)
    d += variables_[j] + " = \"" + equations_[j].ToString() + "\"\n";
  d += "[domain]\n";
  for (size_t j = 0; j < variables_.size(); ++j)
    d += variables_[j] + " = [" + G17(domain_[j].lo) + ", " + G17(domain_[j].hi) + "]\n";
}

double FileSystem::SamplingPeriod() const {
  return omega_ > 0.0 ? 2.0 * std::numbers::pi / omega_ : sampling_period_;
}

void FileSystem::Rhs(int n, const double* x, const double* u, const double* cos_phi,
                     const double* sin_phi, const double* scale, double* dxdt) const {
  program_.Run(n, x, u, cos_phi, sin_phi, scale, dxdt);
}

std::string FileSystem::ExplainNonFinite(const double* x, double u, double phi) const {
  const double c = std::cos(phi), s = std::sin(phi);
  std::vector<double> f(variables_.size());
  program_.Run(1, x, &u, &c, &s, nullptr, f.data());
  for (size_t j = 0; j < f.size(); ++j)
    if (!std::isfinite(f[j]))
      return "system '" + name_ + "': equation " + variables_[j] + " = '" +
             equations_[j].ToString() + "' is " + (std::isnan(f[j]) ? "nan" : G17(f[j])) + " at " +
             DescribeState(*this, x, u, phi);
  return DynamicalSystem::ExplainNonFinite(x, u, phi);
}

bool IsSystemFile(const std::string& name_or_path) {
  const std::string ext = ".toml";
  return name_or_path.find('/') != std::string::npos ||
         (name_or_path.size() >= ext.size() &&
          name_or_path.compare(name_or_path.size() - ext.size(), ext.size(), ext) == 0);
}

SystemPtr LoadSystemFile(const std::string& path, const std::map<std::string, double>& overrides) {
  return std::make_shared<FileSystem>(ReadWholeFile(path, "system file"), "system file '" + path + "'",
                                      overrides);
}

SystemPtr SystemFromDefinition(const std::string& text,
                               const std::map<std::string, double>& overrides) {
  return std::make_shared<FileSystem>(text, "system definition", overrides);
}

}  // namespace attractor
