// Deterministic random numbers that give the same sequence on every platform and standard
// library (std::uniform_*_distribution does not guarantee that).
#pragma once

#include <cstdint>

namespace loopdetect::internal {

__extension__ typedef unsigned __int128 UInt128;

class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed ^ 0x853C49E6748FEA9Bull) { Next(); }
  // splitmix64
  std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, n), n > 0 (multiply-shift; bias below 2^-32 for n < 2^32).
  std::uint64_t Below(std::uint64_t n) { return static_cast<std::uint64_t>((static_cast<UInt128>(Next()) * n) >> 64); }
  // Uniform in [0, 1).
  double Uniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }

 private:
  std::uint64_t state_;
};

// Seed for a child stream (e.g. one per vocabulary node), independent of scheduling order.
inline std::uint64_t DeriveSeed(std::uint64_t parent, std::uint64_t index) {
  Random r(parent * 0x9E3779B97F4A7C15ull + index + 1);
  return r.Next();
}

}  // namespace loopdetect::internal
