#include "common/expression.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>

namespace attractor {

enum class ExprKind : unsigned char {
  kNumber,
  kVariable,
  kParameter,
  kPhi,
  kControl,
  kNeg,
  kAdd,
  kSub,
  kMul,
  kDiv,
  kPow,
  kCall
};
enum class ExprFunc : unsigned char {
  kSin,
  kCos,
  kTan,
  kExp,
  kLog,
  kSqrt,
  kAbs,
  kTanh,
  kPow,
  kMin,
  kMax
};

struct ExprNode {
  ExprKind kind = ExprKind::kNumber;
  int column = 0;                  // 1-based, of the token that made the node
  double number = 0.0;             // kNumber
  int index = 0;                   // kVariable, kParameter
  ExprFunc func = ExprFunc::kSin;  // kCall
  std::vector<ExprNode> args;      // operands: 1 (kNeg), 2 (binary), the arguments (kCall)
};

enum class ExprProgram::Op : unsigned char {
  kGather,
  kStore,
  kPhi,
  kConst,
  kNeg,
  kAdd,
  kSub,
  kMul,
  kDiv,
  kPow,
  kMin,
  kMax,  // dst = a op b
  kAddC,
  kMulC,
  kDivRC,
  kPowRC,
  kMinC,
  kMaxC,  // dst = a op c
  kSubCR,
  kDivCR,
  kPowCR,  // dst = c op a
  kSin,
  kCos,
  kTan,
  kExp,
  kLog,
  kSqrt,
  kAbs,
  kTanh
};

namespace {

constexpr int kMaxDepth = 200;

struct FuncInfo {
  const char* name;
  ExprFunc func;
  int arity;
};
constexpr FuncInfo kFuncs[] = {
    {"sin", ExprFunc::kSin, 1}, {"cos", ExprFunc::kCos, 1},   {"tan", ExprFunc::kTan, 1},
    {"exp", ExprFunc::kExp, 1}, {"log", ExprFunc::kLog, 1},   {"sqrt", ExprFunc::kSqrt, 1},
    {"abs", ExprFunc::kAbs, 1}, {"tanh", ExprFunc::kTanh, 1}, {"pow", ExprFunc::kPow, 2},
    {"min", ExprFunc::kMin, 2}, {"max", ExprFunc::kMax, 2},
};

const FuncInfo* FindFunc(std::string_view name) {
  for (const auto& f : kFuncs)
    if (name == f.name) return &f;
  return nullptr;
}
const FuncInfo& Info(ExprFunc func) {
  for (const auto& f : kFuncs)
    if (f.func == func) return f;
  return kFuncs[0];
}

// min and max that propagate NaN (std::fmin would hide a non-finite value).
inline double Min(double a, double b) { return a != a ? a : (b != b ? b : (b < a ? b : a)); }
inline double Max(double a, double b) { return a != a ? a : (b != b ? b : (b > a ? b : a)); }

inline double Apply1(ExprFunc f, double x) {
  switch (f) {
    case ExprFunc::kSin:
      return std::sin(x);
    case ExprFunc::kCos:
      return std::cos(x);
    case ExprFunc::kTan:
      return std::tan(x);
    case ExprFunc::kExp:
      return std::exp(x);
    case ExprFunc::kLog:
      return std::log(x);
    case ExprFunc::kSqrt:
      return std::sqrt(x);
    case ExprFunc::kAbs:
      return std::abs(x);
    case ExprFunc::kTanh:
      return std::tanh(x);
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}
inline double Apply2(ExprFunc f, double a, double b) {
  switch (f) {
    case ExprFunc::kPow:
      return std::pow(a, b);
    case ExprFunc::kMin:
      return Min(a, b);
    case ExprFunc::kMax:
      return Max(a, b);
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}

bool IsNameStart(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
bool IsNameChar(char c) { return IsNameStart(c) || (c >= '0' && c <= '9'); }
bool IsDigit(char c) { return c >= '0' && c <= '9'; }

size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
      diag = up;
    }
  }
  return row[b.size()];
}

// 'c', or (byte 0xNN) when c is not printable.
std::string Quoted(char c) {
  const auto b = static_cast<unsigned char>(c);
  if (b >= 0x20 && b < 0x7f) return "'" + std::string(1, c) + "'";
  char buf[16];
  std::snprintf(buf, sizeof buf, "(byte 0x%02x)", b);
  return buf;
}

class Parser {
 public:
  Parser(std::string_view text, const ExprSymbols& symbols) : s_(text), sym_(symbols) {}

  ExprNode ParseAll() {
    Skip();
    if (pos_ == s_.size()) Fail(pos_, "empty expression");
    ExprNode e = Expr();
    Skip();
    if (pos_ < s_.size()) {
      const char c = s_[pos_];
      if (c == ')') Fail(pos_, "unmatched ')'");
      if (!IsNameChar(c) && c != '.' && c != '(') Fail(pos_, "unexpected character " + Quoted(c));
      Fail(pos_, "expected an operator before '" + Token(pos_) + "'");
    }
    return e;
  }

