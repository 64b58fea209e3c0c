// libFuzzer target: the database file reader (Database::Load), as given and with the sealing
// checksum recomputed. A database that loads must answer queries and take more frames.
#include <cstdint>
#include <string>

#include "loopdetect/database.h"
#include "test/fuzz/fuzz_fixtures.h"
#include "test/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace loopdetect;
  for (int pass = 0; pass < 2; ++pass) {
    const std::string content = pass == 0 ? std::string(reinterpret_cast<const char*>(data), size) : fuzz::Reseal(data, size);
    const std::string path = fuzz::WriteInput(content.data(), content.size(), "input.lddb");
    fuzz::ExpectOnlyTypedErrors([&] {
      Database db = Database::Load(path, fuzz::FuzzVocabulary());
      for (FrameId f = 0; f < db.size() && f < 4; ++f) {
        (void)db.Query(db.bow(f), 5, static_cast<std::int64_t>(db.size()));
        (void)db.direct_index(f);
      }
      db.Add(fuzz::FuzzFeatures(0, 0).descriptors);
      (void)db.Query(db.bow(static_cast<FrameId>(db.size() - 1)), 5, static_cast<std::int64_t>(db.size()));
    });
  }
  return 0;
}
