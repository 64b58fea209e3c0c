// libFuzzer target: KITTI odometry poses (ReadKittiPoses, also through ReadPoses).
#include <cstdint>
#include <string>

#include "loopdetect/pose_formats.h"
#include "test/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  const std::string path = fuzz::WriteInput(data, size, "poses.txt");
  fuzz::ExpectOnlyTypedErrors([&] { (void)ReadPoses(path, PoseFormat::kKitti); });
  return 0;
}
