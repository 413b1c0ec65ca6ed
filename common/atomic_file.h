// Whole-file reads, atomic whole-file writes and a small content hash, for
// the project's protobuf files (models, checkpoints). Stateless; every
// function is safe to call from any thread (on different paths).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace attractor {

// Writes data to path atomically: a temporary file in the same directory is
// written, fsync'ed and renamed over path (then the directory is fsync'ed), so
// path holds either its old content or all of data. Throws InputError
// "cannot write 'PATH': reason"; no temporary file is left behind.
void WriteFileAtomically(const std::string& path, std::string_view data);

// Throws InputError "cannot write to directory 'DIR': reason" unless a file
// can be created in path's directory (checked by creating and removing one).
void CheckWritableDirectory(const std::string& path);

// The whole file. Throws InputError "cannot read [KIND ]'PATH': reason"
// (kind: e.g. "config file"; a directory's reason is "is a directory").
std::string ReadWholeFile(const std::string& path, const std::string& kind = "");

// FNV-1a, 64 bits (offset basis 14695981039346656037, prime 1099511628211).
uint64_t Fnv1a64(std::string_view data);
// The same as 8 bytes, big-endian.
std::string Fnv1a64Bytes(std::string_view data);

}  // namespace attractor
