// loopdetect bench soak: a long synthetic drive through LoopDetector::Process, watching memory
// and query time grow with the database.
#pragma once

#include <CLI/CLI.hpp>

#include "tools/commands.h"

namespace loopdetect::cli {

// Registers `bench soak` under the `bench` sub-command.
void AddSoakBench(CLI::App* bench, Action* action);

}  // namespace loopdetect::cli
