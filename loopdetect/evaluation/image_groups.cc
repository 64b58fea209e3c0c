#include "loopdetect/image_groups.h"

#include <map>

#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"

namespace loopdetect {

std::vector<ImageGroup> ReadImageGroups(const std::string& path) {
  std::vector<ImageGroup> groups;
  std::map<std::string, int> line_of;
  bool first = true;
  for (const internal::TextRow& row : internal::ReadTextRows(path, '\t')) {
    if (row.fields.size() != 2) {
      throw FormatError(internal::AtLine(path, row.line, "expected 'image<TAB>group', found " +
                                                             std::to_string(row.fields.size()) + " field(s)"));
    }
    ImageGroup g;
    g.image = row.fields[0];
    g.line = row.line;
    const bool is_number = internal::ParseInt(row.fields[1], &g.group);
    if (first && !is_number) {  // header
      first = false;
      continue;
    }
    first = false;
    if (g.image.empty()) throw FormatError(internal::AtLine(path, row.line, "empty image name"));
    if (!is_number) {
      throw FormatError(internal::AtLine(path, row.line, "group '" + row.fields[1] + "' is not an integer"));
    }
    const auto [it, inserted] = line_of.emplace(g.image, row.line);
    if (!inserted) {
      throw FormatError(internal::AtLine(path, row.line, g.image + " is listed twice (first on line " +
                                                             std::to_string(it->second) + ")"));
    }
    groups.push_back(g);
  }
  if (groups.empty()) throw FormatError(path + ": no 'image<TAB>group' rows");
  return groups;
}

}  // namespace loopdetect
