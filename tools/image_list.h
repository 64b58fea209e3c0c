// Image files of a folder for the vocabulary trainer.
#pragma once

#include <string>
#include <vector>

namespace loopdetect::cli {

// Image files (png, jpg, jpeg, pgm, ppm, bmp, tif, tiff; any case) directly in `folder`, sorted by
// name. IoError when the folder is missing or has no image.
std::vector<std::string> ListImages(const std::string& folder);

}  // namespace loopdetect::cli
