// Helpers shared by the tests.
#pragma once

#include <unistd.h>

#include <atomic>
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

// A fresh folder under the system temp directory, removed with everything in it on destruction.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = (std::filesystem::temp_directory_path() /
             ("loopdetect_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++)))
                .string();
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }
  std::string operator/(const std::string& relative) const { return path_ + "/" + relative; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

  // Copies fixtures/<fixture> (a folder) to <temp>/<fixture's last component> and returns it.
  std::string CopyFixture(const std::string& fixture) const {
    const std::string target = path_ + "/" + std::filesystem::path(fixture).filename().string();
    std::filesystem::copy(DataPath("fixtures/" + fixture), target, std::filesystem::copy_options::recursive);
    return target;
  }

 private:
  std::string path_;
};

}  // namespace loopdetect::test
