// Folder checks and image listings shared by the dataset readers.
#pragma once

#include <string>
#include <vector>

namespace loopdetect::internal {

// Natural order: runs of digits compare by value ("img2" < "img10"), the rest byte by byte;
// a strict weak order (ties broken by plain comparison).
bool NaturalLess(const std::string& a, const std::string& b);

// IoError "<path>: no such folder (<what>)" unless `path` is an existing directory.
void RequireFolder(const std::string& path, const std::string& what);
// IoError "<path>: no such file (<what>)" unless `path` is an existing regular file.
void RequireFile(const std::string& path, const std::string& what);

bool IsFolder(const std::string& path);
bool IsRegularFile(const std::string& path);

// `name` if absolute, else `folder`/`name`.
std::string ResolveIn(const std::string& folder, const std::string& name);

// Names (not paths) of the regular files in `folder` whose extension is one of `extensions`
// (case-insensitive, with the dot), unsorted. IoError when the folder cannot be listed.
std::vector<std::string> ListFilesWithExtensions(const std::string& folder, const std::vector<std::string>& extensions);

// Lower-case copy (ASCII).
std::string ToLower(std::string s);

}  // namespace loopdetect::internal
