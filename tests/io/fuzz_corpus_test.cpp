// Replays the fuzz corpora (tests/fuzz/corpus/datagram, .../recording): the seeds and every input
// the fuzzers found interesting or crashing, checked with the fuzz targets' own invariants.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "io/ingest.hpp"
#include "io/recording.hpp"
#include "io/wire.hpp"

namespace comocap::io {
namespace {

namespace fs = std::filesystem;

std::vector<std::vector<unsigned char>> corpus(const std::string& name) {
  std::vector<std::vector<unsigned char>> out;
  const fs::path dir = fs::path(COMOCAP_SOURCE_DIR) / "tests/fuzz/corpus" / name;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    out.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return out;
}

class NullSink final : public RecordSink {
 public:
  comocap_result apply(const RangeMeasurement&) override { return COMOCAP_SUCCESS; }
  comocap_result advance(double) override { return COMOCAP_SUCCESS; }
};

TEST(FuzzCorpus, DatagramInputsDecodeOrAreRefusedWithAReason) {
  const auto inputs = corpus("datagram");
  ASSERT_GE(inputs.size(), 6u);  // the seeds at least
  IngestConfig c;
  c.reorder_window = 0.01;
  std::unique_ptr<Ingest> in;
  ASSERT_TRUE(Ingest::create(c, &in).is_ok());
  NullSink sink;
  size_t valid = 0;
  for (const auto& d : inputs) {
    PacketView v;
    std::string detail;
    const DecodeError e = decode_packet(d.data(), d.size(), kMaxDatagramBytes, true, &v, &detail);
    if (e == DecodeError::None) {
      ++valid;
      if (v.header.kind == PacketKind::Measurements) {
        std::vector<RangeMeasurement> r;
        for (size_t i = 0; i < v.header.record_count; ++i) r.push_back(range_record(v, i));
        std::vector<unsigned char> again;
        encode_ranges(v.header.sender, v.header.sequence, r.data(), r.size(), &again);
        EXPECT_EQ(again, d);
      }
    } else {
      EXPECT_FALSE(detail.empty());
    }
    in->offer_datagram(d.data(), d.size());
    in->offer_datagram(d.data(), d.size() / 2);
    in->drain(&sink);
  }
  in->flush(&sink);
  EXPECT_GE(valid, 6u);
  const IngestTotals t = in->totals();
  EXPECT_EQ(t.datagrams, 2 * inputs.size());
  EXPECT_LE(t.all.applied, t.all.received);
}

TEST(FuzzCorpus, RecordingInputsParseOrFailNamingTheFile) {
  const auto inputs = corpus("recording");
  ASSERT_GE(inputs.size(), 1u);
  size_t parsed = 0;
  for (const auto& d : inputs) {
    Recording rec;
    const Status s = parse_recording(d.data(), d.size(), "corpus-input", &rec);
    if (!s) {
      EXPECT_NE(s.message().find("corpus-input"), std::string::npos) << s.message();
      continue;
    }
    ++parsed;
    EXPECT_TRUE(rec.has_rig);
    size_t chunk_bytes = 0;
    for (const auto& c : rec.chunks) chunk_bytes += kPacketOverhead + c.ranges.size() * kRangeRecordBytes;
    EXPECT_LE(chunk_bytes + rec.skipped_bytes, d.size());
  }
  EXPECT_GE(parsed, 1u);
}

}  // namespace
}  // namespace comocap::io
