// Runs the built loopdetect tool as a user would, for the CLI tests.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace loopdetect::test {

struct CliOutcome {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

// Runs `loopdetect <arguments>` (progress bars off) and collects its output and exit code.
inline CliOutcome RunCli(const std::string& arguments) {
  const std::string command = std::string("LOOPDETECT_NO_PROGRESS=1 ") + LOOPDETECT_CLI_PATH + " " + arguments + " 2>&1";
  CliOutcome o;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return o;
  char buffer[4096];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) o.output.append(buffer, n);
  const int status = ::pclose(pipe);
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return o;
}

}  // namespace loopdetect::test
