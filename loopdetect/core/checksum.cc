#include "loopdetect/core/checksum.h"

#include <cstring>

namespace loopdetect::internal {
namespace {

constexpr std::uint64_t kPrime1 = 0x9E3779B185EBCA87ull;
constexpr std::uint64_t kPrime2 = 0xC2B2AE3D27D4EB4Full;
constexpr std::uint64_t kPrime3 = 0x165667B19E3779F9ull;

inline std::uint64_t Rotl(std::uint64_t x, int r) { return (x << r) | (x >> (64 - r)); }
inline std::uint64_t Round(std::uint64_t lane, std::uint64_t input) {
  lane += input * kPrime2;
  return Rotl(lane, 31) * kPrime1;
}
inline std::uint64_t Mix(std::uint64_t h) {
  h ^= h >> 33;
  h *= kPrime2;
  h ^= h >> 29;
  h *= kPrime3;
  h ^= h >> 32;
  return h;
}

}  // namespace

Hasher::Hasher(std::uint64_t seed)
    : lanes_{seed + kPrime1 + kPrime2, seed + kPrime2, seed, seed - kPrime1} {}

void Hasher::Update(const void* data, std::size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::size_t blocks = size / 32;
  for (std::size_t b = 0; b < blocks; ++b, p += 32) {
    std::uint64_t v[4];
    std::memcpy(v, p, 32);
    for (int i = 0; i < 4; ++i) lanes_[i] = Round(lanes_[i], v[i]);
  }
  for (std::size_t i = blocks * 32; i < size; ++i, ++p) tail_ = Rotl(tail_ ^ (*p * kPrime3), 11) * kPrime1;
  total_ += size;
}

std::uint64_t Hasher::Finish() const {
  std::uint64_t h = Rotl(lanes_[0], 1) + Rotl(lanes_[1], 7) + Rotl(lanes_[2], 12) + Rotl(lanes_[3], 18);
  h ^= Mix(tail_);
  h ^= Mix(total_ + kPrime3);
  return Mix(h);
}

std::uint64_t Hash64(const void* data, std::size_t size, std::uint64_t seed) {
  Hasher hasher(seed);
  hasher.Update(data, size);
  return hasher.Finish();
}

}  // namespace loopdetect::internal
