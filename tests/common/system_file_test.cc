#include "common/system_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include "common/duffing.h"
#include "common/episode.h"
#include "common/errors.h"
#include "common/integrator.h"
#include "common/proto_convert.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

// The issue's example, exactly as written.
const char* const kDoubleWell = R"(
[system]
name = "double-well"
variables = ["x", "v"]
parameters = { delta = 0.3, gamma = 0.2, omega = 1.2 }
forcing_frequency = "omega"   # adds the phase phi (dphi/dt = omega); omit it for an autonomous system
[equations]
x = "v"
v = "-delta*v + x - x^3 + gamma*cos(phi) + a"   # a: the control input, |a| <= F
[domain]
x = [-2, 2]
v = [-2, 2]
)";

// The built-in Duffing written as a file, with the paper's parameters.
const char* const kDuffing = R"([system]
name = "duffing-file"
variables = ["x", "v"]
parameters = { delta = 0.1, alpha = 1, beta = 0.04, gamma = 1, omega = 1.4 }
forcing_frequency = "omega"
[equations]
x = "v"
v = "-delta*v - alpha*x - beta*x^3 + gamma*cos(phi) + a"
[domain]
x = [-10, 10]
v = [-15, 15]
)";

class SystemFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        std::filesystem::temp_directory_path() / ("system_file_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const auto path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  // The InputError of loading text as a file ("(no error)" if it loads).
  std::string Error(const std::string& text, const std::map<std::string, double>& p = {}) {
    const std::string path = Write("bad.toml", text);
    try {
      LoadSystemFile(path, p);
    } catch (const InputError& e) {
      return e.what();
    }
    return "(no error)";
  }
  std::filesystem::path dir_;
};

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

TEST_F(SystemFileTest, TheExampleLoads) {
  const std::string path = Write("double-well.toml", kDoubleWell);
  ASSERT_TRUE(IsSystemFile(path));
  SystemPtr sys = MakeSystem(path);  // through systems.cc
  EXPECT_EQ(sys->Name(), "double-well");
  EXPECT_EQ(sys->Dim(), 2);
  EXPECT_EQ(sys->Variables(), (std::vector<std::string>{"x", "v"}));
  EXPECT_EQ(sys->ForcingFrequency(), 1.2);
  EXPECT_TRUE(sys->Forced());
  EXPECT_EQ(sys->ObsDim(), 3);
  EXPECT_DOUBLE_EQ(sys->SamplingPeriod(), 2 * std::numbers::pi / 1.2);
  ASSERT_EQ(sys->Params().size(), 3u);
  EXPECT_EQ(sys->Params()[0].name, "delta");
  EXPECT_EQ(sys->Params()[2].value, 1.2);
  const Domain d = sys->DefaultDomain();
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d[0].name, "x");
  EXPECT_EQ(d[1].lo, -2.0);
  EXPECT_EQ(d[2].name, "phi");
  EXPECT_TRUE(d[2].periodic);
  EXPECT_DOUBLE_EQ(d[2].hi, 2 * std::numbers::pi);
  // One right-hand side by hand.
  const double x[] = {0.5, -1.0}, u = 0.7, c = std::cos(0.4), s = std::sin(0.4), scale = 2.0;
  double f[2];
  sys->Rhs(1, x, &u, &c, &s, &scale, f);
  EXPECT_DOUBLE_EQ(f[0], 2.0 * -1.0);
  EXPECT_DOUBLE_EQ(f[1], 2.0 * (0.3 + 0.5 - 0.125 + 0.2 * c + 0.7));
  // --param overrides, omega included.
  SystemPtr o = MakeSystem(path, {{"omega", 2.0}, {"gamma", 0.5}});
  EXPECT_EQ(o->ForcingFrequency(), 2.0);
  EXPECT_EQ(o->Params()[1].value, 0.5);
  EXPECT_FALSE(IsSystemFile("duffing"));
  EXPECT_TRUE(IsSystemFile("my.toml"));
  EXPECT_TRUE(IsSystemFile("dir/my"));
  EXPECT_EQ(SystemNames(), (std::vector<std::string>{"duffing"}));
}

