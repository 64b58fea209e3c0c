// Small helpers for the JSON files the commands write by hand.
#pragma once

#include <cstdio>
#include <string>

namespace loopdetect::cli {

// `text` as a JSON string literal, quotes included (", \ and control characters escaped).
inline std::string JsonQuote(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += buffer;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// A finite number with `digits` decimals ("%.*f"); JSON has no NaN or infinity, so those are null.
inline std::string JsonNumber(double value, int digits = 6) {
  if (value != value || value - value != 0.0) return "null";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, value);
  return buffer;
}

}  // namespace loopdetect::cli
