#include "evaluator/gnuplot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "common/errors.h"

namespace attractor {
TempDir::TempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "attractor-plot-XXXXXX").string();
  if (!mkdtemp(pattern.data())) throw std::runtime_error("cannot create a temporary directory");
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string GnuplotQuoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::string FindGnuplot(const std::string& program) {
  std::string found;
  if (program.find('/') != std::string::npos) {
    if (access(program.c_str(), X_OK) == 0) found = program;
  } else {
    const char* path = std::getenv("PATH");
    std::stringstream dirs(path ? path : "");
    for (std::string dir; found.empty() && std::getline(dirs, dir, ':');) {
      const std::string candidate = (dir.empty() ? "." : dir) + "/" + program;
      if (access(candidate.c_str(), X_OK) == 0 && !std::filesystem::is_directory(candidate))
        found = candidate;
    }
  }
  if (found.empty())
    throw InputError("gnuplot not found ('" + program +
                     "' on PATH); install it (Debian: apt-get install gnuplot-nox)");
  return found;
}

namespace {

// Runs argv[0] with stdout and stderr into log, in a process group of its
// own: a terminal's Ctrl-C (SIGINT to the foreground group) stops this
// process cleanly, which still draws its report, and must not kill the
// plotter under it. The exit status, or 128 + the signal that ended it.
int RunInOwnGroup(const std::vector<std::string>& args, const std::string& log) {
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&files, STDOUT_FILENO, STDERR_FILENO);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t defaults;
  sigemptyset(&defaults);
  sigaddset(&defaults, SIGINT);
  sigaddset(&defaults, SIGTERM);
  sigaddset(&defaults, SIGALRM);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGDEF);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int err = posix_spawn(&pid, args[0].c_str(), &files, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  posix_spawnattr_destroy(&attr);
  if (err != 0) throw std::runtime_error("cannot start '" + args[0] + "': " + std::strerror(err));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw std::runtime_error("waiting for '" + args[0] + "' failed");
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

void RunGnuplot(const std::string& gnuplot, const std::string& script, const TempDir& tmp,
                const std::string& png_tmp, const std::string& out_path) {
  const std::string script_path = tmp / "plot.gp";
  WriteFileAtomically(script_path, script);
  const std::string log = tmp / "gnuplot.log";
  const int rc = RunInOwnGroup({gnuplot, script_path}, log);
  std::error_code ec;
  if (rc != 0 || !std::filesystem::exists(png_tmp)) {
    std::filesystem::remove(png_tmp, ec);
    std::string last;
    std::ifstream in(log);
    for (std::string l; std::getline(in, l);)
      if (l.find_first_not_of(" \t^") != std::string::npos) last = l;
    throw std::runtime_error("gnuplot failed (status " + std::to_string(rc) + "): " + last);
  }
  std::filesystem::rename(png_tmp, out_path);
}

}  // namespace attractor
