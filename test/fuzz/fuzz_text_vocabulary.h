// The body of the text vocabulary importers' targets (fuzz_vocabulary_dbow2,
// fuzz_vocabulary_orbvoc): a vocabulary that loads must transform descriptors without fault.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "loopdetect/vocabulary.h"
#include "test/fuzz/fuzz_util.h"

namespace loopdetect::fuzz {

// Writes the input to ScratchDir()/file_name and reads it with `read` (a path-taking importer).
inline int FuzzTextVocabulary(const std::uint8_t* data, std::size_t size, const std::string& file_name,
                              Vocabulary (*read)(const std::string& path)) {
  const std::string path = WriteInput(data, size, file_name);
  ExpectOnlyTypedErrors([&] {
    const Vocabulary v = read(path);
    std::vector<Descriptor256> descriptors(2);
    descriptors[1].words = {~0ull, 0ull, ~0ull, 0x5555555555555555ull};
    BowVector bow;
    FeatureVector fv;
    v.Transform(descriptors, 1, &bow, &fv);
  });
  return 0;
}

}  // namespace loopdetect::fuzz
