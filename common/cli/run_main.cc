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
std::atomic<int> g_interrupts{0};  // SIGINTs (Ctrl-C) since the stop began

// Async-signal-safe: write(2) of a constant line.
void SayOnSignal(const char* line) {
  ssize_t ignored = ::write(STDERR_FILENO, line, std::strlen(line));
  (void)ignored;
}

extern "C" void OnStopSignal(int sig) {
  const bool first = !g_stop.exchange(true);
  if (first) ::alarm(kShutdownSeconds);  // a shutdown that hangs still ends
  // Only Ctrl-Cs count toward exiting at once: SIGTERM is how a supervisor
  // (deploy/train, systemd) asks for the same orderly stop, so it never cuts
  // the saving short, even after the terminal's Ctrl-C reached the process.
  const int n = sig == SIGINT ? g_interrupts.fetch_add(1) + 1 : 0;
  if (n >= 3) std::_Exit(kExitInterrupted);
  if (!first) SayOnSignal("stopping: still saving the run; a third Ctrl-C exits at once without saving\n");
}

extern "C" void OnShutdownTimeout(int) {
  SayOnSignal("stopping: saving took over the shutdown limit; exiting without finishing\n");
  std::_Exit(kExitInterrupted);
}

}  // namespace

const std::atomic<bool>& StopFlag() { return g_stop; }

void ClearStopFlag() {
  ::alarm(0);
  g_interrupts = 0;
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
