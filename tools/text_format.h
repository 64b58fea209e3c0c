// Numbers as text for the files and summaries the commands write.
#pragma once

#include <string>

namespace loopdetect::cli {

// `value` through one printf conversion (`format` such as "%.4f", "%g" or "%.1f%%"), at most 63
// characters (a longer result is cut there).
std::string FormatNumber(const char* format, double value);

}  // namespace loopdetect::cli
