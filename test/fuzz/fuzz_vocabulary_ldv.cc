// libFuzzer target: loopdetect's binary vocabulary (.ldv) reader, through Vocabulary::Load.
// Every input is parsed twice: as given, and with the trailing checksum recomputed the way the
// reader computes it (so that mutated arrays reach the tree validation). A vocabulary that loads
// must also transform descriptors without fault (a validated tree cannot crash a walk).
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "loopdetect/core/checksum.h"
#include "loopdetect/vocabulary.h"
#include "test/fuzz/fuzz_util.h"

namespace {

constexpr std::uint64_t Padded(std::uint64_t bytes) { return (bytes + 7) / 8 * 8; }

// The reader hashes the 64-byte header, then each array and its padding as separate blocks.
std::string ResealLdv(const std::uint8_t* data, std::size_t size) {
  std::string copy(reinterpret_cast<const char*>(data), size);
  if (size < 64 + 8) return copy;
  std::uint64_t n = 0, w = 0;
  std::memcpy(&n, data + 40, 8);
  std::memcpy(&w, data + 48, 8);
  if (n >= (1ull << 32) || w > n) return copy;
  const std::uint64_t sizes[7] = {n * 32, n * 4, n * 4, n * 2, n * 4, w * 4, w * 8};
  std::uint64_t total = 64;
  for (std::uint64_t s : sizes) total += Padded(s);
  if (total + 8 != size) return copy;
  loopdetect::internal::Hasher hasher;
  std::size_t offset = 0;
  auto feed = [&](std::uint64_t bytes) {
    hasher.Update(copy.data() + offset, static_cast<std::size_t>(bytes));
    offset += static_cast<std::size_t>(bytes);
  };
  feed(64);
  for (std::uint64_t s : sizes) {
    feed(s);
    feed(Padded(s) - s);
  }
  const std::uint64_t checksum = hasher.Finish();
  std::memcpy(copy.data() + offset, &checksum, 8);
  return copy;
}

void Exercise(const loopdetect::Vocabulary& v, const std::uint8_t* data, std::size_t size) {
  std::vector<loopdetect::Descriptor256> descriptors(3);
  for (std::size_t i = 0; i < descriptors.size(); ++i)
    for (std::size_t b = 0; b < 32 && b < size; ++b)
      reinterpret_cast<std::uint8_t*>(descriptors[i].words.data())[b] = static_cast<std::uint8_t>(data[(b * 7 + i) % size] + i);
  loopdetect::BowVector bow;
  loopdetect::FeatureVector fv;
  v.Transform(descriptors, v.levels() > 1 ? 1 : 0, &bow, &fv);
  (void)v.Score(bow, bow);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  for (int pass = 0; pass < 2; ++pass) {
    const std::string content = pass == 0 ? std::string(reinterpret_cast<const char*>(data), size) : ResealLdv(data, size);
    if (pass == 1 && content == std::string(reinterpret_cast<const char*>(data), size)) break;
    const std::string path = fuzz::WriteInput(content.data(), content.size(), "input.ldv");
    fuzz::ExpectOnlyTypedErrors([&] {
      const Vocabulary v = Vocabulary::Load(path);
      Exercise(v, data, size);
    });
  }
  return 0;
}