TEST_F(SystemFileTest, DuffingFileAgreesWithTheBuiltIn) {
  SystemPtr file = LoadSystemFile(Write("duffing.toml", kDuffing));
  Duffing builtin;
  EXPECT_EQ(file->ForcingFrequency(), builtin.ForcingFrequency());
  const Domain fd = file->DefaultDomain(), bd = builtin.DefaultDomain();
  ASSERT_EQ(fd.size(), bd.size());
  for (size_t k = 0; k < fd.size(); ++k) {
    EXPECT_EQ(fd[k].name, bd[k].name);
    EXPECT_EQ(fd[k].lo, bd[k].lo);
    EXPECT_EQ(fd[k].hi, bd[k].hi);
    EXPECT_EQ(fd[k].periodic, bd[k].periodic);
  }
  const int n = 1000;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> X(-10, 10), V(-15, 15), A(-4, 4),
      P(0, 2 * std::numbers::pi), S(0, 1);
  std::vector<double> x(2 * n), u(n), c(n), s(n), scale(n), fa(2 * n), fb(2 * n);
  for (int i = 0; i < n; ++i) {
    x[2 * i] = X(rng);
    x[2 * i + 1] = V(rng);
    u[i] = A(rng);
    const double phi = P(rng);
    c[i] = std::cos(phi);
    s[i] = std::sin(phi);
    scale[i] = S(rng);
  }
  file->Rhs(n, x.data(), u.data(), c.data(), s.data(), scale.data(), fa.data());
  builtin.Rhs(n, x.data(), u.data(), c.data(), s.data(), scale.data(), fb.data());
  for (int k = 0; k < 2 * n; ++k) {
    // Relative to the size of the terms (the sum may cancel).
    const double size = std::abs(fb[k]) + std::abs(x[k]) +
                        std::abs(x[k - k % 2]) * (1 + 0.04 * x[k - k % 2] * x[k - k % 2]) + 5.0;
    ASSERT_LE(std::abs(fa[k] - fb[k]), 1e-12 * size) << k;
  }

  // A whole episode (Phase 1, then 80 control steps) agrees within 1e-9.
  auto episode = [](SystemPtr sys) {
    const int m = 50;
    auto never = std::make_shared<testing::FunctionClassifier>(
        testing::TwoNamedAttractors(), [](std::span<const double>) { return 0; }, 3);
    EnvBatch envs(sys, never, EpisodeConfig{}, m);
    std::vector<uint64_t> seeds(m);
    for (int i = 0; i < m; ++i) seeds[i] = i;
    envs.Reset(seeds);
    std::vector<double> a(m);
    for (long k = 0; !envs.done(0); ++k) {
      for (int i = 0; i < m; ++i) a[i] = 5.0 * std::sin(0.37 * k + i);
      envs.Step(a);
    }
    auto o = envs.observations();
    return std::vector<double>(o.begin(), o.end());
  };
  const auto a = episode(file), b = episode(std::make_shared<Duffing>());
  ASSERT_EQ(a.size(), b.size());
  double diff = 0.0;
  for (size_t k = 0; k < a.size(); ++k) diff = std::max(diff, std::abs(a[k] - b[k]));
  EXPECT_LE(diff, 1e-9);
}

// The shipped examples are the texts above (comments aside).
TEST_F(SystemFileTest, ShippedExamples) {
  const std::string dir = std::string(ATTRACTOR_SOURCE_DIR) + "/deploy/systems/";
  EXPECT_EQ(LoadSystemFile(dir + "double-well.toml")->Definition(),
            SystemFromDefinition(kDoubleWell)->Definition());
  EXPECT_EQ(LoadSystemFile(dir + "duffing.toml")->Definition(),
            SystemFromDefinition(kDuffing)->Definition());
}

