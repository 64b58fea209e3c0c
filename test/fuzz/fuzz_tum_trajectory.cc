// libFuzzer target: TUM RGB-D trajectories (ReadTumTrajectory).
#include <cstdint>
#include <string>

#include "loopdetect/pose_formats.h"
#include "test/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  const std::string path = fuzz::WriteInput(data, size, "groundtruth.txt");
  fuzz::ExpectOnlyTypedErrors([&] { (void)ReadTumTrajectory(path); });
  return 0;
}
