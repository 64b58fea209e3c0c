// Whole-file reads and atomic writes (temp file in the same folder + rename, so an interrupted
// write leaves the previous file intact).
#pragma once

#include <functional>
#include <iosfwd>
#include <string>

namespace loopdetect::internal {

// Reads the whole file; IoError naming the path when it cannot be opened or read.
std::string ReadFile(const std::string& path);

// Writes through `write` into `path`.tmp.<pid> then renames over `path`. IoError naming the path
// on any failure (open, short write, flush, fsync, rename); the temporary is removed on failure.
void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write);

// Same, for a ready buffer.
void WriteFileAtomically(const std::string& path, const std::string& content);

}  // namespace loopdetect::internal
