// libFuzzer target: New College's ImageCollectionCoordinates.txt, read by Dataset::Open on a
// scratch dataset of six tiny JPEGs (0001.jpg .. 0006.jpg, written once). The first input byte
// chooses the camera side, the rest is the coordinates file.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "loopdetect/dataset.h"
#include "test/fuzz/fuzz_util.h"

namespace {

const std::string& DatasetRoot() {
  static const std::string root = [] {
    const std::string dir = loopdetect::fuzz::ScratchDir() + "/newcollege";
    const std::string images = dir + "/Images";
    std::filesystem::create_directories(images);
    for (int k = 1; k <= 6; ++k) {
      char name[32];
      std::snprintf(name, sizeof(name), "/%04d.jpg", k);
      cv::imwrite(images + name, cv::Mat(8, 8, CV_8UC1, cv::Scalar(20 * k)));
    }
    return dir;
  }();
  return root;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  if (size == 0) return 0;
  const std::string& root = DatasetRoot();
  fuzz::WriteInput(data + 1, size - 1, "newcollege/ImageCollectionCoordinates.txt");
  DatasetOptions o;
  o.type = DatasetType::kNewCollege;
  o.root = root;
  static const CameraSide kSides[3] = {CameraSide::kBoth, CameraSide::kLeft, CameraSide::kRight};
  o.newcollege_side = kSides[data[0] % 3];
  fuzz::ExpectOnlyTypedErrors([&] {
    const Dataset d = Dataset::Open(o);
    (void)d.has_positions();
  });
  return 0;
}
