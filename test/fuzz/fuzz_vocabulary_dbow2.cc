// libFuzzer target: the DBoW2 .yml / .yml.gz importer (OpenCV FileStorage text, gzip detected by
// its magic). A vocabulary that loads must transform descriptors without fault.
#include <cstdint>

#include "loopdetect/vocabulary/vocabulary_access.h"
#include "test/fuzz/fuzz_text_vocabulary.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return loopdetect::fuzz::FuzzTextVocabulary(data, size, "voc.yml", loopdetect::internal::ReadDbow2Yaml);
}
