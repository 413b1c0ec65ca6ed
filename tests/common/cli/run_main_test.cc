#include "common/cli/run_main.h"

#include <gtest/gtest.h>

#include <csignal>
#include <stdexcept>

#include "common/errors.h"

namespace attractor::cli {
namespace {

TEST(RunMain, BodyStatusPassesThrough) {
  EXPECT_EQ(RunMain("prog", [] { return kExitOk; }), 0);
  EXPECT_EQ(RunMain("prog", [] { return kExitInterrupted; }), 130);
}

TEST(RunMain, BadInputIsOneLineAndExitTwo) {
  ::testing::internal::CaptureStderr();
  const int status = RunMain("prog", []() -> int { throw InputError("bad\nvalue"); });
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(status, kExitBadInput);
  EXPECT_EQ(err, "prog: bad value\n");
}

TEST(RunMain, OtherFailuresExitOne) {
  ::testing::internal::CaptureStderr();
  const int status = RunMain("prog", []() -> int { throw std::runtime_error("disk full"); });
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(status, kExitFailure);
  EXPECT_EQ(err, "prog: error: disk full\n");
}

// The first SIGINT sets the stop flag (the run ends cleanly); the process
// goes on.
TEST(RunMain, FirstSignalSetsTheStopFlag) {
  EXPECT_FALSE(StopFlag().load());
  InstallStopHandlers();
  std::raise(SIGINT);
  EXPECT_TRUE(StopFlag().load());
}

// A second one exits at once with 130.
TEST(RunMainDeathTest, SecondSignalExits130) {
  EXPECT_EXIT(
      {
        InstallStopHandlers();
        std::raise(SIGTERM);
        std::raise(SIGTERM);
      },
      ::testing::ExitedWithCode(130), "");
}

}  // namespace
}  // namespace attractor::cli
