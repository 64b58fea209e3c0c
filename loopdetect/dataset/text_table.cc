#include "loopdetect/dataset/text_table.h"

#include <charconv>
#include <cmath>
#include <sstream>

#include "loopdetect/core/file_util.h"
#include "loopdetect/errors.h"

namespace loopdetect::internal {
namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && (IsBlank(s.back()) || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string> SplitFields(std::string_view line, char delimiter) {
  std::vector<std::string> fields;
  if (delimiter == ' ') {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && IsBlank(line[i])) ++i;
      std::size_t j = i;
      while (j < line.size() && !IsBlank(line[j])) ++j;
      if (j > i) fields.emplace_back(line.substr(i, j - i));
      i = j;
    }
    return fields;
  }
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = line.find(delimiter, begin);
    fields.emplace_back(Trim(line.substr(begin, end == std::string_view::npos ? std::string_view::npos : end - begin)));
    if (end == std::string_view::npos) break;
    begin = end + 1;
  }
  return fields;
}

}  // namespace

std::vector<TextRow> ReadTextRows(const std::string& path, char delimiter, int skip_lines) {
  const std::string content = ReadFile(path);
  std::vector<TextRow> rows;
  std::size_t begin = 0;
  int line_number = 0;
  while (begin < content.size()) {
    std::size_t end = content.find('\n', begin);
    if (end == std::string::npos) end = content.size();
    ++line_number;
    const std::string_view line = Trim(std::string_view(content).substr(begin, end - begin));
    begin = end + 1;
    if (line_number <= skip_lines || line.empty() || line.front() == '#') continue;
    TextRow row;
    row.line = line_number;
    row.fields = SplitFields(line, delimiter);
    rows.push_back(std::move(row));
  }
  return rows;
}

namespace {

// Parses all of `text` (a leading '+' allowed) with std::from_chars.
template <typename T>
bool ParseWhole(std::string_view text, T* value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

}  // namespace

bool ParseDouble(std::string_view text, double* value) { return ParseWhole(text, value); }

bool ParseInt(std::string_view text, int* value) { return ParseWhole(text, value); }

std::string AtLine(const std::string& path, int line, const std::string& what) {
  return path + ":" + std::to_string(line) + ": " + what;
}

double FieldAsDouble(const std::string& path, const TextRow& row, int column, const char* what, bool allow_nan) {
  if (column < 0 || static_cast<std::size_t>(column) >= row.fields.size()) {
    throw FormatError(AtLine(path, row.line,
                             std::string(what) + " expected in column " + std::to_string(column + 1) + ", but the line has " +
                                 std::to_string(row.fields.size()) + " field(s)"));
  }
  const std::string& field = row.fields[static_cast<std::size_t>(column)];
  double value = 0.0;
  if (!ParseDouble(field, &value)) {
    throw FormatError(AtLine(path, row.line, std::string(what) + " '" + field + "' (column " + std::to_string(column + 1) +
                                                 ") is not a number"));
  }
  if (std::isinf(value) || (std::isnan(value) && !allow_nan)) {
    throw FormatError(AtLine(path, row.line, std::string(what) + " is " + field + " (column " + std::to_string(column + 1) +
                                                 "); a finite number is required"));
  }
  return value;
}

std::string FormatNumber(double value) {
  std::ostringstream out;
  out.precision(10);
  out << value;
  return out.str();
}

}  // namespace loopdetect::internal
