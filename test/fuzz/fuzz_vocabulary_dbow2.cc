// libFuzzer target: the DBoW2 .yml / .yml.gz importer (OpenCV FileStorage text, gzip detected by
// its magic). A vocabulary that loads must transform descriptors without fault.
#include <cstdint>
#include <string>
#include <vector>

#include "loopdetect/vocabulary.h"
#include "loopdetect/vocabulary/vocabulary_access.h"
#include "test/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  const std::string path = fuzz::WriteInput(data, size, "voc.yml");
  fuzz::ExpectOnlyTypedErrors([&] {
    const Vocabulary v = internal::ReadDbow2Yaml(path);
    std::vector<Descriptor256> descriptors(2);
    descriptors[1].words = {~0ull, 0ull, ~0ull, 0x5555555555555555ull};
    BowVector bow;
    FeatureVector fv;
    v.Transform(descriptors, 1, &bow, &fv);
  });
  return 0;
}
