// Fast 64-bit content hash for file checksums (not cryptographic). Processes 32 bytes per step
// in four independent lanes so a 60 MB vocabulary hashes in a few milliseconds.
#pragma once

#include <cstddef>
#include <cstdint>

namespace loopdetect::internal {

std::uint64_t Hash64(const void* data, std::size_t size, std::uint64_t seed = 0);

// Incremental form: feed blocks in order; Finish() equals Hash64 of the concatenation only when
// every block but the last has a size that is a multiple of 32.
class Hasher {
 public:
  explicit Hasher(std::uint64_t seed = 0);
  void Update(const void* data, std::size_t size);
  std::uint64_t Finish() const;

 private:
  std::uint64_t lanes_[4];
  std::uint64_t total_ = 0;
  std::uint64_t tail_ = 0;
};

}  // namespace loopdetect::internal
