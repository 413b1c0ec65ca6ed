// Dynamical systems defined by a TOML file, loaded at run time and evaluated
// by the batched expression bytecode (common/expression.h).
//
// Format (deploy/systems/ holds examples):
//   [system]
//   name = "double-well"            # letters, digits, '_', '-', '.'
//   variables = ["x", "v"]          # the state, in order; 1 to 32 names
//   parameters = { delta = 0.3, gamma = 0.2, omega = 1.2 }   # optional; numbers
//   forcing_frequency = "omega"     # a parameter name or a number > 0: adds the
//                                   # phase phi (dphi/dt = omega); omit it for an
//                                   # autonomous system
//   sampling_period = 1.0           # autonomous only (default 1): the interval at
//                                   # which discovery and labeling look at the state
//   [equations]                     # dvariable/dt, one per variable
//   x = "v"
//   v = "-delta*v + x - x^3 + gamma*cos(phi) + a"   # a: the control input
//   [domain]                        # [lo, hi] per variable (sampling box)
//   x = [-2, 2]
//   v = [-2, 2]
// A forced system's domain gets phi = [0, 2 pi) (periodic) appended; a [domain]
// entry for phi is an error (the phase's domain is always that). Variables and
// parameters are identifiers and may not be phi, a, or a function name; a
// parameter may not shadow a variable. Params() are in name order.
//
// Definition() is the canonical text of the system in this same format (the
// current parameter values with %.17g, the expressions as
// Expression::ToString prints them, no comments), so SystemFromDefinition
// rebuilds an identical system from it.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/dynamical_system.h"
#include "common/expression.h"

namespace attractor {

// At most this many state variables.
inline constexpr int kMaxFileSystemVariables = 32;

class FileSystem final : public DynamicalSystem {
 public:
  // Parses text (a system file) and applies overrides (parameter values by
  // name). origin names the text in messages ("system file 'PATH'"). Throws
  // InputError, one line "ORIGIN:LINE[:COLUMN]: what" where the place is
  // known: a TOML syntax error, an unknown section or key, a bad expression
  // (its equation and column), a reserved, shadowing or duplicate name, a
  // missing, inverted or non-finite domain interval, a missing or extra
  // equation, a non-finite parameter, an override of an unknown parameter,
  // a bad forcing_frequency or sampling_period.
  FileSystem(const std::string& text, const std::string& origin,
             const std::map<std::string, double>& overrides);

  std::string Name() const override { return name_; }
  int Dim() const override { return static_cast<int>(variables_.size()); }
  std::vector<std::string> Variables() const override { return variables_; }
  double ForcingFrequency() const override { return omega_; }
  double SamplingPeriod() const override;
  const std::vector<Param>& Params() const override { return params_; }
  Domain DefaultDomain() const override { return domain_; }
  std::string Definition() const override { return definition_; }
  void Rhs(int n, const double* x, const double* u, const double* cos_phi, const double* sin_phi,
           const double* scale, double* dxdt) const override;
  // Names the first equation that is not finite at the state:
  // "system 'NAME': equation v = '...' is nan at x=..., v=..., phi=..., a=...".
  std::string ExplainNonFinite(const double* x, double u, double phi) const override;

  // The canonical right-hand side of variable j.
  std::string Equation(int j) const { return equations_[j].ToString(); }
  const ExprProgram& program() const { return program_; }

 private:
  std::string name_;
  std::vector<std::string> variables_;
  std::vector<Param> params_;
  std::string forcing_;  // the parameter named by forcing_frequency, or ""
  double omega_ = 0.0;   // 0: autonomous
  double sampling_period_ = 1.0;
  std::vector<Expression> equations_;
  Domain domain_;
  std::string definition_;
  ExprProgram program_;
};

// Whether MakeSystem should treat name_or_path as a system file: it ends in
// ".toml" or contains '/'.
bool IsSystemFile(const std::string& name_or_path);

// Loads the system file at path (format above) with parameter overrides.
// Throws InputError "cannot read system file 'PATH': reason" or one of
// FileSystem's errors (origin "system file 'PATH'").
SystemPtr LoadSystemFile(const std::string& path,
                         const std::map<std::string, double>& overrides = {});

// Rebuilds a system from its Definition() text (origin "system definition").
SystemPtr SystemFromDefinition(const std::string& text,
                               const std::map<std::string, double>& overrides = {});

}  // namespace attractor
