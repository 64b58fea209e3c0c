// New College (Cummins & Newman, IJRR 2008): numbered JPEGs 0001.jpg ... in ROOT/Images/ (as
// the published zip unpacks) or in ROOT itself, left and right images interleaved (odd numbers
// left, even right), and ImageCollectionCoordinates.txt: "NNNN.jpg easting northing" per image,
// NaN where GPS was unavailable. Images are triggered by odometry every 1.5 m and carry no time.
#include <algorithm>
#include <cmath>
#include <map>

#include "loopdetect/dataset/file_listing.h"
#include "loopdetect/dataset/frame_annotation.h"
#include "loopdetect/dataset/readers.h"
#include "loopdetect/dataset/text_table.h"
#include "loopdetect/errors.h"

namespace loopdetect::internal {
namespace {

// Image number of "0012.jpg" (12), or -1 when the name is not digits + ".jpg".
int NewCollegeImageNumber(const std::string& name) {
  const std::size_t dot = name.rfind('.');
  if (dot == std::string::npos || dot == 0 || ToLower(name.substr(dot)) != ".jpg") return -1;
  const std::string stem = name.substr(0, dot);
  if (!std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; })) return -1;
  int number = -1;
  if (!ParseInt(stem, &number) || number < 1) return -1;
  return number;
}

struct Coordinates {
  bool has_position = false;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

// Image number -> position, from the rows' own image names (not their order).
std::map<int, Coordinates> ReadCoordinates(const std::string& path) {
  std::map<int, Coordinates> by_number;
  std::map<int, int> line_of;
  for (const TextRow& row : ReadTextRows(path, ' ')) {
    if (row.fields.size() != 3) {
      throw FormatError(AtLine(path, row.line, "expected 'NNNN.jpg easting northing', found " +
                                                   std::to_string(row.fields.size()) + " field(s)"));
    }
    const int number = NewCollegeImageNumber(row.fields[0]);
    if (number < 0) {
      throw FormatError(AtLine(path, row.line, "'" + row.fields[0] + "' is not a numbered image name like 0001.jpg"));
    }
    const auto [it, inserted] = line_of.emplace(number, row.line);
    if (!inserted) {
      throw FormatError(AtLine(path, row.line, row.fields[0] + " is listed twice (first on line " +
                                                   std::to_string(it->second) + ")"));
    }
    const double easting = FieldAsDouble(path, row, 1, "easting", true);
    const double northing = FieldAsDouble(path, row, 2, "northing", true);
    Coordinates c;
    c.has_position = !std::isnan(easting) && !std::isnan(northing);
    if (c.has_position) c.position = {easting, northing, 0.0};
    by_number[number] = c;
  }
  return by_number;
}

}  // namespace

DatasetContents ReadNewCollege(const DatasetOptions& options) {
  RequireFolder(options.root, "New College dataset root");
  const std::string images_sub = ResolveIn(options.root, "Images");
  const std::string image_dir = IsFolder(images_sub) ? images_sub : options.root;

  std::vector<std::pair<int, std::string>> images;  // (number, name)
  for (const std::string& name : ListFilesWithExtensions(image_dir, {".jpg"})) {
    const int number = NewCollegeImageNumber(name);
    if (number > 0) images.emplace_back(number, name);
  }
  if (images.empty()) throw IoError(image_dir + ": no numbered JPEG images (0001.jpg, 0002.jpg, ...; New College)");
  std::sort(images.begin(), images.end());
  for (std::size_t k = 1; k < images.size(); ++k) {
    if (images[k].first == images[k - 1].first) {
      throw FormatError(image_dir + ": " + images[k - 1].second + " and " + images[k].second +
                        " have the same image number");
    }
  }

  DatasetContents contents;
  std::map<int, Coordinates> coordinates;
  std::string coordinates_path;
  if (!options.newcollege_coordinates_file.empty()) {
    coordinates_path = ResolveIn(options.root, options.newcollege_coordinates_file);
    RequireFile(coordinates_path, "New College image coordinates");
    coordinates = ReadCoordinates(coordinates_path);
  }
  int without_row = 0;
  for (const auto& [number, name] : images) {
    const bool left = number % 2 == 1;
    if ((options.newcollege_side == CameraSide::kLeft && !left) ||
        (options.newcollege_side == CameraSide::kRight && left)) {
      continue;
    }
    Frame f;
    f.index = number - 1;
    f.image_path = ResolveIn(image_dir, name);
    const auto it = coordinates.find(number);
    if (it != coordinates.end()) {
      f.has_position = it->second.has_position;
      f.position = it->second.position;
    } else if (!coordinates_path.empty()) {
      ++without_row;
    }
    contents.frames.push_back(f);
  }
  if (contents.frames.empty()) {
    throw IoError(image_dir + ": no " + CameraSideName(options.newcollege_side) +
                  " camera images (odd numbers are left, even right)");
  }
  if (without_row > 0) {
    contents.warnings.push_back(coordinates_path + ": " + std::to_string(without_row) +
                                " images have no row; they get no position");
  }
  int rows_without_image = 0;
  for (const auto& entry : coordinates) {
    if (!std::binary_search(images.begin(), images.end(), std::make_pair(entry.first, std::string()),
                            [](const auto& a, const auto& b) { return a.first < b.first; })) {
      ++rows_without_image;
    }
  }
  if (rows_without_image > 0) {
    contents.warnings.push_back(coordinates_path + ": " + std::to_string(rows_without_image) + " rows name images not in " +
                                image_dir);
  }
  AssignSyntheticTimes(options.default_frame_interval_s, &contents.frames);
  return contents;
}

}  // namespace loopdetect::internal
