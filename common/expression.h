// Right-hand-side expressions of file-defined systems (common/system_file.h):
// a parser, a canonical printer, a reference tree-walking evaluator and a
// compiler to a batched bytecode that runs at close to compiled speed.
//
// Grammar (whitespace, newlines included, is free between tokens):
//   expr    := term (('+' | '-') term)*
//   term    := unary (('*' | '/') unary)*
//   unary   := ('-' | '+') unary | power
//   power   := primary ('^' unary)?          right-associative: 2^3^2 = 2^9
//   primary := number | name | name '(' expr (',' expr)* ')' | '(' expr ')'
// so unary minus binds looser than ^ (-x^2 = -(x^2)) and x^-1 is 1/x.
// Numbers: 1, 1.5, 1e-3, .5, 2.5E+4. Names: the state variables, the
// parameters, phi (the forcing phase; forced systems only), a (the control
// input), and the functions sin cos tan exp log (natural) sqrt abs tanh (one
// argument), pow min max (two). min and max propagate NaN.
//
// Evaluation: ExprProgram compiles a system's equations (one per state
// variable) into one program of register instructions, each of which loops
// over a chunk of up to kChunk states held in stack-local arrays (loops the
// compiler vectorizes), so the dispatch cost is paid once per chunk.
// Parameters are folded as constants (an ExprProgram is built per system
// instance), x^n for a small integer n becomes multiplications, and cos(phi)
// and sin(phi) are read from the caller's arrays.
//
// Thread safety: Expression and ExprProgram are immutable after construction;
// evaluate them from any number of threads.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/errors.h"

namespace attractor {

// The names an expression may use besides the functions.
struct ExprSymbols {
  std::vector<std::string> variables;   // state variables, in state order
  std::vector<std::string> parameters;  // parameter names, in Params() order
  bool forced = false;                  // whether phi exists
};

// Bad expression text: what() is "column C: message" (C 1-based, in the
// expression text); the caller prefixes the file and line.
class ExpressionError : public InputError {
 public:
  ExpressionError(int column, const std::string& message);
  int column() const { return column_; }
  const std::string& message() const { return message_; }

 private:
  int column_;
  std::string message_;
};

// A name: [A-Za-z_][A-Za-z0-9_]*.
bool IsIdentifier(std::string_view name);
// The function names of the language (sin ... max).
const std::vector<std::string>& ExprFunctionNames();
// Names a variable or parameter may not take: phi, a and the function names.
bool IsReservedName(std::string_view name);
// The candidate closest to name within edit distance 2 ("gamma" for "gama"),
// or "" if none is that close. For "did you mean" hints.
std::string ClosestName(std::string_view name, const std::vector<std::string>& candidates);

struct ExprNode;

// A parsed expression (an immutable tree; copies share it).
class Expression {
 public:
  // Parses text against symbols. Throws ExpressionError: a syntax error
  // ("expected ')'"), an unknown name ("unknown name 'gama'"), phi in an
  // autonomous system, a wrong argument count, a non-finite number, nesting
  // deeper than 200.
  static Expression Parse(std::string_view text, const ExprSymbols& symbols);

  // Canonical text, fully determined by the tree: minimal parentheses, binary
  // + and - spaced, numbers with %.17g. Parsing it again gives the same tree.
  std::string ToString() const;
  // Reference evaluation by walking the tree (no folding; std::pow for ^):
  // x holds the variables, params the parameter values, phi the phase.
  double Evaluate(std::span<const double> x, double u, double phi,
                  std::span<const double> params) const;

  const ExprNode& root() const { return *root_; }
  const ExprSymbols& symbols() const { return *symbols_; }

 private:
  std::shared_ptr<const ExprNode> root_;
  std::shared_ptr<const ExprSymbols> symbols_;
};

// The compiled right-hand side of a system: equations[j] is dx_j/dt.
class ExprProgram {
 public:
  // States per chunk: registers are kChunk doubles (L1-resident).
  static constexpr int kChunk = 64;

  // An empty program (dim 0), to be assigned.
  ExprProgram() = default;
  // REQUIRES: every equation parsed against the same symbols, one per
  // variable; params.size() == symbols.parameters.size(). Folds the
  // parameter values in.
  ExprProgram(const std::vector<Expression>& equations, std::span<const double> params);

  // For i in [0, n): dxdt[i*dim + j] = scale[i] * equation_j(x[i*dim ..], u[i],
  // phi_i) with cos_phi[i] = cos(phi_i), sin_phi[i] = sin(phi_i) (the
  // DynamicalSystem::Rhs contract). scale == nullptr means 1; cos_phi and
  // sin_phi may be nullptr for an autonomous system.
  void Run(int n, const double* x, const double* u, const double* cos_phi, const double* sin_phi,
           const double* scale, double* dxdt) const;

  int dim() const { return dim_; }
  // Instructions per chunk (gathers and stores included), for tests.
  int NumInstructions() const { return static_cast<int>(code_.size()); }
  // One instruction a line ("mul r0 = x0 * x0"), for tests and debugging.
  std::string Disassemble() const;

  // One instruction over a chunk: dst = op(a, b, c) on operand slots (the
  // registers, then the inputs u, cos_phi, sin_phi) and a constant c.
  enum class Op : unsigned char;
  struct Instr {
    Op op;
    int dst = 0, a = 0, b = 0;
    double c = 0.0;
  };

 private:
  // Run with n == 1: code_ on scalar slots (the registers, then u, cos_phi,
  // sin_phi).
  void RunOne(const double* x, const double* u, const double* cos_phi, const double* sin_phi,
              const double* scale, double* dxdt) const;

  int dim_ = 0;
  int registers_ = 0;  // scratch registers of kChunk doubles
  std::vector<Instr> code_;
};

}  // namespace attractor
