#include "io/wire.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "io/crc32.hpp"

namespace comocap::io {
namespace {

std::vector<RangeMeasurement> some_ranges() {
  return {{0.5, 100, 1000, 2.25, 0.002, 0},
          {0.5, 100, 101, 0.75, 0.003, kRangeFlagNlosSuspected},
          {0.508, 201, 1003, 4.125, 0.0, 0}};
}

std::vector<unsigned char> valid_datagram() {
  std::vector<unsigned char> d;
  const auto r = some_ranges();
  encode_ranges(7, 42, r.data(), r.size(), &d);
  return d;
}

void refix_crc(std::vector<unsigned char>* d) {
  const size_t n = d->size() - kCrcBytes;
  const uint32_t c = crc32(d->data(), n);
  std::memcpy(d->data() + n, &c, 4);
}

DecodeError decode(const std::vector<unsigned char>& d, std::string* detail = nullptr) {
  PacketView v;
  return decode_packet(d.data(), d.size(), kMaxDatagramBytes, true, &v, detail);
}

TEST(Wire, RangesRoundTripBitForBit) {
  const auto d = valid_datagram();
  ASSERT_EQ(d.size(), kPacketOverhead + 3 * kRangeRecordBytes);
  PacketView v;
  ASSERT_EQ(decode_packet(d.data(), d.size(), kMaxDatagramBytes, true, &v), DecodeError::None);
  EXPECT_EQ(v.header.sender, 7u);
  EXPECT_EQ(v.header.sequence, 42u);
  EXPECT_EQ(v.header.kind, PacketKind::Measurements);
  ASSERT_EQ(v.header.record_count, 3u);
  const auto r = some_ranges();
  for (size_t i = 0; i < r.size(); ++i) {
    const RangeMeasurement m = range_record(v, i);
    EXPECT_EQ(m.time, r[i].time);
    EXPECT_EQ(m.from, r[i].from);
    EXPECT_EQ(m.to, r[i].to);
    EXPECT_EQ(m.range, r[i].range);
    EXPECT_EQ(m.sigma, r[i].sigma);
    EXPECT_EQ(m.flags, r[i].flags);
  }
}

TEST(Wire, HeaderBytesAreAsDocumented) {
  const auto d = valid_datagram();
  const unsigned char magic[4] = {'C', 'M', 'C', 'P'};
  EXPECT_EQ(std::memcmp(d.data(), magic, 4), 0);
  EXPECT_EQ(d[4], 1);  // version, little-endian
  EXPECT_EQ(d[5], 0);
  EXPECT_EQ(d[6], 1);  // kind: measurements
  EXPECT_EQ(d[8], 7);  // sender
  EXPECT_EQ(d[12], 42);  // sequence
  EXPECT_EQ(d[16], 3);  // record count
  EXPECT_EQ(d[20], 120);  // payload bytes
  double t;
  std::memcpy(&t, d.data() + 24, 8);
  EXPECT_EQ(t, 0.5);
}

TEST(Wire, OtherKindsRoundTrip) {
  std::vector<unsigned char> d;
  encode_rig(1, 0, "{\"users\": []}", &d);
  PacketView v;
  ASSERT_EQ(decode_packet(d.data(), d.size(), kMaxDatagramBytes, true, &v), DecodeError::None);
  EXPECT_EQ(v.header.kind, PacketKind::Rig);
  EXPECT_EQ(rig_text(v), "{\"users\": []}");
  d.clear();
  encode_clock(1, 1, {12.5, -0.25, 3.0}, &d);
  ASSERT_EQ(decode_packet(d.data(), d.size(), kMaxDatagramBytes, true, &v), DecodeError::None);
  EXPECT_EQ(clock_record(v).offset, -0.25);
  d.clear();
  const TruthRecord tr{1.5, 101, Vec3(1, 2, 3)};
  encode_truth(1, 2, &tr, 1, &d);
  ASSERT_EQ(decode_packet(d.data(), d.size(), kMaxDatagramBytes, true, &v), DecodeError::None);
  EXPECT_EQ(truth_record(v, 0).position, Vec3(1, 2, 3));
}

TEST(Wire, EveryTruncationIsRefused) {
  const auto d = valid_datagram();
  for (size_t n = 0; n < d.size(); ++n) {
    std::vector<unsigned char> cut(d.begin(), d.begin() + static_cast<long>(n));
    std::string detail;
    EXPECT_EQ(decode(cut, &detail), DecodeError::Truncated) << "length " << n;
    EXPECT_FALSE(detail.empty());
  }
}

TEST(Wire, OversizedIsRefused) {
  std::vector<unsigned char> big(kMaxDatagramBytes + 1, 0);
  const auto d = valid_datagram();
  std::copy(d.begin(), d.end(), big.begin());
  EXPECT_EQ(decode(big), DecodeError::Oversized);
  // A header that declares more payload than a datagram may hold.
  auto lie = valid_datagram();
  const uint32_t huge = 1u << 20;
  std::memcpy(lie.data() + 20, &huge, 4);
  EXPECT_EQ(decode(lie), DecodeError::Oversized);
}

TEST(Wire, WrongMagicAndVersionAreRefused) {
  auto d = valid_datagram();
  d[0] = 'X';
  refix_crc(&d);
  std::string detail;
  EXPECT_EQ(decode(d, &detail), DecodeError::Magic);
  EXPECT_NE(detail.find("byte 0"), std::string::npos);
  d = valid_datagram();
  d[4] = 2;
  refix_crc(&d);
  EXPECT_EQ(decode(d, &detail), DecodeError::Version);
  EXPECT_NE(detail.find("version 2"), std::string::npos);
}

TEST(Wire, EveryFlippedBitFailsTheCrc) {
  const auto d = valid_datagram();
  for (size_t byte = 24; byte < d.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      auto bad = d;
      bad[byte] ^= static_cast<unsigned char>(1u << bit);
      EXPECT_EQ(decode(bad), DecodeError::Checksum) << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(Wire, InconsistentContentIsMalformed) {
  auto d = valid_datagram();
  d.push_back(0);  // a trailing byte
  EXPECT_EQ(decode(d), DecodeError::Malformed);

  d = valid_datagram();
  const uint32_t count = 2;  // count does not match the payload
  std::memcpy(d.data() + 16, &count, 4);
  refix_crc(&d);
  EXPECT_EQ(decode(d), DecodeError::Malformed);

  d = valid_datagram();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(d.data() + 24 + 8, &nan, 8);  // range of record 0
  refix_crc(&d);
  EXPECT_EQ(decode(d), DecodeError::Malformed);

  d = valid_datagram();
  d[24 + 32] = 0x80;  // an undefined flag
  refix_crc(&d);
  EXPECT_EQ(decode(d), DecodeError::Malformed);

  d = valid_datagram();
  d[24 + 36] = 1;  // reserved word
  refix_crc(&d);
  EXPECT_EQ(decode(d), DecodeError::Malformed);

  d = valid_datagram();
  d[6] = 9;  // unknown kind
  refix_crc(&d);
  EXPECT_EQ(decode(d), DecodeError::Malformed);
}

TEST(Wire, RandomBytesAreRefused) {
  std::mt19937_64 rng(11);
  for (int i = 0; i < 20000; ++i) {
    std::vector<unsigned char> junk(rng() % 600);
    for (auto& b : junk) b = static_cast<unsigned char>(rng());
    if (i % 2 && junk.size() >= 8) {  // half of them with a valid magic and version
      const auto v = valid_datagram();
      std::copy(v.begin(), v.begin() + 8, junk.begin());
    }
    EXPECT_NE(decode(junk), DecodeError::None);
  }
}

TEST(Wire, EncodeIntoAFixedBuffer) {
  const auto r = some_ranges();
  unsigned char buf[256];
  EXPECT_EQ(encode_ranges_into(7, 42, r.data(), r.size(), buf, 100), 0u);
  const size_t n = encode_ranges_into(7, 42, r.data(), r.size(), buf, sizeof buf);
  const auto d = valid_datagram();
  ASSERT_EQ(n, d.size());
  EXPECT_EQ(std::memcmp(buf, d.data(), n), 0);
}

}  // namespace
}  // namespace comocap::io
