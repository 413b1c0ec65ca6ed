#include "common/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/errors.h"
#include "common/systems.h"

namespace attractor {
namespace {

std::string Message(auto f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Config, ParamAssignments) {
  EXPECT_EQ(ParseParamAssignment("gamma=0.5"), (std::pair<std::string, double>{"gamma", 0.5}));
  EXPECT_EQ(ParseParamAssignment("beta=-4e-2").second, -0.04);
  EXPECT_NE(Message([] { ParseParamAssignment("gamma"); }).find("NAME=VALUE"), std::string::npos);
  EXPECT_NE(Message([] { ParseParamAssignment("delta=abc"); }).find("delta"), std::string::npos);
  EXPECT_NE(Message([] { ParseParamAssignment("delta=1x"); }).find("delta"), std::string::npos);
  EXPECT_NE(Message([] { ParseParamAssignment("delta=inf"); }).find("finite"), std::string::npos);
}

TEST(Config, DomainOverridesAreCheckedByName) {
  auto sys = MakeSystem("duffing");
  SystemConfig c;
  const auto [name, iv] = ParseDomainAssignment("x=-5:2.5");
  EXPECT_EQ(name, "x");
  EXPECT_EQ(iv.lo, -5.0);
  EXPECT_EQ(iv.hi, 2.5);
  c.domain[name] = {iv.lo, iv.hi};
  const Domain d = ResolveDomain(*sys, c);
  EXPECT_EQ(d[0].lo, -5.0);
  EXPECT_EQ(d[1].lo, -15.0);  // untouched
  c.domain["x"] = {3.0, -3.0};
  EXPECT_NE(Message([&] { ResolveDomain(*sys, c); }).find("inverted"), std::string::npos);
  c.domain["x"] = {1.0, 1.0};
  EXPECT_NE(Message([&] { ResolveDomain(*sys, c); }).find("'x'"), std::string::npos);
  c.domain.clear();
  c.domain["y"] = {0.0, 1.0};
  EXPECT_NE(Message([&] { ResolveDomain(*sys, c); }).find("'y'"), std::string::npos);
  EXPECT_NE(Message([] { ParseDomainAssignment("x=1"); }).find("LO:HI"), std::string::npos);
  EXPECT_NE(Message([] { ParseDomainAssignment("x=a:1"); }).find("'a'"), std::string::npos);
}

TEST(Config, FileSectionsAndErrors) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("config_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = (dir / "c.toml").string();
  std::ofstream(path) << "[system]\ngamma = 0.25\nalpha = 2\n[integrator]\nrtol = 1e-9\n"
                         "[domain]\nv = [-3, 3.5]\n[noise]\nanything = true\n";
  const SystemConfig c = LoadConfigFile(path);
  EXPECT_EQ(c.params.at("gamma"), 0.25);
  EXPECT_EQ(c.params.at("alpha"), 2.0);
  EXPECT_EQ(c.integrator.rtol, 1e-9);
  EXPECT_EQ(c.domain.at("v"), (std::pair<double, double>{-3.0, 3.5}));
  std::ofstream(path) << "[domain]\nv = [1]\n";
  EXPECT_NE(Message([&] { LoadConfigFile(path); }).find("[domain] v"), std::string::npos);
  std::ofstream(path) << "[learner]\nanything = true\n";
  EXPECT_NE(Message([&] { LoadConfigFile(path); }).find("unknown section [learner]"),
            std::string::npos);
  std::ofstream(path) << "[integrator]\nrtoll = 1\n";
  EXPECT_NE(Message([&] { LoadConfigFile(path); }).find("rtoll"), std::string::npos);
  EXPECT_NE(Message([&] { LoadConfigFile((dir / "missing.toml").string()); }).find("cannot read"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Config, ASystemFileAsTheConfigNamesItselfAndBuilds) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("config_test_sys_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = (dir / "decay.toml").string();
  std::ofstream(path) << "[system]\nname = \"decay\"\nvariables = [\"x\"]\n"
                         "parameters = { k = 2 }\n[equations]\nx = \"-k*x + a\"\n"
                         "[domain]\nx = [-1, 1]\n";
  const SystemConfig c = LoadConfigFile(path);
  EXPECT_EQ(c.name, path);
  const SystemPtr sys = BuildSystem(c);
  EXPECT_EQ(sys->Name(), "decay");
  EXPECT_FALSE(sys->Forced());
  EXPECT_EQ(sys->ObsDim(), 1);
  EXPECT_EQ(sys->Variables(), (std::vector<std::string>{"x"}));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace attractor
