// somato/core/io/files.h -- reading input files and writing result files safely.
//
// Reading: every reader opens its file through readInputFile(), so that a missing file, a
// directory, a file without read permission or a file larger than the machine can hold gets
// one clear message naming the file and the reason (an InputError), never a stream library's
// text or a crash.
//
// Writing: writeFileAtomically() writes the bytes to a temporary file beside the target
// ("<name>.partial-<pid>") and renames it over the target only when everything is written
// and flushed. A crash or a kill never leaves a half-written file under the target's name: a
// reader sees the previous complete file, or the new complete one.
#pragma once

#include <cstdint>
#include <string>

namespace somato {

/// The largest input file readers accept by default (bytes): half the machine's physical
/// memory (at least 64 MiB), so that a file larger than memory is refused before it is read.
std::uint64_t defaultMaxInputBytes();

/// Checks that `path` names a readable regular file of at most `max_bytes` bytes and returns
/// its size (bytes). Throws InputError{path, 0, "file", "", message} with the reason:
/// "does not exist", "is a directory, not a <what>", the system's reason it cannot be opened
/// (strerror), or "is 3.2 GB, larger than the 1.9 GB this machine can read (half its
/// memory)". `what` names the expected content in messages ("C3D file", "model file").
std::uint64_t checkInputFile(const std::string& path, const std::string& what,
                             std::uint64_t max_bytes = defaultMaxInputBytes());

/// The whole file as bytes, after checkInputFile (same errors; a read error names the file).
std::string readInputFile(const std::string& path, const std::string& what,
                          std::uint64_t max_bytes = defaultMaxInputBytes());

/// Writes `bytes` to `path` atomically (see the header comment). Throws std::runtime_error
/// naming the file and the system's reason if the folder cannot be written or the disk is
/// full; the target is then untouched and no temporary file is left behind.
void writeFileAtomically(const std::string& path, const std::string& bytes);

}  // namespace somato