 private:
  [[noreturn]] void Fail(size_t at, const std::string& message) {
    throw ExpressionError(static_cast<int>(at) + 1, message);
  }
  void Skip() {
    while (pos_ < s_.size() &&
           (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r'))
      ++pos_;
  }
  bool Eat(char c) {
    Skip();
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  // The token at i, for messages: a name, a number or one character.
  std::string Token(size_t i) const {
    size_t j = i;
    if (IsNameChar(s_[i]) || s_[i] == '.')
      while (j < s_.size() && (IsNameChar(s_[j]) || s_[j] == '.')) ++j;
    else
      j = i + 1;
    return std::string(s_.substr(i, j - i));
  }
  ExprNode Node(ExprKind kind, size_t at, std::vector<ExprNode> args = {}) {
    ExprNode n;
    n.kind = kind;
    n.column = static_cast<int>(at) + 1;
    n.args = std::move(args);
    return n;
  }

  // Guards the recursion depth (a file of 10^5 '(' must not crash us).
  struct Depth {
    Parser* p;
    Depth(Parser* parser, size_t at) : p(parser) {
      if (++p->depth_ > kMaxDepth)
        p->Fail(at, "expression nested deeper than " + std::to_string(kMaxDepth));
    }
    ~Depth() { --p->depth_; }
  };

  ExprNode Expr() {
    Depth guard(this, pos_);
    ExprNode left = Term();
    for (;;) {
      Skip();
      if (pos_ >= s_.size() || (s_[pos_] != '+' && s_[pos_] != '-')) return left;
      const size_t at = pos_;
      const ExprKind kind = s_[pos_++] == '+' ? ExprKind::kAdd : ExprKind::kSub;
      ExprNode right = Term();
      left = Node(kind, at, {std::move(left), std::move(right)});
    }
  }
  ExprNode Term() {
    ExprNode left = Unary();
    for (;;) {
      Skip();
      if (pos_ >= s_.size() || (s_[pos_] != '*' && s_[pos_] != '/')) return left;
      const size_t at = pos_;
      const ExprKind kind = s_[pos_++] == '*' ? ExprKind::kMul : ExprKind::kDiv;
      ExprNode right = Unary();
      left = Node(kind, at, {std::move(left), std::move(right)});
    }
  }
  ExprNode Unary() {
    Skip();
    Depth guard(this, pos_);
    if (pos_ < s_.size() && (s_[pos_] == '-' || s_[pos_] == '+')) {
      const size_t at = pos_;
      const bool minus = s_[pos_++] == '-';
      ExprNode operand = Unary();
      if (!minus) return operand;
      std::vector<ExprNode> args;
      args.push_back(std::move(operand));
      return Node(ExprKind::kNeg, at, std::move(args));
    }
    return Power();
  }
  ExprNode Power() {
    ExprNode base = Primary();
    Skip();
    if (pos_ < s_.size() && s_[pos_] == '^') {
      const size_t at = pos_++;
      ExprNode exponent = Unary();
      return Node(ExprKind::kPow, at, {std::move(base), std::move(exponent)});
    }
    return base;
  }
  ExprNode Primary() {
    Skip();
    if (pos_ >= s_.size()) Fail(pos_, "expected an operand, got the end of the expression");
    const char c = s_[pos_];
    if (c == '(') {
      const size_t open = pos_++;
      ExprNode inner = Expr();
      if (!Eat(')'))
        Fail(pos_, "expected ')' (to close the '(' at column " + std::to_string(open + 1) + ")");
      return inner;
    }
    if (IsDigit(c) || c == '.') return Number();
    if (IsNameStart(c)) return Name();
    if (c == ')') Fail(pos_, "expected an operand before ')'");
    if (c == ',') Fail(pos_, "expected an operand before ','");
    if (c == '*' || c == '/' || c == '^')
      Fail(pos_, "expected an operand before '" + std::string(1, c) + "'");
    Fail(pos_, "unexpected character " + Quoted(c));
  }
  ExprNode Number() {
    const size_t at = pos_;
    size_t i = pos_, digits = 0;
    while (i < s_.size() && IsDigit(s_[i])) ++i, ++digits;
    if (i < s_.size() && s_[i] == '.') {
      ++i;
      while (i < s_.size() && IsDigit(s_[i])) ++i, ++digits;
    }
    bool ok = digits > 0;
    if (ok && i < s_.size() && (s_[i] == 'e' || s_[i] == 'E')) {
      size_t j = i + 1;
      if (j < s_.size() && (s_[j] == '+' || s_[j] == '-')) ++j;
      if (j < s_.size() && IsDigit(s_[j])) {
        while (j < s_.size() && IsDigit(s_[j])) ++j;
        i = j;
      } else {
        ok = false;
        i = j;
      }
    }
    if (ok && i < s_.size() && IsNameStart(s_[i]))
      Fail(i, "expected an operator after the number '" + std::string(s_.substr(at, i - at)) + "'");
    if (!ok || (i < s_.size() && (IsNameChar(s_[i]) || s_[i] == '.'))) {
      while (i < s_.size() && (IsNameChar(s_[i]) || s_[i] == '.')) ++i;
      Fail(at, "malformed number '" + std::string(s_.substr(at, i - at)) + "'");
    }
    double v = 0.0;
    const auto [end, ec] = std::from_chars(s_.data() + at, s_.data() + i, v);
    const std::string text(s_.substr(at, i - at));
    if (ec == std::errc::result_out_of_range || !std::isfinite(v)) {
      // from_chars reports underflow as out of range too: a tiny number is 0.
      if (ec == std::errc::result_out_of_range && std::strtod(text.c_str(), nullptr) == 0.0)
        v = 0.0;
      else
        Fail(at, "number '" + text + "' is not finite");
    } else if (ec != std::errc() || end != s_.data() + i) {
      Fail(at, "malformed number '" + text + "'");
    }
    pos_ = i;
    ExprNode n = Node(ExprKind::kNumber, at);
    n.number = v;
    return n;
  }
  ExprNode Name() {
    const size_t at = pos_;
    while (pos_ < s_.size() && IsNameChar(s_[pos_])) ++pos_;
    const std::string name(s_.substr(at, pos_ - at));
    Skip();
    if (pos_ < s_.size() && s_[pos_] == '(') return Call(name, at);
    if (FindFunc(name)) Fail(at, "'" + name + "' is a function: write " + name + "(...)");
    for (size_t j = 0; j < sym_.variables.size(); ++j)
      if (sym_.variables[j] == name) {
        ExprNode n = Node(ExprKind::kVariable, at);
        n.index = static_cast<int>(j);
        return n;
      }
    for (size_t j = 0; j < sym_.parameters.size(); ++j)
      if (sym_.parameters[j] == name) {
        ExprNode n = Node(ExprKind::kParameter, at);
        n.index = static_cast<int>(j);
        return n;
      }
    if (name == "a") return Node(ExprKind::kControl, at);
    if (name == "phi") {
      if (sym_.forced) return Node(ExprKind::kPhi, at);
      Fail(at,
           "unknown name 'phi' (the phase exists only in a forced system: set "
           "forcing_frequency)");
    }
    Fail(at, "unknown name '" + name + "'" + Suggest(name));
  }
  ExprNode Call(const std::string& name, size_t at) {
    const FuncInfo* f = FindFunc(name);
    if (!f) {
      const bool known =
          std::find(sym_.variables.begin(), sym_.variables.end(), name) != sym_.variables.end() ||
          std::find(sym_.parameters.begin(), sym_.parameters.end(), name) !=
              sym_.parameters.end() ||
          name == "a" || name == "phi";
      if (known) Fail(at, "'" + name + "' is not a function (write " + name + "*(...))");
      std::string list;
      for (const auto& g : kFuncs) list += std::string(list.empty() ? "" : " ") + g.name;
      Fail(at, "unknown function '" + name + "' (known: " + list + ")");
    }
    ++pos_;  // '('
    std::vector<ExprNode> args;
    Skip();
    if (pos_ < s_.size() && s_[pos_] == ')') {
      ++pos_;
    } else {
      for (;;) {
        args.push_back(Expr());
        if (Eat(',')) continue;
        if (Eat(')')) break;
        Fail(pos_, "expected ',' or ')' in the arguments of " + name + "()");
      }
    }
    if (static_cast<int>(args.size()) != f->arity)
      Fail(at, name + "() takes " + std::to_string(f->arity) + " argument" +
                   (f->arity == 1 ? "" : "s") + ", got " + std::to_string(args.size()));
    ExprNode n = Node(ExprKind::kCall, at, std::move(args));
    n.func = f->func;
    return n;
  }
  std::string Suggest(const std::string& name) const {
    std::vector<std::string> known = sym_.variables;
    known.insert(known.end(), sym_.parameters.begin(), sym_.parameters.end());
    if (sym_.forced) known.push_back("phi");
    known.push_back("a");
    const std::string best = ClosestName(name, known);
    if (!best.empty()) return " (did you mean '" + best + "'?)";
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    return " (known: " + list + ")";
  }

  std::string_view s_;
  const ExprSymbols& sym_;
  size_t pos_ = 0;
  int depth_ = 0;
};

// Precedence for printing: 1 + -, 2 * /, 3 unary minus, 4 ^, 5 operands.
int Precedence(const ExprNode& n) {
  switch (n.kind) {
    case ExprKind::kAdd:
    case ExprKind::kSub:
      return 1;
    case ExprKind::kMul:
    case ExprKind::kDiv:
      return 2;
    case ExprKind::kNeg:
      return 3;
    case ExprKind::kPow:
      return 4;
    default:
      return 5;
  }
}

void Print(const ExprNode& n, const ExprSymbols& sym, std::string& out);
void PrintWrapped(const ExprNode& n, bool wrap, const ExprSymbols& sym, std::string& out) {
  if (wrap) out += '(';
  Print(n, sym, out);
  if (wrap) out += ')';
}
void Print(const ExprNode& n, const ExprSymbols& sym, std::string& out) {
  switch (n.kind) {
    case ExprKind::kNumber: {
      char buf[40];
      std::snprintf(buf, sizeof buf, "%.17g", n.number);
      out += buf;
      return;
    }
    case ExprKind::kVariable:
      out += sym.variables[n.index];
      return;
    case ExprKind::kParameter:
      out += sym.parameters[n.index];
      return;
    case ExprKind::kPhi:
      out += "phi";
      return;
    case ExprKind::kControl:
      out += "a";
      return;
    case ExprKind::kNeg:
      out += '-';
      PrintWrapped(n.args[0], Precedence(n.args[0]) < 3, sym, out);
      return;
    case ExprKind::kAdd:
    case ExprKind::kSub:
      Print(n.args[0], sym, out);
      out += n.kind == ExprKind::kAdd ? " + " : " - ";
      PrintWrapped(n.args[1], Precedence(n.args[1]) <= 1, sym, out);
      return;
    case ExprKind::kMul:
    case ExprKind::kDiv:
      PrintWrapped(n.args[0], Precedence(n.args[0]) < 2, sym, out);
      out += n.kind == ExprKind::kMul ? '*' : '/';
      PrintWrapped(n.args[1], Precedence(n.args[1]) <= 2, sym, out);
      return;
    case ExprKind::kPow:
      PrintWrapped(n.args[0], Precedence(n.args[0]) < 5, sym, out);
      out += '^';
      PrintWrapped(n.args[1], Precedence(n.args[1]) < 3, sym, out);
      return;
    case ExprKind::kCall:
      out += Info(n.func).name;
      out += '(';
      for (size_t i = 0; i < n.args.size(); ++i) {
        if (i) out += ", ";
        Print(n.args[i], sym, out);
      }
      out += ')';
      return;
  }
}

double Eval(const ExprNode& n, std::span<const double> x, double u, double phi,
            std::span<const double> params) {
  auto arg = [&](int i) { return Eval(n.args[i], x, u, phi, params); };
  switch (n.kind) {
    case ExprKind::kNumber:
      return n.number;
    case ExprKind::kVariable:
      return x[n.index];
    case ExprKind::kParameter:
      return params[n.index];
    case ExprKind::kPhi:
      return phi;
    case ExprKind::kControl:
      return u;
    case ExprKind::kNeg:
      return -arg(0);
    case ExprKind::kAdd:
      return arg(0) + arg(1);
    case ExprKind::kSub:
      return arg(0) - arg(1);
    case ExprKind::kMul:
      return arg(0) * arg(1);
    case ExprKind::kDiv:
      return arg(0) / arg(1);
    case ExprKind::kPow:
      return std::pow(arg(0), arg(1));
    case ExprKind::kCall:
      return n.args.size() == 1 ? Apply1(n.func, arg(0)) : Apply2(n.func, arg(0), arg(1));
  }
  return 0.0;
}

}  // namespace

ExpressionError::ExpressionError(int column, const std::string& message)
    : InputError("column " + std::to_string(column) + ": " + message),
      column_(column),
      message_(message) {}

bool IsIdentifier(std::string_view name) {
  if (name.empty() || !IsNameStart(name[0])) return false;
  return std::all_of(name.begin(), name.end(), IsNameChar);
}

const std::vector<std::string>& ExprFunctionNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& f : kFuncs) v.push_back(f.name);
    return v;
  }();
  return names;
}

std::string ClosestName(std::string_view name, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_d = 3;
  for (const auto& k : candidates) {
    const size_t d = EditDistance(name, k);
    if (d < best_d && d < std::max(name.size(), k.size())) best_d = d, best = k;
  }
  return best;
}

bool IsReservedName(std::string_view name) {
  return name == "phi" || name == "a" || FindFunc(name) != nullptr;
}

Expression Expression::Parse(std::string_view text, const ExprSymbols& symbols) {
  Expression e;
  e.root_ = std::make_shared<const ExprNode>(Parser(text, symbols).ParseAll());
  e.symbols_ = std::make_shared<const ExprSymbols>(symbols);
  return e;
}

std::string Expression::ToString() const {
  std::string out;
  Print(*root_, *symbols_, out);
  return out;
}

double Expression::Evaluate(std::span<const double> x, double u, double phi,
                            std::span<const double> params) const {
  return Eval(*root_, x, u, phi, params);
}

// ---- Compiler.

namespace {

using Op = ExprProgram::Op;
using Instr = ExprProgram::Instr;

// An operand while compiling: a constant, or a slot (register or input).
struct Val {
  bool is_const = false;
  double c = 0.0;
  int slot = -1;
  bool temp = false;  // a scratch register this value owns
};

// Input slots, renumbered after the registers once their count is known.
constexpr int kSlotU = -1, kSlotCos = -2, kSlotSin = -3;

class Compiler {
 public:
  Compiler(int dim, std::span<const double> params) : dim_(dim), params_(params) {
    var_reg_.assign(dim, -1);
  }

