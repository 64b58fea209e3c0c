// libFuzzer target: the HashBoW readers. First byte even: the bits file (LoadHashBowBits), as
// given and with the sealing checksum recomputed; odd: the rest is an index body (what a
// checkpoint embeds) for PlaceIndex::Deserialize. A body that loads must answer queries and take
// more frames; a failed load must leave the index as it was.
#include <cstdint>
#include <string>

#include "loopdetect/core/binary_io.h"
#include "loopdetect/hashbow_index.h"
#include "test/fuzz/fuzz_fixtures.h"
#include "test/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  if (size == 0) return 0;
  if (data[0] % 2 == 0) {
    for (int pass = 0; pass < 2; ++pass) {
      const std::string content =
          pass == 0 ? std::string(reinterpret_cast<const char*>(data + 1), size - 1) : fuzz::Reseal(data + 1, size - 1);
      const std::string path = fuzz::WriteInput(content.data(), content.size(), "input.ldhb");
      fuzz::ExpectOnlyTypedErrors([&] {
        const HashBowBits bits = LoadHashBowBits(path);
        HashBowOptions o;
        o.bit_selection = HashBowBitSelection::kTrained;
        o.bits = bits.bits_per_table;
        o.num_tables = bits.num_tables();
        o.group_bits = 0;
        auto index = MakeHashBowIndex(o, bits);
        index->Add(index->Describe(fuzz::FuzzFeatures(0, 0).descriptors));
      });
    }
    return 0;
  }
  HashBowOptions o;
  o.bits = 8;
  o.num_tables = 2;
  o.group_bits = 3;
  auto index = MakeHashBowIndex(o);
  const IndexedFrame probe = index->Describe(fuzz::FuzzFeatures(1, 0).descriptors);
  index->Add(probe);
  internal::BinaryReader in(reinterpret_cast<const char*>(data + 1), size - 1, "body");
  try {
    index->Deserialize(&in);
  } catch (const Error&) {
    if (index->size() != 1) __builtin_trap();  // a refused body leaves the index unchanged
    return 0;
  }
  for (FrameId f = 0; f < index->size() && f < 4; ++f) {
    (void)index->Query(probe, 5, static_cast<std::int64_t>(index->size()));
    (void)index->ScoreAdded(probe, f);
    (void)index->Groups(f);
  }
  index->Add(index->Describe(fuzz::FuzzFeatures(0, 0).descriptors));
  (void)index->Query(probe, 5, static_cast<std::int64_t>(index->size()));
  return 0;
}
