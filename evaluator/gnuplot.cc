#include "evaluator/gnuplot.h"

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/atomic_file.h"
#include "common/errors.h"

namespace attractor {
namespace {

// A shell single-quoted word.
std::string ShellWord(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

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

void RunGnuplot(const std::string& gnuplot, const std::string& script, const TempDir& tmp,
                const std::string& png_tmp, const std::string& out_path) {
  const std::string script_path = tmp / "plot.gp";
  WriteFileAtomically(script_path, script);
  const std::string log = tmp / "gnuplot.log";
  const int rc = std::system(
      (ShellWord(gnuplot) + " " + ShellWord(script_path) + " >" + ShellWord(log) + " 2>&1").c_str());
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