  void Equation(int j, const ExprNode& root) {
    Val v = Compile(root);
    if (v.is_const) {
      const int r = Alloc();
      Emit(Op::kConst, r, 0, 0, v.c);
      v = {false, 0.0, r, true};
    }
    Emit(Op::kStore, j, v.slot, 0, 0.0);
    Release(v);
  }

  // The program: gathers (and the phase) first, then the body; input slots
  // numbered after the registers.
  std::vector<Instr> Finish(int* registers) {
    std::vector<Instr> code;
    for (int j = 0; j < dim_; ++j)
      if (var_reg_[j] >= 0) code.push_back({Op::kGather, var_reg_[j], j, 0, 0.0});
    if (phi_reg_ >= 0) code.push_back({Op::kPhi, phi_reg_, kSlotCos, kSlotSin, 0.0});
    code.insert(code.end(), body_.begin(), body_.end());
    auto fix = [&](int& s) {
      if (s < 0) s = next_reg_ + (-s - 1);
    };
    for (auto& in : code) {
      if (in.op == Op::kGather) continue;
      if (in.op != Op::kStore) fix(in.dst);
      fix(in.a);
      fix(in.b);
    }
    *registers = next_reg_;
    return code;
  }

 private:
  int Alloc() {
    if (!free_.empty()) {
      const int r = free_.back();
      free_.pop_back();
      return r;
    }
    return next_reg_++;
  }
  void Release(const Val& v) {
    if (v.temp) free_.push_back(v.slot);
  }
  void Emit(Op op, int dst, int a, int b, double c) { body_.push_back({op, dst, a, b, c}); }
  static Val Const(double c) { return {true, c, -1, false}; }

