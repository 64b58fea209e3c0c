// Shared pieces of the libFuzzer targets (test/fuzz/fuzz_*.cc, built with LOOPDETECT_FUZZ=ON and
// run by tools/fuzz.sh).
//
// Contract checked by every target: a parser given any bytes either returns a valid object or
// throws one of the library's typed errors (loopdetect::Error). Anything else - a crash, a
// sanitizer report, another exception type, a hang, an allocation beyond -rss_limit_mb - is a
// finding. Parsers that take a path read the input from a file in /dev/shm (memory), rewritten
// for every run.
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "loopdetect/core/checksum.h"
#include "loopdetect/errors.h"

namespace loopdetect::fuzz {

// A folder of this process's own, created on first use (in memory when /dev/shm exists) and
// removed at exit.
inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    std::string templ = (access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp");
    templ += "/loopdetect_fuzz_XXXXXX";
    if (!mkdtemp(templ.data())) std::abort();
    static std::string removal;
    removal = templ;
    std::atexit([] {
      const std::string command = "rm -rf '" + removal + "'";
      if (std::system(command.c_str()) != 0) {
      }
    });
    return templ;
  }();
  return dir;
}

// Writes `size` bytes to ScratchDir()/name and returns the path.
inline std::string WriteInput(const void* data, std::size_t size, const std::string& name) {
  const std::string path = ScratchDir() + "/" + name;
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) std::abort();
  const char* p = static_cast<const char*>(data);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, p + done, size - done);
    if (n <= 0) std::abort();
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
  return path;
}

// Our sealed formats (database, checkpoint) end with Hash64 of everything before it, which a
// mutated input almost never matches: the targets also parse a copy with the checksum
// recomputed, so that mutations reach the body parser.
inline std::string Reseal(const std::uint8_t* data, std::size_t size) {
  std::string copy(reinterpret_cast<const char*>(data), size);
  if (size < 8) return copy;
  const std::uint64_t checksum = internal::Hash64(copy.data(), size - 8);
  std::memcpy(copy.data() + size - 8, &checksum, 8);
  return copy;
}

// Runs `parse`; typed library errors are the expected outcome for bad input, anything else
// aborts (libFuzzer reports it with the input).
template <typename F>
void ExpectOnlyTypedErrors(F&& parse) {
  try {
    parse();
  } catch (const loopdetect::Error&) {
  }
}

}  // namespace loopdetect::fuzz
