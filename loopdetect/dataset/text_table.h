// Line-oriented reading of small text data files (times, poses, GPS, pair lists) with errors
// that name the file and the 1-based line.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace loopdetect::internal {

// One data line of a text file, split into trimmed fields.
struct TextRow {
  int line = 0;                     // 1-based line number in the file
  std::vector<std::string> fields;  // never empty
};

// Reads `path` and splits it into rows: '\n' ends a line and a trailing '\r' is dropped (files
// written on Windows), blank lines and lines whose first non-blank character is '#' are
// skipped, the first `skip_lines` physical lines are dropped. Fields are separated by
// `delimiter`, or by runs of spaces and tabs when `delimiter` is ' '; fields are trimmed of
// surrounding spaces and tabs. IoError when the file cannot be read.
std::vector<TextRow> ReadTextRows(const std::string& path, char delimiter = ' ', int skip_lines = 0);

// Parses a whole field as a double ("nan", "inf" and a leading '+' accepted); false when the
// field is not exactly one number or is out of the double range.
bool ParseDouble(std::string_view text, double* value);

// Parses a whole field as a decimal integer that fits an int; false otherwise.
bool ParseInt(std::string_view text, int* value);

// "<path>:<line>: <what>"
std::string AtLine(const std::string& path, int line, const std::string& what);

// Field `column` of `row` as a number; FormatError "<path>:<line>: <what> ... is not a number"
// when it is missing or malformed, or when it is NaN / infinite and `allow_nan` is false
// (infinities are never allowed).
double FieldAsDouble(const std::string& path, const TextRow& row, int column, const char* what, bool allow_nan = false);

// Formats a double compactly for messages ("0.1", "1e+20").
std::string FormatNumber(double value);

}  // namespace loopdetect::internal
