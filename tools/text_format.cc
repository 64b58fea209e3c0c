#include "tools/text_format.h"

#include <cstdio>

namespace loopdetect::cli {

std::string FormatNumber(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

}  // namespace loopdetect::cli
