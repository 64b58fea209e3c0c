// The 256-bit binary descriptor (ORB, BRIEF-256) as a value type with a popcount Hamming distance.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>

namespace loopdetect {

struct Descriptor256 {
  static constexpr int kBytes = 32;
  static constexpr int kBits = 256;

  std::array<std::uint64_t, 4> words{};

  // Bytes in the order OpenCV's ORB writes them (byte 0 holds bits 0..7).
  static Descriptor256 FromBytes(const std::uint8_t* bytes) {
    Descriptor256 d;
    std::memcpy(d.words.data(), bytes, kBytes);
    return d;
  }
  void ToBytes(std::uint8_t* bytes) const { std::memcpy(bytes, words.data(), kBytes); }
  std::uint8_t Byte(int i) const {
    std::uint8_t bytes[kBytes];
    ToBytes(bytes);
    return bytes[i];
  }
  bool Bit(int i) const { return (words[i >> 6] >> (i & 63)) & 1u; }
  void SetBit(int i) { words[i >> 6] |= std::uint64_t{1} << (i & 63); }

  friend bool operator==(const Descriptor256& a, const Descriptor256& b) { return a.words == b.words; }
  friend bool operator!=(const Descriptor256& a, const Descriptor256& b) { return !(a == b); }
  friend bool operator<(const Descriptor256& a, const Descriptor256& b) { return a.words < b.words; }
};

// Number of differing bits, 0..256.
inline int HammingDistance(const Descriptor256& a, const Descriptor256& b) {
  return __builtin_popcountll(a.words[0] ^ b.words[0]) + __builtin_popcountll(a.words[1] ^ b.words[1]) +
         __builtin_popcountll(a.words[2] ^ b.words[2]) + __builtin_popcountll(a.words[3] ^ b.words[3]);
}

}  // namespace loopdetect
