// loopdetect bench: placeholder until the benchmark suite lands.
#include "tools/commands.h"

namespace loopdetect::cli {
void AddBenchCommand(CLI::App&, Action*) {}
}  // namespace loopdetect::cli