  // dst = op(operands) into a register that is neither operand (so that the
  // evaluator's loops may declare dst __restrict and vectorize).
  Val EmitOp(Op op, const Val& a, const Val* b, double c) {
    const int r = Alloc();
    Release(a);
    if (b) Release(*b);
    Emit(op, r, a.slot, b ? b->slot : 0, c);
    return {false, 0.0, r, true};
  }

  // x^n for an integer n, |n| <= 16: square-and-multiply. Intermediate
  // registers are released only at the end, so none is reused too early.
  Val IntPower(const Val& x, int n) {
    std::vector<Val> owned;
    auto mul = [&](const Val& p, const Val& q) {
      const Val v{false, 0.0, Alloc(), true};
      Emit(Op::kMul, v.slot, p.slot, q.slot, 0.0);
      owned.push_back(v);
      return v;
    };
    Val base = x, acc;
    bool have = false;
    for (int k = n < 0 ? -n : n;;) {
      if (k & 1) {
        acc = have ? mul(acc, base) : base;
        have = true;
      }
      k >>= 1;
      if (k == 0) break;
      base = mul(base, base);
    }
    for (const Val& v : owned)
      if (v.slot != acc.slot) Release(v);
    if (x.temp && x.slot != acc.slot) Release(x);
    if (n < 0) return EmitOp(Op::kDivCR, acc, nullptr, 1.0);
    return acc;
  }

