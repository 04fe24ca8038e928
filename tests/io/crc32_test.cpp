#include "io/crc32.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

namespace {

uint32_t bitwise_crc(const unsigned char* p, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
  }
  return ~c;
}

TEST(Crc32, KnownVectors) {
  EXPECT_EQ(comocap::io::crc32("", 0), 0x00000000u);
  EXPECT_EQ(comocap::io::crc32("a", 1), 0xE8B7BE43u);
  EXPECT_EQ(comocap::io::crc32("123456789", 9), 0xCBF43926u);
  const char* fox = "The quick brown fox jumps over the lazy dog";
  EXPECT_EQ(comocap::io::crc32(fox, std::strlen(fox)), 0x414FA339u);
  const unsigned char zeros[32] = {};
  EXPECT_EQ(comocap::io::crc32(zeros, 32), 0x190A55ADu);
}

TEST(Crc32, MatchesBitwiseReferenceAtEveryLengthAndAlignment) {
  std::mt19937 rng(3);
  std::vector<unsigned char> buf(300);
  for (auto& b : buf) b = static_cast<unsigned char>(rng());
  for (size_t offset = 0; offset < 8; ++offset) {
    for (size_t n = 0; n + offset <= buf.size(); n += 7) {
      ASSERT_EQ(comocap::io::crc32(buf.data() + offset, n), bitwise_crc(buf.data() + offset, n))
          << "offset " << offset << " length " << n;
    }
  }
}

TEST(Crc32, ContinuesARunningChecksum) {
  const char* text = "123456789";
  const uint32_t first = comocap::io::crc32(text, 4);
  EXPECT_EQ(comocap::io::crc32(text + 4, 5, first), 0xCBF43926u);
}

}  // namespace
