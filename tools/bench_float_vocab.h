// loopdetect bench float-vocab: training a flat float vocabulary (DescriptorVocabulary, levels 1)
// with Lloyd's iterations beside mini-batch k-means, on the same synthetic rows, same run.
#pragma once

#include <CLI/CLI.hpp>

#include "tools/commands.h"

namespace loopdetect::cli {

// Registers `bench float-vocab` under the `bench` sub-command.
void AddFloatVocabBench(CLI::App* bench, Action* action);

}  // namespace loopdetect::cli
