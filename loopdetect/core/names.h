// Option names as users type them, and option values as text (internal).
#pragma once

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace loopdetect::internal {

// `name` lowercased with '-' read as '_' ("Vocabulary-Tree" -> "vocabulary_tree").
inline std::string CanonicalName(const std::string& name) {
  std::string n = name;
  for (char& c : n) c = c == '-' ? '_' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return n;
}

// The shortest decimal that reads back as `value` (0.3 stays "0.3"), so that two different
// options never share a description and the text is exact.
inline std::string ExactDecimal(double value) {
  char buffer[32];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  return buffer;
}

}  // namespace loopdetect::internal