  Val Compile(const ExprNode& n) {
    switch (n.kind) {
      case ExprKind::kNumber:
        return Const(n.number);
      case ExprKind::kParameter:
        return Const(params_[n.index]);
      case ExprKind::kVariable:
        if (var_reg_[n.index] < 0) var_reg_[n.index] = next_reg_++;
        return {false, 0.0, var_reg_[n.index], false};
      case ExprKind::kPhi:
        if (phi_reg_ < 0) phi_reg_ = next_reg_++;
        return {false, 0.0, phi_reg_, false};
      case ExprKind::kControl:
        return {false, 0.0, kSlotU, false};
      case ExprKind::kNeg: {
        const Val a = Compile(n.args[0]);
        if (a.is_const) return Const(-a.c);
        return EmitOp(Op::kNeg, a, nullptr, 0.0);
      }
      case ExprKind::kAdd:
      case ExprKind::kSub:
      case ExprKind::kMul:
      case ExprKind::kDiv:
      case ExprKind::kPow: {
        const ExprFunc f = n.kind == ExprKind::kPow ? ExprFunc::kPow : ExprFunc::kSin;
        return Binary(n.kind, f, Compile(n.args[0]), Compile(n.args[1]));
      }
      case ExprKind::kCall: {
        if (n.args.size() == 2)
          return Binary(ExprKind::kCall, n.func, Compile(n.args[0]), Compile(n.args[1]));
        // cos(phi) and sin(phi) come with the batch.
        if (n.args[0].kind == ExprKind::kPhi && n.func == ExprFunc::kCos)
          return {false, 0.0, kSlotCos, false};
        if (n.args[0].kind == ExprKind::kPhi && n.func == ExprFunc::kSin)
          return {false, 0.0, kSlotSin, false};
        const Val a = Compile(n.args[0]);
        if (a.is_const) return Const(Apply1(n.func, a.c));
        static constexpr Op kOps[] = {Op::kSin, Op::kCos,  Op::kTan, Op::kExp,
                                      Op::kLog, Op::kSqrt, Op::kAbs, Op::kTanh};
        return EmitOp(kOps[static_cast<int>(n.func)], a, nullptr, 0.0);
      }
    }
    return Const(0.0);
  }

