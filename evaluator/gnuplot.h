// Figures through gnuplot (Debian gnuplot-nox, pngcairo terminal), run as a
// subprocess on a script and data files in a temporary directory; the PNG is
// rendered to a temporary name and renamed into place, so a failed plot never
// leaves a half-written figure under the final name.
// Thread safety: none needed; every call uses its own temporary directory.
#pragma once

#include <filesystem>
#include <string>

namespace attractor {

// A temporary directory, removed with everything in it on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A gnuplot single-quoted string literal.
std::string GnuplotQuoted(const std::string& s);

// Full path of the gnuplot program (looked up on PATH unless it holds a '/').
// Throws InputError naming the Debian package when it is missing.
std::string FindGnuplot(const std::string& program = "gnuplot");

// Runs gnuplot on script (saved in tmp), whose `set output` must be png_tmp
// (a temporary name beside out_path, so that the rename stays on one file
// system), then renames png_tmp to out_path. Throws std::runtime_error with gnuplot's
// last error line when it fails.
void RunGnuplot(const std::string& gnuplot, const std::string& script, const TempDir& tmp,
                const std::string& png_tmp, const std::string& out_path);

}  // namespace attractor
