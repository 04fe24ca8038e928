// libFuzzer target: the datagram decoder and the ingest path behind it (dedup, queue, ordering).
// Fuzz builds compile the whole library with coverage instrumentation (COMOCAP_FUZZ).
#include <cstdint>
#include <cstdlib>
#include <memory>

#include "io/crc32.hpp"
#include "io/ingest.hpp"
#include "io/wire.hpp"

namespace {

class NullSink final : public comocap::io::RecordSink {
 public:
  comocap_result apply(const comocap::RangeMeasurement&) override { return COMOCAP_SUCCESS; }
  comocap_result advance(double) override { return COMOCAP_SUCCESS; }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace comocap::io;
  PacketView view;
  std::string detail;
  const DecodeError e = decode_packet(data, size, kMaxDatagramBytes, true, &view, &detail);
  if (e == DecodeError::None) {
    // A packet that decodes re-encodes to the same bytes.
    if (view.header.kind == PacketKind::Measurements) {
      std::vector<comocap::RangeMeasurement> r;
      for (size_t i = 0; i < view.header.record_count; ++i) r.push_back(range_record(view, i));
      std::vector<unsigned char> again;
      encode_ranges(view.header.sender, view.header.sequence, r.data(), r.size(), &again);
      if (again.size() != size || std::memcmp(again.data(), data, size) != 0) std::abort();
    }
  } else if (detail.empty()) {
    std::abort();  // every refusal says why
  }
  // The same bytes through the ingest, split as several datagrams: counts must add up.
  static std::unique_ptr<Ingest> ingest = [] {
    IngestConfig c;
    c.reorder_window = 0.01;
    std::unique_ptr<Ingest> in;
    Ingest::create(c, &in);
    return in;
  }();
  NullSink sink;
  const IngestTotals before = ingest->totals();
  const size_t half = size / 2;
  ingest->offer_datagram(data, size);
  ingest->offer_datagram(data, half);
  ingest->offer_datagram(data + half, size - half);
  ingest->drain(&sink);
  const IngestTotals after = ingest->totals();
  if (after.datagrams != before.datagrams + 3) std::abort();
  if (after.all.applied > after.all.received) std::abort();
  return 0;
}