TEST_F(SystemFileTest, DefinitionRoundTrips) {
  SystemPtr sys = LoadSystemFile(Write("dw.toml", kDoubleWell), {{"gamma", 0.25}});
  const std::string def = sys->Definition();
  EXPECT_EQ(def,
            "[system]\n"
            "name = \"double-well\"\n"
            "variables = [\"x\", \"v\"]\n"
            "parameters = { delta = 0.29999999999999999, gamma = 0.25, omega = 1.2 }\n"
            "forcing_frequency = \"omega\"\n"
            "[equations]\n"
            "x = \"v\"\n"
            "v = \"-delta*v + x - x^3 + gamma*cos(phi) + a\"\n"
            "[domain]\n"
            "x = [-2, 2]\n"
            "v = [-2, 2]\n");
  SystemPtr back = SystemFromDefinition(def);
  EXPECT_EQ(back->Definition(), def);
  EXPECT_EQ(back->Params()[1].value, 0.25);
  const double x[] = {0.3, -0.2, 1.7, 0.9}, u[] = {0.5, -1.0}, c[] = {0.6, -0.8}, s[] = {0.8, 0.6},
               scale[] = {1.0, 0.5};
  double fa[4], fb[4];
  sys->Rhs(2, x, u, c, s, scale, fa);
  back->Rhs(2, x, u, c, s, scale, fb);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(fa[k], fb[k]);
  // Loaded back as a file, too; an autonomous definition keeps its period.
  EXPECT_EQ(LoadSystemFile(Write("def.toml", def))->Definition(), def);
  const std::string autonomous =
      "[system]\nname = \"bistable\"\nvariables = [\"x\"]\nsampling_period = 0.5\n"
      "[equations]\nx = \"x - x^3 + a\"\n[domain]\nx = [-2, 2]\n";
  SystemPtr aut = SystemFromDefinition(autonomous);
  EXPECT_EQ(aut->Definition(),
            "[system]\nname = \"bistable\"\nvariables = [\"x\"]\nparameters = {}\n"
            "sampling_period = 0.5\n[equations]\nx = \"x - x^3 + a\"\n[domain]\nx = [-2, 2]\n");
  EXPECT_EQ(SystemFromDefinition(aut->Definition())->Definition(), aut->Definition());
  // A numeric forcing frequency.
  SystemPtr num = SystemFromDefinition(
      Replace(kDoubleWell, "forcing_frequency = \"omega\"", "forcing_frequency = 1.5"));
  EXPECT_EQ(num->ForcingFrequency(), 1.5);
  EXPECT_NE(num->Definition().find("forcing_frequency = 1.5\n"), std::string::npos);
  EXPECT_EQ(SystemFromDefinition(num->Definition())->Definition(), num->Definition());
}

TEST_F(SystemFileTest, AutonomousSystem) {
  SystemPtr sys = SystemFromDefinition(
      "[system]\nname = \"bistable\"\nvariables = [\"x\", \"y\"]\nparameters = { k = 2 }\n"
      "[equations]\nx = \"y\"\ny = \"-k*y + x - x^3 + a\"\n[domain]\nx = [-2, 2]\ny = [-1, 1]\n");
  EXPECT_EQ(sys->ForcingFrequency(), 0.0);
  EXPECT_FALSE(sys->Forced());
  EXPECT_EQ(sys->ObsDim(), sys->Dim());
  EXPECT_EQ(sys->SamplingPeriod(), 1.0);
  EXPECT_EQ(sys->DefaultDomain().size(), 2u);
  EXPECT_EQ(sys->Params()[0].value, 2.0);  // an integer value
  const double x[] = {1.0, 0.5}, u = 0.25;
  double f[2];
  sys->Rhs(1, x, &u, nullptr, nullptr, nullptr, f);
  EXPECT_EQ(f[0], 0.5);
  EXPECT_EQ(f[1], -1.0 + 1.0 - 1.0 + 0.25);
}

