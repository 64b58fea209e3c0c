#include "tools/image_list.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "loopdetect/errors.h"

namespace loopdetect::cli {

std::vector<std::string> ListImages(const std::string& folder) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw IoError(folder + ": not a folder");
  static const std::vector<std::string> kExtensions = {".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff"};
  std::vector<std::string> images;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (std::find(kExtensions.begin(), kExtensions.end(), ext) != kExtensions.end()) images.push_back(entry.path().string());
  }
  if (ec) throw IoError(folder + ": cannot list: " + ec.message());
  if (images.empty()) throw IoError(folder + ": no image files (png, jpg, pgm, ppm, bmp, tif)");
  std::sort(images.begin(), images.end());
  return images;
}

}  // namespace loopdetect::cli
