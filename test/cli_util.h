// Running the built loopdetect tool from the tests: exit code and output, in the foreground or
// as a child process that a test can kill.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern char** environ;

namespace loopdetect::test {

struct Outcome {
  int exit_code = -1;  // -1 when the tool did not exit normally (signal)
  std::string output;  // stdout and stderr
};

// Runs `LOOPDETECT_CLI_PATH arguments` through the shell (progress bars off).
using CliOutcome = Outcome;

inline Outcome RunCli(const std::string& arguments, const std::string& prefix = "") {
  const std::string command =
      prefix + " LOOPDETECT_NO_PROGRESS=1 " + std::string(LOOPDETECT_CLI_PATH) + " " + arguments + " 2>&1";
  Outcome o;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return o;
  char buffer[4096];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) o.output.append(buffer, n);
  const int status = ::pclose(pipe);
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return o;
}

// Starts the tool with `arguments` (no shell) writing its output to `log`; returns the pid.
inline pid_t SpawnCli(const std::vector<std::string>& arguments, const std::string& log) {
  std::vector<std::string> argv_strings = {LOOPDETECT_CLI_PATH};
  argv_strings.insert(argv_strings.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv;
  for (std::string& a : argv_strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_strings = {"LOOPDETECT_NO_PROGRESS=1"};
  for (char** e = environ; *e; ++e) env_strings.emplace_back(*e);
  std::vector<char*> envp;
  for (std::string& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), envp.data()) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  return pid;
}

inline std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline std::size_t CountLines(const std::string& text) {
  std::size_t n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

}  // namespace loopdetect::test