TEST_F(SystemFileTest, BadInputIsOneLineNamingThePlace) {
  const std::string dw = kDoubleWell;
  struct Case {
    std::string text;
    std::vector<std::string> words;
    std::map<std::string, double> params = {};
  };
  const std::vector<Case> cases = {
      {Replace(dw, "x = [-2, 2]", "x = [-2, 2"), {"bad.toml':12:"}},  // TOML syntax: line, column
      {Replace(dw, "[system]", "[sytem]"),
       {":2:", "unknown section [sytem]", "did you mean [system]"}},
      {Replace(dw, "forcing_frequency", "forcing_frequncy"),
       {":6:", "unknown key 'forcing_frequncy' in [system]", "did you mean 'forcing_frequency'"}},
      {dw + "\n[learner]\nx = 1\n", {"unknown section [learner]"}},
      {Replace(dw, "+ gamma*cos", "+ gama*cos"),
       {"bad.toml':9:", "equation v, column 22: unknown name 'gama'", "did you mean 'gamma'"}},
      {Replace(dw, "x - x^3", "x - (x^3"), {":9:", "equation v, column", "expected ')'"}},
      {Replace(dw, "x - x^3", "x - x^^3"), {":9:", "equation v, column 18", "operand"}},
      {Replace(dw, "delta = 0.3", "x = 0.3"), {":5:", "parameter 'x' shadows the variable 'x'"}},
      {Replace(dw, "delta = 0.3", "phi = 0.3"), {"parameter 'phi' shadows the forcing phase"}},
      {Replace(dw, "delta = 0.3", "a = 0.3"), {"parameter 'a' shadows the control input"}},
      {Replace(dw, "delta = 0.3", "cos = 0.3"), {"parameter 'cos' shadows the function cos()"}},
      {Replace(dw, "[\"x\", \"v\"]", "[\"x\", \"x\"]"), {":4:", "duplicate variable 'x'"}},
      {Replace(dw, "[\"x\", \"v\"]", "[\"x\", \"phi\"]"), {"variable 'phi' is reserved"}},
      {Replace(dw, "[\"x\", \"v\"]", "[\"x\", \"a\"]"), {"variable 'a' is reserved"}},
      {Replace(dw, "[\"x\", \"v\"]", "[\"x\", \"v w\"]"), {"variable 'v w' is not a name"}},
      {Replace(dw, "[\"x\", \"v\"]", "[]"), {":4:", "variables is empty"}},
      {Replace(dw, "v = [-2, 2]", ""), {":10:", "no domain for variable 'v'"}},
      {Replace(dw, "v = [-2, 2]", "v = [2, -2]"),
       {":12:", "domain v = [2, -2] is empty or inverted"}},
      {Replace(dw, "v = [-2, 2]", "v = [1, 1]"), {"empty or inverted"}},
      {Replace(dw, "v = [-2, 2]", "v = [-2, inf]"), {":12:", "domain v hi must be finite"}},
      {Replace(dw, "v = [-2, 2]", "v = [-2]"), {"domain v must be [lo, hi]"}},
      {Replace(dw, "v = [-2, 2]", "v = [-2, 2]\ny = [0, 1]"),
       {":13:", "domain for unknown variable 'y'"}},
      {Replace(dw, "v = [-2, 2]", "v = [-2, 2]\nphi = [0, 6.28]"),
       {"[domain] phi", "always [0, 2 pi)"}},
      {Replace(dw, "x = \"v\"\n", ""), {":7:", "no equation for variable 'x'"}},
      {Replace(dw, "x = \"v\"\n", "x = \"v\"\ny = \"1\"\n"),
       {":9:", "equation for unknown variable 'y'"}},
      {Replace(dw, "delta = 0.3", "delta = nan"), {":5:", "parameter 'delta' must be finite"}},
      {Replace(dw, "delta = 0.3", "delta = \"big\""), {"parameter 'delta' must be a number"}},
      {dw,
       {"unknown parameter 'beta' of system 'double-well' (known: delta, gamma, omega)"},
       {{"beta", 1.0}}},
      {dw, {"parameter 'delta' of system 'double-well' must be finite"}, {{"delta", NAN}}},
      {dw, {"forcing_frequency omega = -1 must be > 0"}, {{"omega", -1.0}}},
      {Replace(dw, "\"omega\"", "\"omga\""),
       {":6:", "forcing_frequency 'omga' is not a parameter"}},
      {Replace(dw, "\"omega\"", "0"), {":6:", "forcing_frequency = 0 must be > 0"}},
      {Replace(dw, "\"omega\"", "\"omega\"\nsampling_period = 2"),
       {":7:", "sampling_period is for autonomous systems only"}},
      {Replace(Replace(dw, "forcing_frequency = \"omega\"", "sampling_period = -1"), "cos(phi)",
               "1"),
       {":6:", "sampling_period = -1 must be > 0"}},
      {Replace(dw, "forcing_frequency = \"omega\"", ""),
       {":9:", "equation v, column 32: unknown name 'phi'"}},
      {Replace(dw, "x - x^3", "x - x^3 + 1e999"), {":9:", "not finite"}},
      {Replace(dw, "name = \"double-well\"", "name = \"double well\""),
       {":3:", "system name 'double well'"}},
      {Replace(dw, "name = \"double-well\"\n", ""), {"[system] needs a name"}},
      {Replace(dw, "x = \"v\"", "x = 1"), {":8:", "equation x must be a string"}},
      {"[equations]\nx = \"1\"\n", {"no [system] section"}},
      {"[system]\nname = \"n\"\nvariables = [\"x\"]\n[domain]\nx = [0, 1]\n",
       {"no [equations] section"}},
      {"name = \"x\"\n", {":1:", "unknown top-level key 'name'"}},
  };
  for (const Case& c : cases) {
    const std::string what = Error(c.text, c.params);
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    for (const auto& w : c.words)
      EXPECT_NE(what.find(w), std::string::npos) << what << "\n  wanted: " << w;
  }
  // TOML syntax errors give line and column.
  EXPECT_NE(Error("[system\nname = 1\n").find("bad.toml':1:"), std::string::npos);
  // More than 32 variables.
  std::string many = "[system]\nname = \"big\"\nvariables = [";
  for (int j = 0; j < 33; ++j) many += (j ? ", \"x" : "\"x") + std::to_string(j) + "\"";
  many += "]\n[equations]\n[domain]\n";
  EXPECT_NE(Error(many).find("33 variables, at most 32"), std::string::npos) << Error(many);
  // Unreadable files name the path.
  try {
    LoadSystemFile((dir_ / "missing.toml").string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot read system file '"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("missing.toml': "), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadSystemFile(dir_.string()), InputError);
  EXPECT_THROW(MakeSystem("lorenz"), InputError);
}

TEST_F(SystemFileTest, ProtoCarriesTheDefinition) {
  SystemPtr sys = LoadSystemFile(Write("dw.toml", kDoubleWell));
  const pb::SystemSpec spec = ToProto(*sys, sys->DefaultDomain());
  EXPECT_EQ(spec.definition(), sys->Definition());
  EXPECT_EQ(ToProto(Duffing(), Duffing().DefaultDomain()).definition(), "");
  std::string bytes;
  ASSERT_TRUE(spec.SerializeToString(&bytes));
  pb::SystemSpec back;
  ASSERT_TRUE(back.ParseFromString(bytes));
  Domain dom;
  SystemPtr rebuilt = SystemFromProto(back, &dom);
  EXPECT_EQ(rebuilt->Name(), "double-well");
  EXPECT_EQ(rebuilt->Definition(), sys->Definition());
  EXPECT_EQ(dom.size(), 3u);
  EXPECT_NO_THROW(CheckSameSystem(spec, ToProto(*rebuilt, dom)));
  // Another equation is refused, even with the same name and parameters.
  SystemPtr changed = SystemFromDefinition(Replace(kDoubleWell, "x - x^3", "x - 2*x^3"));
  try {
    CheckSameSystem(spec, ToProto(*changed, changed->DefaultDomain()));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("another system definition (equations differ)"),
              std::string::npos)
        << e.what();
  }
  // A built-in spec against a file one of the same name.
  pb::SystemSpec named = spec;
  named.set_definition("");
  EXPECT_THROW(CheckSameSystem(spec, named), InputError);
  // The spec's parameters override the definition's.
  pb::SystemSpec other = spec;
  other.mutable_params(1)->set_value(0.5);
  EXPECT_EQ(SystemFromProto(other)->Params()[1].value, 0.5);
  // A definition that does not match the spec's name.
  pb::SystemSpec renamed = spec;
  renamed.set_name("other");
  EXPECT_THROW(SystemFromProto(renamed), InputError);
}

TEST_F(SystemFileTest, NonFiniteRightHandSideNamesTheEquation) {
  SystemPtr sys = SystemFromDefinition(
      Replace(kDoubleWell, "v = \"-delta*v + x - x^3 + gamma*cos(phi) + a\"", "v = \"log(x)\""));
  const double x[] = {-1.0, 0.5};
  EXPECT_EQ(sys->ExplainNonFinite(x, 0.25, 1.0),
            "system 'double-well': equation v = 'log(x)' is nan at x=-1, v=0.5, phi=1, a=0.25");
  BatchIntegrator integ(sys);
  std::vector<double> states = {1.0, 0.0, -1.0, 0.5};
  const std::vector<double> phase = {0.0, 1.0}, u = {0.0, 0.25};
  try {
    integ.Advance(states, phase, u, 1.0);
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("equation v = 'log(x)' is nan at x=-1"), std::string::npos) << what;
    EXPECT_NE(what.find("a=0.25"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  // The default explanation of a built-in.
  const double big[] = {1.0, 2.0};
  EXPECT_EQ(Duffing().ExplainNonFinite(big, 0.0, 0.5),
            "right-hand side of 'duffing' is not finite at x=1, v=2, phi=0.5, a=0");
}

}  // namespace
}  // namespace attractor