  // A binary operation (kind, or kCall with func pow/min/max).
  Val Binary(ExprKind kind, ExprFunc func, const Val& a, const Val& b) {
    if (kind == ExprKind::kCall && func == ExprFunc::kPow) kind = ExprKind::kPow;
    if (a.is_const && b.is_const) {
      switch (kind) {
        case ExprKind::kAdd:
          return Const(a.c + b.c);
        case ExprKind::kSub:
          return Const(a.c - b.c);
        case ExprKind::kMul:
          return Const(a.c * b.c);
        case ExprKind::kDiv:
          return Const(a.c / b.c);
        case ExprKind::kPow:
          return Const(std::pow(a.c, b.c));
        default:
          return Const(Apply2(func, a.c, b.c));
      }
    }
    switch (kind) {
      case ExprKind::kAdd:
        if (a.is_const) return a.c == 0.0 ? b : EmitOp(Op::kAddC, b, nullptr, a.c);
        if (b.is_const) return b.c == 0.0 ? a : EmitOp(Op::kAddC, a, nullptr, b.c);
        return EmitOp(Op::kAdd, a, &b, 0.0);
      case ExprKind::kSub:
        if (a.is_const)
          return a.c == 0.0 ? EmitOp(Op::kNeg, b, nullptr, 0.0)
                            : EmitOp(Op::kSubCR, b, nullptr, a.c);
        if (b.is_const) return b.c == 0.0 ? a : EmitOp(Op::kAddC, a, nullptr, -b.c);
        return EmitOp(Op::kSub, a, &b, 0.0);
      case ExprKind::kMul: {
        if (a.is_const || b.is_const) {
          const double c = a.is_const ? a.c : b.c;
          const Val& v = a.is_const ? b : a;
          if (c == 1.0) return v;
          if (c == -1.0) return EmitOp(Op::kNeg, v, nullptr, 0.0);
          return EmitOp(Op::kMulC, v, nullptr, c);
        }
        return EmitOp(Op::kMul, a, &b, 0.0);
      }
      case ExprKind::kDiv:
        if (a.is_const) return EmitOp(Op::kDivCR, b, nullptr, a.c);
        if (b.is_const) return b.c == 1.0 ? a : EmitOp(Op::kDivRC, a, nullptr, b.c);
        return EmitOp(Op::kDiv, a, &b, 0.0);
      case ExprKind::kPow:
        if (a.is_const) return EmitOp(Op::kPowCR, b, nullptr, a.c);
        if (b.is_const) {
          if (b.c == 0.0) {
            Release(a);
            return Const(1.0);  // std::pow(x, 0) is 1 for every x
          }
          if (b.c == std::trunc(b.c) && std::abs(b.c) <= 16.0)
            return IntPower(a, static_cast<int>(b.c));
          return EmitOp(Op::kPowRC, a, nullptr, b.c);
        }
        return EmitOp(Op::kPow, a, &b, 0.0);
      default: {
        const bool is_min = func == ExprFunc::kMin;
        if (a.is_const || b.is_const)
          return EmitOp(is_min ? Op::kMinC : Op::kMaxC, a.is_const ? b : a, nullptr,
                        a.is_const ? a.c : b.c);
        return EmitOp(is_min ? Op::kMin : Op::kMax, a, &b, 0.0);
      }
    }
  }

