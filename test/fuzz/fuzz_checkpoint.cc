// libFuzzer target: the detector checkpoint reader (LoopDetector::Load) into each place index, as
// given and with the sealing checksum recomputed. A checkpoint that loads must be readable through the public
// accessors and must take more frames (the loaded state drives the next detection).
#include <cstdint>
#include <string>

#include "loopdetect/loop_detector.h"
#include "test/fuzz/fuzz_fixtures.h"
#include "test/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  for (int pass = 0; pass < 2 * fuzz::kFuzzIndexes; ++pass) {
    const std::string content = pass % 2 == 0 ? std::string(reinterpret_cast<const char*>(data), size) : fuzz::Reseal(data, size);
    const std::string path = fuzz::WriteInput(content.data(), content.size(), "input.ldck");
    fuzz::ExpectOnlyTypedErrors([&] {
      LoopDetector detector =
          LoopDetector::Load(path, fuzz::FuzzIndex(pass / 2), fuzz::FuzzDetectorOptions(), {}, fuzz::FuzzIntrinsics());
      const std::size_t n = detector.num_frames();
      (void)detector.loops();
      (void)detector.stats();
      if (n > 0) (void)detector.result(static_cast<FrameId>(n - 1));
      double t = n > 0 ? detector.result(static_cast<FrameId>(n - 1)).timestamp_s : 0.0;
      for (int i = 0; i < 3; ++i) {
        t += 1.0;
        detector.Process(fuzz::FuzzFeatures(i % 2, 1), t);
      }
    });
  }
  return 0;
}
