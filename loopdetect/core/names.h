// Option names as users type them (internal).
#pragma once

#include <cctype>
#include <string>

namespace loopdetect::internal {

// `name` lowercased with '-' read as '_' ("Vocabulary-Tree" -> "vocabulary_tree").
inline std::string CanonicalName(const std::string& name) {
  std::string n = name;
  for (char& c : n) c = c == '-' ? '_' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return n;
}

}  // namespace loopdetect::internal
