#include "loopdetect/descriptor.h"

#include <gtest/gtest.h>

namespace loopdetect {
namespace {

TEST(Descriptor256, HammingDistanceCountsDifferingBits) {
  Descriptor256 a, b;
  EXPECT_EQ(HammingDistance(a, b), 0);
  b.SetBit(0);
  b.SetBit(63);
  b.SetBit(64);
  b.SetBit(255);
  EXPECT_EQ(HammingDistance(a, b), 4);
  a.words = {~0ull, ~0ull, ~0ull, ~0ull};
  EXPECT_EQ(HammingDistance(a, Descriptor256{}), 256);
}

TEST(Descriptor256, BytesRoundTripInOpenCvOrder) {
  std::uint8_t bytes[32];
  for (int i = 0; i < 32; ++i) bytes[i] = static_cast<std::uint8_t>(i * 7 + 1);
  const Descriptor256 d = Descriptor256::FromBytes(bytes);
  for (int i = 0; i < 32; ++i) EXPECT_EQ(d.Byte(i), bytes[i]);
  EXPECT_TRUE(d.Bit(0));   // byte 0 = 1 -> bit 0 set
  EXPECT_FALSE(d.Bit(1));
}

}  // namespace
}  // namespace loopdetect
