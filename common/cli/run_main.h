// The one signal path and exit-code convention of every executable.
//
//   0    done
//   1    failure (an exception that is not bad input)
//   2    bad input: flags, config, files (one line "program: message")
//   130  interrupted (SIGINT or SIGTERM)
//
// InstallStopHandlers() makes SIGINT and SIGTERM set StopFlag(): long work
// checks it and ends cleanly, saving what it has. Further signals (a
// terminal's Ctrl-C reaches every process of the group, then deploy/train
// stops its children with SIGTERM) do not cut the saving short: they only say
// so. A third SIGINT (Ctrl-C) exits 130 at once (SIGTERMs never do), and so
// does a shutdown still running kShutdownSeconds after the first signal
// (SIGALRM). Files are written atomically, so none is left torn either way.
#pragma once

#include <atomic>
#include <functional>

namespace attractor::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitInterrupted = 130;
// The longest a stop may take to save before the process exits anyway: well
// beyond the writes of a run (a checkpoint, the policies, the reports).
inline constexpr unsigned kShutdownSeconds = 60;

// Set once a stop signal arrived (process-wide).
const std::atomic<bool>& StopFlag();
// Clears it, the signal count and the shutdown alarm: a process that runs
// several commands in turn (the Python module) starts each one unstopped.
void ClearStopFlag();
// Installs the handlers of SIGINT, SIGTERM (and SIGALRM); call where stopping cleanly
// begins to make sense (before it, a signal ends the process as usual).
void InstallStopHandlers();

// Runs body and returns its exit status; an InputError becomes one line
// "program: message" and 2, any other std::exception "program: error:
// message" and 1.
int RunMain(const char* program, const std::function<int()>& body);

}  // namespace attractor::cli
