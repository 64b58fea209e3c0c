#include "loopdetect/dataset/file_listing.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <system_error>

#include "loopdetect/errors.h"

namespace loopdetect::internal {
namespace fs = std::filesystem;

namespace {
bool IsDigit(char c) { return c >= '0' && c <= '9'; }
}  // namespace

bool NaturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (IsDigit(a[i]) && IsDigit(b[j])) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && IsDigit(a[ie])) ++ie;
      while (je < b.size() && IsDigit(b[je])) ++je;
      std::size_t is = i, js = j;  // skip leading zeros for the value comparison
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      const std::size_t ilen = ie - is, jlen = je - js;
      if (ilen != jlen) return ilen < jlen;
      const int c = a.compare(is, ilen, b, js, jlen);
      if (c != 0) return c < 0;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  if ((a.size() - i) != (b.size() - j)) return (a.size() - i) < (b.size() - j);
  return a < b;
}

bool IsFolder(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

bool IsRegularFile(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

void RequireFolder(const std::string& path, const std::string& what) {
  if (path.empty()) throw IoError("empty folder path (" + what + ")");
  if (!IsFolder(path)) {
    std::error_code ec;
    throw IoError(path + (fs::exists(path, ec) ? ": not a folder (" : ": no such folder (") + what + ")");
  }
}

void RequireFile(const std::string& path, const std::string& what) {
  if (path.empty()) throw IoError("empty file path (" + what + ")");
  if (!IsRegularFile(path)) {
    std::error_code ec;
    throw IoError(path + (fs::exists(path, ec) ? ": not a regular file (" : ": no such file (") + what + ")");
  }
}

std::string ResolveIn(const std::string& folder, const std::string& name) {
  if (name.empty() || fs::path(name).is_absolute()) return name;
  return (fs::path(folder) / name).string();
}

std::string ToLower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::vector<std::string> ListFilesWithExtensions(const std::string& folder, const std::vector<std::string>& extensions) {
  std::vector<std::string> wanted;
  for (const std::string& e : extensions) wanted.push_back(ToLower(e));
  std::vector<std::string> names;
  std::error_code ec;
  fs::directory_iterator it(folder, ec), end;
  if (ec) throw IoError(folder + ": cannot list folder: " + ec.message());
  for (; it != end; it.increment(ec)) {
    if (ec) throw IoError(folder + ": cannot list folder: " + ec.message());
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec)) continue;
    const std::string name = it->path().filename().string();
    const std::string extension = ToLower(it->path().extension().string());
    if (std::find(wanted.begin(), wanted.end(), extension) != wanted.end()) names.push_back(name);
  }
  if (ec) throw IoError(folder + ": cannot list folder: " + ec.message());
  return names;
}

}  // namespace loopdetect::internal
