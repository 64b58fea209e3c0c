// Helpers shared by the tests.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "loopdetect/core/random.h"
#include "loopdetect/descriptor.h"

namespace loopdetect::test {

inline std::string DataPath(const std::string& relative) { return std::string(LOOPDETECT_TEST_DATA_DIR) + "/" + relative; }

inline Descriptor256 RandomDescriptor(internal::Random& rng) {
  Descriptor256 d;
  for (auto& w : d.words) w = rng.Next();
  return d;
}

// `count` images of `per_image` descriptors drawn around `num_prototypes` prototypes with a few
// flipped bits, so that clusters exist.
inline std::vector<std::vector<Descriptor256>> ClusteredImages(int count, int per_image, int num_prototypes,
                                                               std::uint64_t seed) {
  internal::Random rng(seed);
  std::vector<Descriptor256> prototypes;
  for (int p = 0; p < num_prototypes; ++p) prototypes.push_back(RandomDescriptor(rng));
  std::vector<std::vector<Descriptor256>> images(static_cast<std::size_t>(count));
  for (auto& image : images) {
    for (int i = 0; i < per_image; ++i) {
      Descriptor256 d = prototypes[rng.Below(prototypes.size())];
      for (int flip = 0; flip < 12; ++flip) {
        const int bit = static_cast<int>(rng.Below(256));
        d.words[bit >> 6] ^= std::uint64_t{1} << (bit & 63);
      }
      image.push_back(d);
    }
  }
  return images;
}

// A fresh empty folder under the system temp dir, removed at destruction.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = std::filesystem::temp_directory_path() /
            ("loopdetect_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string path() const { return path_.string(); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace loopdetect::test
