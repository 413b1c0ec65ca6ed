#include "common/expression.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace attractor {
namespace {

const ExprSymbols kSymbols{{"x", "v"}, {"delta", "gamma", "k"}, true};
const std::vector<double> kParams = {0.3, 0.2, 2.0};

Expression P(const std::string& text, const ExprSymbols& sym = kSymbols) {
  return Expression::Parse(text, sym);
}

// Evaluates text by walking the tree at x = 1.5, v = -0.5, a = 0.25, phi = 0.7.
double At(const std::string& text) {
  const double x[] = {1.5, -0.5};
  return P(text).Evaluate(x, 0.25, 0.7, kParams);
}

// The compiled program of one equation (dim 1: its own variable is x).
double Compiled(const std::string& text, const std::vector<double>& xs, double u, double phi) {
  const ExprSymbols sym{{"x", "v"}, kSymbols.parameters, true};
  ExprProgram prog({P(text, sym), P("0", sym)}, kParams);
  double out[2];
  const double c = std::cos(phi), s = std::sin(phi);
  prog.Run(1, xs.data(), &u, &c, &s, nullptr, out);
  return out[0];
}

// The ExpressionError of text: "column C: message".
std::string Error(const std::string& text, const ExprSymbols& sym = kSymbols) {
  try {
    P(text, sym);
  } catch (const ExpressionError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Expression, ArithmeticAndPrecedence) {
  EXPECT_DOUBLE_EQ(At("1 + 2*3"), 7.0);
  EXPECT_DOUBLE_EQ(At("(1 + 2)*3"), 9.0);
  EXPECT_DOUBLE_EQ(At("8/4/2"), 1.0);       // left-associative
  EXPECT_DOUBLE_EQ(At("10 - 4 - 3"), 3.0);  // left-associative
  EXPECT_DOUBLE_EQ(At("2^3^2"), 512.0);     // right-associative
  EXPECT_DOUBLE_EQ(At("-x^2"), -2.25);      // -(x^2)
  EXPECT_DOUBLE_EQ(At("(-x)^2"), 2.25);
  EXPECT_DOUBLE_EQ(At("2^-1"), 0.5);
  EXPECT_DOUBLE_EQ(At("-2*-3"), 6.0);
  EXPECT_DOUBLE_EQ(At("x - -v"), 1.0);
  EXPECT_DOUBLE_EQ(At("+x"), 1.5);
  EXPECT_DOUBLE_EQ(At("2*x^2/4"), 1.125);
  EXPECT_DOUBLE_EQ(At(".5 + 1e-3 + 1.5E+1 + 2e0"), 17.501);
  EXPECT_DOUBLE_EQ(At("-delta*v + x - x^3 + gamma*cos(phi) + a"),
                   -0.3 * -0.5 + 1.5 - 3.375 + 0.2 * std::cos(0.7) + 0.25);
  EXPECT_DOUBLE_EQ(At("phi"), 0.7);
  EXPECT_DOUBLE_EQ(At("k*a"), 0.5);
}

TEST(Expression, EveryFunction) {
  EXPECT_DOUBLE_EQ(At("sin(x)"), std::sin(1.5));
  EXPECT_DOUBLE_EQ(At("cos(x)"), std::cos(1.5));
  EXPECT_DOUBLE_EQ(At("tan(x)"), std::tan(1.5));
  EXPECT_DOUBLE_EQ(At("exp(v)"), std::exp(-0.5));
  EXPECT_DOUBLE_EQ(At("log(x)"), std::log(1.5));
  EXPECT_DOUBLE_EQ(At("sqrt(x)"), std::sqrt(1.5));
  EXPECT_DOUBLE_EQ(At("abs(v)"), 0.5);
  EXPECT_DOUBLE_EQ(At("tanh(v)"), std::tanh(-0.5));
  EXPECT_DOUBLE_EQ(At("pow(x, 2.5)"), std::pow(1.5, 2.5));
  EXPECT_DOUBLE_EQ(At("min(x, v)"), -0.5);
  EXPECT_DOUBLE_EQ(At("max(x, v)"), 1.5);
  EXPECT_TRUE(std::isnan(At("min(log(v), 1)")));  // NaN propagates
  EXPECT_TRUE(std::isnan(At("max(1, log(v))")));
  // The same through the compiled program.
  for (const char* f :
       {"sin(x)",    "cos(x)",    "tan(x)",      "exp(v)",    "log(x)",    "sqrt(x)",
        "abs(v)",    "tanh(v)",   "pow(x, 2.5)", "pow(2, x)", "pow(x, v)", "min(x, v)",
        "max(x, v)", "min(x, 1)", "max(2, x)",   "x^v",       "2^x",       "x^2.5",
        "cos(phi)",  "sin(phi)",  "cos(2*phi)",  "phi",       "1/x",       "x/4",
        "x/v",       "3 - x",     "x - 3",       "x^-3",      "x^7",       "x^16",
        "x^0"})
    EXPECT_DOUBLE_EQ(Compiled(f, {1.5, -0.5}, 0.25, 0.7), At(f)) << f;
}

TEST(Expression, CanonicalPrinter) {
  EXPECT_EQ(P("-delta*v+x-x^3+gamma*cos( phi )+a").ToString(),
            "-delta*v + x - x^3 + gamma*cos(phi) + a");
  EXPECT_EQ(P("((x))").ToString(), "x");
  EXPECT_EQ(P("x-(v-1)").ToString(), "x - (v - 1)");
  EXPECT_EQ(P("(x-v)-1").ToString(), "x - v - 1");
  EXPECT_EQ(P("x/(v*2)").ToString(), "x/(v*2)");
  EXPECT_EQ(P("-(x*v)").ToString(), "-(x*v)");
  EXPECT_EQ(P("(-x)^2").ToString(), "(-x)^2");
  EXPECT_EQ(P("-x^2").ToString(), "-x^2");
  EXPECT_EQ(P("(x^2)^3").ToString(), "(x^2)^3");
  EXPECT_EQ(P("x^(2^3)").ToString(), "x^2^3");
  EXPECT_EQ(P("x^-v*2").ToString(), "x^-v*2");
  EXPECT_EQ(P("min(x,max(v,1))").ToString(), "min(x, max(v, 1))");
  EXPECT_EQ(P("0.1 + 1e-3 + .5").ToString(), "0.10000000000000001 + 0.001 + 0.5");
  // A fixed point: printing the reparsed text gives the same text.
  for (const char* t : {"-delta*v + x - x^3 + gamma*cos(phi) + a", "x - (v - 1)*-(2 + x)^-v^2",
                        "2^3^2 - -x/(v/2)", "-(-(-x))", "abs(-x)^0.5*1e+300"}) {
    const std::string once = P(t).ToString();
    EXPECT_EQ(P(once).ToString(), once) << t;
    EXPECT_DOUBLE_EQ(P(once).Evaluate(std::vector<double>{1.5, -0.5}, 0.25, 0.7, kParams), At(t))
        << t;
  }
}

TEST(Expression, ErrorsNameTheColumn) {
  EXPECT_EQ(Error("-delta*v + gama"), "column 12: unknown name 'gama' (did you mean 'gamma'?)");
  EXPECT_EQ(Error("x + zzzzz"),
            "column 5: unknown name 'zzzzz' (known: x, v, delta, gamma, k, phi, a)");
  EXPECT_EQ(Error("(x + 1"), "column 7: expected ')' (to close the '(' at column 1)");
  EXPECT_EQ(Error("sin(x, v)"), "column 1: sin() takes 1 argument, got 2");
  EXPECT_EQ(Error("x + min(x)"), "column 5: min() takes 2 arguments, got 1");
  EXPECT_EQ(Error("sinh(x)").substr(0, 34), "column 1: unknown function 'sinh' ");
  EXPECT_EQ(Error("x(2)"), "column 1: 'x' is not a function (write x*(...))");
  EXPECT_EQ(Error("2 + sin"), "column 5: 'sin' is a function: write sin(...)");
  EXPECT_EQ(Error("x +"), "column 4: expected an operand, got the end of the expression");
  EXPECT_EQ(Error("x * / v"), "column 5: expected an operand before '/'");
  EXPECT_EQ(Error("x v"), "column 3: expected an operator before 'v'");
  EXPECT_EQ(Error("x)"), "column 2: unmatched ')'");
  EXPECT_EQ(Error("2x"), "column 2: expected an operator after the number '2'");
  EXPECT_EQ(Error("1e+"), "column 1: malformed number '1e+'");
  EXPECT_EQ(Error("1.2.3"), "column 1: malformed number '1.2.3'");
  EXPECT_EQ(Error("x + 1e999"), "column 5: number '1e999' is not finite");
  EXPECT_EQ(Error("x # comment"), "column 3: unexpected character '#'");
  EXPECT_EQ(Error("   "), "column 4: empty expression");
  EXPECT_EQ(Error("x + \x01"), "column 5: unexpected character (byte 0x01)");
  EXPECT_DOUBLE_EQ(At("x +\n  v"), 1.0);  // a TOML multi-line string
  EXPECT_EQ(Error("min(x v)"), "column 7: expected ',' or ')' in the arguments of min()");
  const ExprSymbols autonomous{{"x"}, {}, false};
  EXPECT_NE(Error("cos(phi)", autonomous)
                .find("column 5: unknown name 'phi' (the phase exists "
                      "only in a forced system"),
            std::string::npos);
  EXPECT_EQ(P("1e-400").Evaluate({}, 0, 0, {}), 0.0);  // underflow is 0, not an error
  EXPECT_NE(Error(std::string(500, '(') + "x" + std::string(500, ')')).find("nested deeper"),
            std::string::npos);
  try {
    P("x + gama");
    FAIL();
  } catch (const ExpressionError& e) {
    EXPECT_EQ(e.column(), 5);
    EXPECT_EQ(e.message(), "unknown name 'gama' (did you mean 'gamma'?)");
  }
}

TEST(Expression, NamesHelpers) {
  EXPECT_TRUE(IsIdentifier("x_1"));
  EXPECT_FALSE(IsIdentifier("1x"));
  EXPECT_FALSE(IsIdentifier("x-1"));
  EXPECT_FALSE(IsIdentifier(""));
  EXPECT_TRUE(IsReservedName("phi"));
  EXPECT_TRUE(IsReservedName("a"));
  EXPECT_TRUE(IsReservedName("tanh"));
  EXPECT_FALSE(IsReservedName("x"));
  EXPECT_EQ(ExprFunctionNames().size(), 11u);
  EXPECT_EQ(ClosestName("forcing_frequncy", {"name", "forcing_frequency"}), "forcing_frequency");
  EXPECT_EQ(ClosestName("zzz", {"name"}), "");
}

TEST(Expression, FoldingAndStrengthReduction) {
  const ExprSymbols sym{{"x", "v"}, {"delta", "alpha", "beta", "gamma"}, true};
  const std::vector<double> params = {0.1, 1.0, 0.04, 1.0};
  auto program = [&](const std::string& eq0, const std::string& eq1) {
    return ExprProgram({Expression::Parse(eq0, sym), Expression::Parse(eq1, sym)}, params);
  };
  // Duffing: x' = v is a gather and a store; no pow, no cos call, 1*x folded.
  const ExprProgram duffing = program("v", "-delta*v - alpha*x - beta*x^3 + gamma*cos(phi) + a");
  const std::string code = duffing.Disassemble();
  EXPECT_EQ(code.find("pow"), std::string::npos) << code;
  EXPECT_EQ(code.find("cos "), std::string::npos) << code;
  EXPECT_NE(code.find("cos_phi"), std::string::npos) << code;
  EXPECT_NE(code.find("mulc r"), std::string::npos) << code;
  EXPECT_EQ(code.find(", 1\n"), std::string::npos) << code;  // alpha*x, gamma*cos(phi): no *1
  // 2 gathers, 2 stores, -0.1*v, x*x, *x, *0.04, sub, sub (v - x), add cos, add a.
  EXPECT_LE(duffing.NumInstructions(), 12) << code;
  // Constant subexpressions fold to one constant.
  const ExprProgram folded = program("2*delta*3 + sqrt(4) - beta^2", "x + (1 - 1)");
  EXPECT_EQ(folded.NumInstructions(), 4) << folded.Disassemble();  // gather, const, 2 stores
  EXPECT_NE(folded.Disassemble().find("const r"), std::string::npos);
  EXPECT_EQ(folded.Disassemble().find("add"), std::string::npos) << folded.Disassemble();
  double out[2];
  const double x[] = {3.0, 4.0}, u = 0.0, c = 1.0, s = 0.0;
  folded.Run(1, x, &u, &c, &s, nullptr, out);
  EXPECT_DOUBLE_EQ(out[0], 0.6 + 2.0 - 0.0016);
  EXPECT_DOUBLE_EQ(out[1], 3.0);
  // x^n: multiplications only.
  for (int n : {2, 3, 5, 8, 13, 16, -1, -4}) {
    const ExprProgram p = program("x^" + std::to_string(n), "0");
    EXPECT_EQ(p.Disassemble().find("pow"), std::string::npos) << n;
    const double xs[] = {1.1, 0.0};
    p.Run(1, xs, &u, &c, &s, nullptr, out);
    EXPECT_NEAR(out[0], std::pow(1.1, n), 1e-14 * std::abs(std::pow(1.1, n))) << n;
  }
  EXPECT_NE(program("x^17", "0").Disassemble().find("powrc"), std::string::npos);
}

// Batched evaluation equals one-at-a-time evaluation bit for bit, and the
// tree walk within rounding, for chunk-boundary batch sizes.
TEST(Expression, BatchedEqualsScalar) {
  // A single state takes its own scalar path (ExprProgram::Run with n = 1):
  // bit for bit the chunks' result, for every instruction kind.
  const ExprSymbols sym{{"x", "v", "w", "y", "z"}, {"delta", "gamma"}, true};
  const std::vector<double> params = {0.3, 0.2};
  const std::vector<std::string> eqs = {
      "v*w - sin(x)^2 + a", "-delta*v + x - x^3 + gamma*cos(phi) + a*sin(phi)",
      "exp(-abs(w))*min(x, v) + max(phi, 1)/(1 + x^2) + tanh(v)",
      "tan(x/4) + log(1 + v^2) + sqrt(abs(w)) + abs(x)^1.5 + 2^v - 3/(1 + w^2) + (2 - y)*0.5 + "
      "max(x, 0.5) - min(v, -0.5) + pow(abs(v) + 1, w/3) + cos(y) - y/v + max(w, y)",
      "1.5"};
  std::vector<Expression> parsed;
  for (const auto& e : eqs) parsed.push_back(Expression::Parse(e, sym));
  const ExprProgram prog(parsed, params);
  const std::string code = prog.Disassemble();
  for (const char* op :
       {"gather", "store", "phi",  "const", "neg",   "add",   "sub",  "mul",  "div",   "pow",
        "min",    "max",   "addc", "mulc",  "divrc", "powrc", "minc", "maxc", "subcr", "divcr",
        "powcr",  "sin",   "cos",  "tan",   "exp",   "log",   "sqrt", "abs",  "tanh"})
    EXPECT_NE(code.find(std::string("\n") + op + " "), std::string::npos) << op << "\n" << code;
  const int dim = static_cast<int>(eqs.size());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-3.0, 3.0), P(0.0, 2.0 * std::numbers::pi);
  for (int n : {1, 63, 64, 65, 1000}) {
    std::vector<double> x(dim * n), u(n), c(n), s(n), phi(n), scale(n), batch(dim * n), one(dim);
    for (auto& v : x) v = U(rng);
    for (int i = 0; i < n; ++i) {
      u[i] = U(rng);
      phi[i] = P(rng);
      c[i] = std::cos(phi[i]);
      s[i] = std::sin(phi[i]);
      scale[i] = 0.5 + 0.5 * (i % 3);
    }
    prog.Run(n, x.data(), u.data(), c.data(), s.data(), scale.data(), batch.data());
    for (int i = 0; i < n; ++i) {
      prog.Run(1, &x[dim * i], &u[i], &c[i], &s[i], &scale[i], one.data());
      for (int j = 0; j < dim; ++j) {
        ASSERT_EQ(batch[dim * i + j], one[j]) << "n=" << n << " i=" << i << " j=" << j;
        const double ref =
            scale[i] * parsed[j].Evaluate(std::span<const double>(&x[dim * i], dim), u[i],
                                          std::atan2(s[i], c[i]) < 0
                                              ? std::atan2(s[i], c[i]) + 2 * std::numbers::pi
                                              : std::atan2(s[i], c[i]),
                                          params);
        ASSERT_NEAR(batch[dim * i + j], ref, 1e-12 * (1.0 + std::abs(ref)))
            << "n=" << n << " i=" << i << " j=" << j;
      }
    }
  }
}

}  // namespace
}  // namespace attractor