  int dim_;
  std::span<const double> params_;
  std::vector<int> var_reg_;
  int phi_reg_ = -1;
  int next_reg_ = 0;
  std::vector<int> free_;
  std::vector<Instr> body_;
};

}  // namespace

ExprProgram::ExprProgram(const std::vector<Expression>& equations, std::span<const double> params)
    : dim_(static_cast<int>(equations.size())) {
  Compiler c(dim_, params);
  for (int j = 0; j < dim_; ++j) c.Equation(j, equations[j].root());
  code_ = c.Finish(&registers_);
}

namespace {

// Loops of one instruction over a chunk of m states.
// d[i] = f(a[i], b[i]) over a chunk. The parameters are __restrict (GCC
// honours it on parameters, also once inlined): the compiler never writes an
// operand's register (Compiler::EmitOp); a and b are only read.
template <int kFixed, typename F>
inline void Map(int m_runtime, double* __restrict d, const double* __restrict a,
                const double* __restrict b, F f) {
  const int m = kFixed > 0 ? kFixed : m_runtime;
  for (int i = 0; i < m; ++i) d[i] = f(a[i], b[i]);
}

// d[i] = x[i*dim + j]: one variable of a chunk of states (kDim > 0: dim ==
// kDim, a constant stride the compiler vectorizes with shuffles).
template <int kFixed, int kDim>
inline void GatherLoop(int m_runtime, double* __restrict d, const double* __restrict x,
                       int dim_runtime, int j) {
  const int m = kFixed > 0 ? kFixed : m_runtime;
  const int dim = kDim > 0 ? kDim : dim_runtime;
  for (int i = 0; i < m; ++i) d[i] = x[i * dim + j];
}

// y[i*dim + j] = s[i] * a[i] (s == nullptr: 1).
template <int kFixed, int kDim>
inline void StoreLoop(int m_runtime, double* __restrict y, const double* __restrict a,
                      const double* __restrict s, int dim_runtime, int j) {
  const int m = kFixed > 0 ? kFixed : m_runtime;
  const int dim = kDim > 0 ? kDim : dim_runtime;
  if (s)
    for (int i = 0; i < m; ++i) y[i * dim + j] = s[i] * a[i];
  else
    for (int i = 0; i < m; ++i) y[i * dim + j] = a[i];
}

// The strided loops with the common dimensions as constants.
template <int kFixed>
void Gather(int m, double* d, const double* x, int dim, int j) {
  switch (dim) {
    case 1:
      return GatherLoop<kFixed, 1>(m, d, x, dim, j);
    case 2:
      return GatherLoop<kFixed, 2>(m, d, x, dim, j);
    case 3:
      return GatherLoop<kFixed, 3>(m, d, x, dim, j);
    case 4:
      return GatherLoop<kFixed, 4>(m, d, x, dim, j);
    default:
      return GatherLoop<kFixed, 0>(m, d, x, dim, j);
  }
}
template <int kFixed>
void Store(int m, double* y, const double* a, const double* s, int dim, int j) {
  switch (dim) {
    case 1:
      return StoreLoop<kFixed, 1>(m, y, a, s, dim, j);
    case 2:
      return StoreLoop<kFixed, 2>(m, y, a, s, dim, j);
    case 3:
      return StoreLoop<kFixed, 3>(m, y, a, s, dim, j);
    case 4:
      return StoreLoop<kFixed, 4>(m, y, a, s, dim, j);
    default:
      return StoreLoop<kFixed, 0>(m, y, a, s, dim, j);
  }
}

// The phase in [0, 2 pi) from its cosine and sine.
inline double Phase(double c, double s) {
  const double p = std::atan2(s, c);
  return p < 0.0 ? p + 2.0 * std::numbers::pi : p;
}

// Every instruction but gather and store: its value from the operands p
// (slot a), q (slot b, for the binary ops and phi) and the constant c. One
// table for the chunks' loops and the one-state path.
#define ATTRACTOR_ARITHMETIC(X) \
  X(kPhi, Phase(p, q))          \
  X(kConst, c)                  \
  X(kNeg, -p)                   \
  X(kAdd, p + q)                \
  X(kSub, p - q)                \
  X(kMul, p* q)                 \
  X(kDiv, p / q)                \
  X(kPow, std::pow(p, q))       \
  X(kMin, Min(p, q))            \
  X(kMax, Max(p, q))            \
  X(kAddC, p + c)               \
  X(kMulC, p* c)                \
  X(kDivRC, p / c)              \
  X(kPowRC, std::pow(p, c))     \
  X(kMinC, Min(p, c))           \
  X(kMaxC, Max(p, c))           \
  X(kSubCR, c - p)              \
  X(kDivCR, c / p)              \
  X(kPowCR, std::pow(c, p))     \
  X(kSin, std::sin(p))          \
  X(kCos, std::cos(p))          \
  X(kTan, std::tan(p))          \
  X(kExp, std::exp(p))          \
  X(kLog, std::log(p))          \
  X(kSqrt, std::sqrt(p))        \
  X(kAbs, std::abs(p))          \
  X(kTanh, std::tanh(p))

// Whether an instruction reads slot b.
inline bool TakesB(ExprProgram::Op op) {
  using Op = ExprProgram::Op;
  return op == Op::kPhi || (op >= Op::kAdd && op <= Op::kMax);
}

#define ATTRACTOR_LOOP(expr)                        \
  Map<kFixed>(m, d, a, b, [=](double p, double q) { \
    (void)p, (void)q;                               \
    return (expr);                                  \
  })

// One chunk of m states (m == kFixed if kFixed > 0: loops of a constant trip
// count for full chunks, which the compiler vectorizes without remainders).
template <int kFixed>
void RunChunk(const std::vector<Instr>& code, double* const* table, int m_runtime, int dim,
              const double* xb, const double* scale, double* yb) {
  const int m = kFixed > 0 ? kFixed : m_runtime;
  for (const Instr& in : code) {
    if (in.op == Op::kGather) {
      Gather<kFixed>(m, table[in.dst], xb, dim, in.a);
      continue;
    }
    if (in.op == Op::kStore) {
      Store<kFixed>(m, yb, table[in.a], scale, dim, in.dst);
      continue;
    }
    double* d = table[in.dst];
    const double* a = table[in.a];
    const double* b = TakesB(in.op) ? table[in.b] : a;
    const double c = in.c;
    switch (in.op) {
      case Op::kGather:
      case Op::kStore:
        break;
#define ATTRACTOR_CASE(op, expr) \
  case Op::op:                   \
    ATTRACTOR_LOOP(expr);        \
    break;
        ATTRACTOR_ARITHMETIC(ATTRACTOR_CASE)
#undef ATTRACTOR_CASE
    }
  }
}

}  // namespace

void ExprProgram::Run(int n, const double* x, const double* u, const double* cos_phi,
                      const double* sin_phi, const double* scale, double* dxdt) const {
  if (n == 1) return RunOne(x, u, cos_phi, sin_phi, scale, dxdt);
  // Registers (on the stack when few), then the three inputs: a pointer per slot.
  constexpr int kStackRegisters = 32;
  alignas(64) double stack[kStackRegisters * kChunk];
  double* stack_table[kStackRegisters + 3];
  thread_local std::vector<double> heap;
  thread_local std::vector<double*> heap_table;
  double* regs = stack;
  double** table = stack_table;
  if (registers_ > kStackRegisters) {
    heap.resize(static_cast<size_t>(registers_) * kChunk);
    heap_table.resize(registers_ + 3);
    regs = heap.data();
    table = heap_table.data();
  }
  for (int r = 0; r < registers_; ++r) table[r] = regs + static_cast<size_t>(r) * kChunk;
  const int dim = dim_;
  for (int base = 0; base < n; base += kChunk) {
    const int m = std::min(kChunk, n - base);
    table[registers_] = const_cast<double*>(u + base);
    table[registers_ + 1] = cos_phi ? const_cast<double*>(cos_phi + base) : nullptr;
    table[registers_ + 2] = sin_phi ? const_cast<double*>(sin_phi + base) : nullptr;
    const double* xb = x + static_cast<size_t>(base) * dim;
    double* yb = dxdt + static_cast<size_t>(base) * dim;
    const double* sb = scale ? scale + base : nullptr;
    // Full chunks, then the rest.
    if (m == kChunk)
      RunChunk<kChunk>(code_, table, m, dim, xb, sb, yb);
    else
      RunChunk<0>(code_, table, m, dim, xb, sb, yb);
  }
}

#undef ATTRACTOR_LOOP

// One state (a single environment): the same operations, in the same order,
// on scalar slots (the registers, then u, cos_phi, sin_phi), without the
// chunk's pointer table and loops, which were 40% of a one-environment
// control step.
void ExprProgram::RunOne(const double* x, const double* u, const double* cos_phi,
                         const double* sin_phi, const double* scale, double* dxdt) const {
  constexpr int kStackSlots = 64;
  double stack[kStackSlots];
  thread_local std::vector<double> heap;
  double* r = stack;
  if (registers_ + 3 > kStackSlots) {
    heap.resize(static_cast<size_t>(registers_) + 3);
    r = heap.data();
  }
  r[registers_] = u[0];
  r[registers_ + 1] = cos_phi ? cos_phi[0] : 0.0;
  r[registers_ + 2] = sin_phi ? sin_phi[0] : 0.0;
  for (const Instr& in : code_) {
    if (in.op == Op::kGather) {
      r[in.dst] = x[in.a];
      continue;
    }
    if (in.op == Op::kStore) {
      dxdt[in.dst] = scale ? scale[0] * r[in.a] : r[in.a];
      continue;
    }
    const double p = r[in.a];
    const double q = TakesB(in.op) ? r[in.b] : p;
    const double c = in.c;
    (void)q, (void)c;
    switch (in.op) {
      case Op::kGather:
      case Op::kStore:
        break;
#define ATTRACTOR_CASE(op, expr) \
  case Op::op:                   \
    r[in.dst] = (expr);          \
    break;
        ATTRACTOR_ARITHMETIC(ATTRACTOR_CASE)
#undef ATTRACTOR_CASE
    }
  }
}

#undef ATTRACTOR_ARITHMETIC

std::string ExprProgram::Disassemble() const {
  static const char* const kNames[] = {
      "gather", "store", "phi",  "const", "neg",   "add",   "sub",  "mul",  "div",   "pow",
      "min",    "max",   "addc", "mulc",  "divrc", "powrc", "minc", "maxc", "subcr", "divcr",
      "powcr",  "sin",   "cos",  "tan",   "exp",   "log",   "sqrt", "abs",  "tanh"};
  auto slot = [&](int s) {
    if (s == registers_) return std::string("a");
    if (s == registers_ + 1) return std::string("cos_phi");
    if (s == registers_ + 2) return std::string("sin_phi");
    return "r" + std::to_string(s);
  };
  std::string out;
  char c[40];
  for (const Instr& in : code_) {
    std::snprintf(c, sizeof c, "%.17g", in.c);
    out += kNames[static_cast<int>(in.op)];
    switch (in.op) {
      case Op::kGather:
        out += " " + slot(in.dst) + " = x" + std::to_string(in.a);
        break;
      case Op::kStore:
        out += " dx" + std::to_string(in.dst) + " = " + slot(in.a);
        break;
      case Op::kConst:
        out += " " + slot(in.dst) + " = " + c;
        break;
      case Op::kPhi:
      case Op::kAdd:
      case Op::kSub:
      case Op::kMul:
      case Op::kDiv:
      case Op::kPow:
      case Op::kMin:
      case Op::kMax:
        out += " " + slot(in.dst) + " = " + slot(in.a) + ", " + slot(in.b);
        break;
      case Op::kAddC:
      case Op::kMulC:
      case Op::kDivRC:
      case Op::kPowRC:
      case Op::kMinC:
      case Op::kMaxC:
      case Op::kSubCR:
      case Op::kDivCR:
      case Op::kPowCR:
        out += " " + slot(in.dst) + " = " + slot(in.a) + ", " + c;
        break;
      default:
        out += " " + slot(in.dst) + " = " + slot(in.a);
        break;
    }
    out += '\n';
  }
  return out;
}

}  // namespace attractor
