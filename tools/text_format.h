// Numbers as text for the files and summaries the commands write.
#pragma once

#include <string>

namespace loopdetect::cli {

// `value` through one printf conversion (`format` such as "%.4f", "%g" or "%.1f%%"), at most 63
// characters (a longer result is cut there).
std::string FormatNumber(const char* format, double value);

// A CSV field: quoted when it holds a comma, quote or line break (quotes doubled).
std::string CsvField(const std::string& text);

}  // namespace loopdetect::cli
