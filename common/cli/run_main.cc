#include "common/cli/run_main.h"

#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>

#include "common/cli/system_flags.h"
#include "common/errors.h"

namespace attractor::cli {
namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signals{0};

// Async-signal-safe: write(2) of a constant line.
void SayOnSignal(const char* line) {
  ssize_t ignored = ::write(STDERR_FILENO, line, std::strlen(line));
  (void)ignored;
}

extern "C" void OnStopSignal(int) {
  const int n = g_signals.fetch_add(1) + 1;
  g_stop.store(true);
  if (n == 1) {
    ::alarm(kShutdownSeconds);  // a shutdown that hangs still ends
  } else if (n == 2) {
    SayOnSignal("stopping: still saving the run; a third signal exits at once without saving\n");
  } else {
    std::_Exit(kExitInterrupted);
  }
}

extern "C" void OnShutdownTimeout(int) {
  SayOnSignal("stopping: saving took over the shutdown limit; exiting without finishing\n");
  std::_Exit(kExitInterrupted);
}

}  // namespace

const std::atomic<bool>& StopFlag() { return g_stop; }

void ClearStopFlag() {
  ::alarm(0);
  g_signals = 0;
  g_stop = false;
}

void InstallStopHandlers() {
  std::signal(SIGALRM, OnShutdownTimeout);
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
}

int RunMain(const char* program, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    return Fail(program, e.what());
  } catch (const std::exception& e) {
    std::cerr << program << ": error: " << OneLine(e.what()) << std::endl;
    return kExitFailure;
  }
}

}  // namespace attractor::cli
