#include "common/cli/run_main.h"

#include <csignal>
#include <cstdlib>
#include <exception>
#include <iostream>

#include "common/cli/system_flags.h"
#include "common/errors.h"

namespace attractor::cli {
namespace {

std::atomic<bool> g_stop{false};

extern "C" void OnStopSignal(int) {
  if (g_stop.exchange(true)) std::_Exit(kExitInterrupted);
}

}  // namespace

const std::atomic<bool>& StopFlag() { return g_stop; }

void ClearStopFlag() { g_stop = false; }

void InstallStopHandlers() {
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
