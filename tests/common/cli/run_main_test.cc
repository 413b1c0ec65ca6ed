#include "common/cli/run_main.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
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
  ClearStopFlag();  // and its shutdown alarm
}

// A stop signal sets the flag; further ones only say the run is still being
// saved (a terminal's two Ctrl-Cs and then deploy/train's SIGTERM must not cut
// the writes short); a third SIGINT exits 130 at once, SIGTERMs never do; so
// does the shutdown alarm.
TEST(RunMainDeathTest, SecondSignalKeepsSavingThirdExits) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        InstallStopHandlers();
        std::raise(SIGINT);
        if (!StopFlag().load()) std::_Exit(3);
        std::raise(SIGINT);   // still here: saving goes on
        std::raise(SIGTERM);  // the third signal, but not a Ctrl-C: saving goes on
        std::raise(SIGTERM);
        std::fprintf(stderr, "saved\n");
        std::raise(SIGINT);
        std::_Exit(4);  // not reached
      },
      ::testing::ExitedWithCode(kExitInterrupted),
      "still saving the run; a third Ctrl-C exits at once(.|\n)*saved");
  EXPECT_EXIT(
      {
        InstallStopHandlers();
        std::raise(SIGTERM);  // a supervisor's stop
        for (int i = 0; i < 5; ++i) std::raise(SIGTERM);
        std::fprintf(stderr, "saved\n");
        std::_Exit(5);
      },
      ::testing::ExitedWithCode(5), "saved");
  EXPECT_EXIT(
      {
        InstallStopHandlers();
        std::raise(SIGINT);
        std::raise(SIGALRM);  // what kShutdownSeconds later brings
        std::_Exit(4);
      },
      ::testing::ExitedWithCode(kExitInterrupted), "saving took over the shutdown limit");
}

TEST(RunMain, ClearStopFlagStartsAfresh) {
  InstallStopHandlers();
  std::raise(SIGINT);
  EXPECT_TRUE(StopFlag().load());
  ClearStopFlag();
  EXPECT_FALSE(StopFlag().load());
  EXPECT_EQ(::alarm(0), 0u);  // no shutdown alarm left armed
  std::raise(SIGINT);         // a first signal again: the process lives on
  EXPECT_TRUE(StopFlag().load());
  ClearStopFlag();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  std::signal(SIGALRM, SIG_DFL);
}

}  // namespace
}  // namespace attractor::cli
