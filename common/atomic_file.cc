#include "common/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/errors.h"

namespace attractor {
namespace {

std::string DirectoryOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

// A unique temporary file next to path, opened for writing; fd or -1.
int OpenTemp(const std::string& path, std::string& temp) {
  temp = path + ".tmp.XXXXXX";
  return mkstemp(temp.data());
}

}  // namespace

void WriteFileAtomically(const std::string& path, std::string_view data) {
  std::string temp;
  const int fd = OpenTemp(path, temp);
  auto fail = [&](int err) {
    if (fd >= 0) {
      close(fd);
      unlink(temp.c_str());
    }
    throw InputError("cannot write '" + path + "': " + std::strerror(err));
  };
  if (fd < 0) fail(errno);
  if (fchmod(fd, 0644) != 0) fail(errno);  // mkstemp creates 0600
  for (size_t written = 0; written < data.size();) {
    const ssize_t n = write(fd, data.data() + written, data.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(errno);
    }
    written += static_cast<size_t>(n);
  }
  if (fsync(fd) != 0) fail(errno);
  if (close(fd) != 0) {
    const int err = errno;
    unlink(temp.c_str());
    throw InputError("cannot write '" + path + "': " + std::strerror(err));
  }
  if (rename(temp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    unlink(temp.c_str());
    throw InputError("cannot write '" + path + "': " + std::strerror(err));
  }
  const int dir = open(DirectoryOf(path).c_str(), O_RDONLY | O_DIRECTORY);
  if (dir >= 0) {
    fsync(dir);
    close(dir);
  }
}

void CheckWritableDirectory(const std::string& path) {
  std::string temp;
  const int fd = OpenTemp(path, temp);
  if (fd < 0)
    throw InputError("cannot write to directory '" + DirectoryOf(path) +
                     "': " + std::strerror(errno));
  close(fd);
  unlink(temp.c_str());
}

std::string ReadWholeFile(const std::string& path, const std::string& kind) {
  const std::string what = "cannot read " + (kind.empty() ? "" : kind + " ") + "'" + path + "': ";
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(what + "is a directory");
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(what + (errno ? std::strerror(errno) : "cannot open"));
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw InputError(what + "read error");
  return s.str();
}

uint64_t Fnv1a64(std::string_view data) {
  uint64_t h = 14695981039346656037ULL;
  for (const char c : data) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ULL;
  }
  return h;
}

std::string Fnv1a64Bytes(std::string_view data) {
  const uint64_t h = Fnv1a64(data);
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>(h >> (56 - 8 * i));
  return out;
}

}  // namespace attractor
