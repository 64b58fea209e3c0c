// Typed errors thrown by the library. The library never prints or exits; callers (the CLI, a
// SLAM system) catch these and decide. Every message names the file or argument at fault.
#pragma once

#include <stdexcept>
#include <string>

namespace loopdetect {

// Base of every error the library throws.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A caller passed a value outside the documented domain (empty image, bad option, ...).
class InvalidArgumentError : public Error {
 public:
  using Error::Error;
};

// A file could not be opened, read or written (missing, permissions, disk full).
class IoError : public Error {
 public:
  using Error::Error;
};

// A file was read but its content is not what its format requires (bad magic, wrong version,
// truncated, checksum mismatch, malformed numbers, inconsistent tree).
class FormatError : public Error {
 public:
  using Error::Error;
};

}  // namespace loopdetect
