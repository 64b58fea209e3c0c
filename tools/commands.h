// Sub-commands of the loopdetect tool. Each Add* function registers its options on the root app
// and, when its sub-command is chosen, stores the function to run in *action.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace loopdetect::cli {

using Action = std::function<int()>;  // returns the process exit code

void AddVocabCommands(CLI::App& app, Action* action);
void AddBenchCommand(CLI::App& app, Action* action);
void AddRunCommand(CLI::App& app, Action* action);
void AddSweepCommand(CLI::App& app, Action* action);
void AddGtCommand(CLI::App& app, Action* action);
void AddRetrievalCommand(CLI::App& app, Action* action);
void AddBenchmarkCommand(CLI::App& app, Action* action);
void AddOdometryCommand(CLI::App& app, Action* action);
void AddPosegraphCommand(CLI::App& app, Action* action);

// Exit codes shared by every command.
constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;  // bad file, I/O error, failed run
constexpr int kExitUsage = 2;    // bad arguments

}  // namespace loopdetect::cli
