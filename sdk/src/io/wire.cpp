#include "io/wire.hpp"

#include <cmath>

#include "io/crc32.hpp"

namespace comocap::io {
namespace {

template <typename T>
T load(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}
template <typename T>
void store(unsigned char* p, T v) {
  std::memcpy(p, &v, sizeof(T));
}

void write_header(unsigned char* p, PacketKind kind, uint32_t sender, uint32_t sequence,
                  uint32_t count, uint32_t payload_bytes) {
  store<uint32_t>(p + 0, kMagic);
  store<uint16_t>(p + 4, kFormatVersion);
  store<uint16_t>(p + 6, static_cast<uint16_t>(kind));
  store<uint32_t>(p + 8, sender);
  store<uint32_t>(p + 12, sequence);
  store<uint32_t>(p + 16, count);
  store<uint32_t>(p + 20, payload_bytes);
}

void write_range(unsigned char* p, const RangeMeasurement& m) {
  store<double>(p + 0, m.time);
  store<double>(p + 8, m.range);
  store<double>(p + 16, m.sigma);
  store<uint32_t>(p + 24, m.from);
  store<uint32_t>(p + 28, m.to);
  store<uint32_t>(p + 32, m.flags);
  store<uint32_t>(p + 36, 0u);
}

void finish(unsigned char* packet, size_t payload_bytes) {
  const size_t n = kHeaderBytes + payload_bytes;
  store<uint32_t>(packet + n, crc32(packet, n));
}

// Grows `out` by a packet of `payload` bytes and returns where the packet starts.
unsigned char* grow(std::vector<unsigned char>* out, size_t payload) {
  const size_t at = out->size();
  out->resize(at + kPacketOverhead + payload);
  return out->data() + at;
}

// The message is built only when the caller asked for it: the datagram path passes no detail,
// so refusing a datagram does not allocate.
template <typename Message>
DecodeError fail(DecodeError e, std::string* detail, Message&& what) {
  if (detail) *detail = what();
  return e;
}

}  // namespace

const char* decode_error_name(DecodeError e) {
  switch (e) {
    case DecodeError::None: return "ok";
    case DecodeError::Truncated: return "truncated";
    case DecodeError::Oversized: return "oversized";
    case DecodeError::Magic: return "wrong magic";
    case DecodeError::Version: return "unsupported version";
    case DecodeError::Checksum: return "CRC mismatch";
    case DecodeError::Malformed: return "malformed";
  }
  return "unknown";
}

comocap_result decode_error_code(DecodeError e) {
  switch (e) {
    case DecodeError::None: return COMOCAP_SUCCESS;
    case DecodeError::Truncated: return COMOCAP_ERROR_TRUNCATED;
    case DecodeError::Oversized: return COMOCAP_ERROR_PARSE;
    case DecodeError::Magic: return COMOCAP_ERROR_FORMAT_MAGIC;
    case DecodeError::Version: return COMOCAP_ERROR_FORMAT_VERSION;
    case DecodeError::Checksum: return COMOCAP_ERROR_CHECKSUM;
    case DecodeError::Malformed: return COMOCAP_ERROR_PARSE;
  }
  return COMOCAP_ERROR_PARSE;
}

DecodeError decode_packet(const void* data, size_t size, size_t limit, bool exact, PacketView* out,
                          std::string* detail) {
  const auto* p = static_cast<const unsigned char*>(data);
  if (exact && size > limit) {
    return fail(DecodeError::Oversized, detail, [&] {
      return std::string(std::to_string(size) + " bytes, more than the limit of " + std::to_string(limit));
    });
  }
  if (size < 4)
    return fail(DecodeError::Truncated, detail,
                [&] { return std::string("only " + std::to_string(size) + " bytes, no magic"); });
  if (load<uint32_t>(p) != kMagic)
    return fail(DecodeError::Magic, detail, [&] { return std::string("byte 0: magic is not \"CMCP\""); });
  if (size < 6)
    return fail(DecodeError::Truncated, detail,
                [&] { return std::string("only " + std::to_string(size) + " bytes, no version"); });
  const uint16_t version = load<uint16_t>(p + 4);
  if (version != kFormatVersion) {
    return fail(DecodeError::Version, detail, [&] {
      return std::string("byte 4: format version " + std::to_string(version) + ", this library reads " +
                         std::to_string(kFormatVersion));
    });
  }
  if (size < kHeaderBytes) {
    return fail(DecodeError::Truncated, detail,
                [&] { return std::string("only " + std::to_string(size) + " bytes, the header has 24"); });
  }
  PacketHeader h;
  h.magic = kMagic;
  h.version = version;
  const uint16_t kind = load<uint16_t>(p + 6);
  h.sender = load<uint32_t>(p + 8);
  h.sequence = load<uint32_t>(p + 12);
  h.record_count = load<uint32_t>(p + 16);
  h.payload_bytes = load<uint32_t>(p + 20);
  if (static_cast<size_t>(h.payload_bytes) > limit - kPacketOverhead) {
    return fail(DecodeError::Oversized, detail, [&] {
      return std::string("byte 20: payload of " + std::to_string(h.payload_bytes) + " bytes exceeds the limit");
    });
  }
  const size_t packet_bytes = kPacketOverhead + h.payload_bytes;
  if (size < packet_bytes) {
    return fail(DecodeError::Truncated, detail, [&] {
      return std::string(std::to_string(size) + " bytes, the header declares " + std::to_string(packet_bytes));
    });
  }
  if (exact && size != packet_bytes) {
    return fail(DecodeError::Malformed, detail, [&] {
      return std::string(std::to_string(size - packet_bytes) + " bytes after the CRC at byte " +
                         std::to_string(packet_bytes));
    });
  }
  const uint32_t want = load<uint32_t>(p + kHeaderBytes + h.payload_bytes);
  if (crc32(p, kHeaderBytes + h.payload_bytes) != want) {
    return fail(DecodeError::Checksum, detail, [&] {
      return std::string("byte " + std::to_string(kHeaderBytes + h.payload_bytes) + ": CRC-32 mismatch");
    });
  }
  const unsigned char* payload = p + kHeaderBytes;
  auto count_must_be = [&](size_t record_bytes) {
    return static_cast<uint64_t>(h.record_count) * record_bytes == h.payload_bytes;
  };
  switch (kind) {
    case static_cast<uint16_t>(PacketKind::Measurements):
      if (!count_must_be(kRangeRecordBytes)) {
        return fail(DecodeError::Malformed, detail,
                    [&] { return std::string("byte 16: record count does not match the payload length"); });
      }
      for (size_t i = 0; i < h.record_count; ++i) {
        const unsigned char* r = payload + i * kRangeRecordBytes;
        const size_t at = kHeaderBytes + i * kRangeRecordBytes;
        if (!std::isfinite(load<double>(r)) || !std::isfinite(load<double>(r + 8)) ||
            !std::isfinite(load<double>(r + 16))) {
          return fail(DecodeError::Malformed, detail, [&] {
            return std::string("byte " + std::to_string(at) + ": record " + std::to_string(i) +
                               " has a non-finite value");
          });
        }
        if ((load<uint32_t>(r + 32) & ~kKnownRangeFlags) != 0 || load<uint32_t>(r + 36) != 0) {
          return fail(DecodeError::Malformed, detail, [&] {
            return std::string("byte " + std::to_string(at + 32) + ": record " + std::to_string(i) +
                               " has unknown flags or reserved bits");
          });
        }
      }
      break;
    case static_cast<uint16_t>(PacketKind::Truth):
      if (!count_must_be(kTruthRecordBytes)) {
        return fail(DecodeError::Malformed, detail,
                    [&] { return std::string("byte 16: record count does not match the payload length"); });
      }
      for (size_t i = 0; i < h.record_count; ++i) {
        const unsigned char* r = payload + i * kTruthRecordBytes;
        if (!std::isfinite(load<double>(r)) || !std::isfinite(load<double>(r + 16)) ||
            !std::isfinite(load<double>(r + 24)) || !std::isfinite(load<double>(r + 32)) ||
            load<uint32_t>(r + 12) != 0) {
          return fail(DecodeError::Malformed, detail, [&] {
            return std::string("byte " + std::to_string(kHeaderBytes + i * kTruthRecordBytes) + ": truth record " +
                               std::to_string(i) + " is invalid");
          });
        }
      }
      break;
    case static_cast<uint16_t>(PacketKind::Clock):
      if (h.record_count != 1 || h.payload_bytes != kClockRecordBytes) {
        return fail(DecodeError::Malformed, detail,
                    [&] { return std::string("byte 16: a clock packet holds exactly one 24-byte record"); });
      }
      for (int k = 0; k < 3; ++k) {
        if (!std::isfinite(load<double>(payload + 8 * k))) {
          return fail(DecodeError::Malformed, detail, [&] {
            return std::string("byte " + std::to_string(kHeaderBytes + 8 * k) + ": non-finite clock value");
          });
        }
      }
      break;
    case static_cast<uint16_t>(PacketKind::Rig):
      if (h.record_count != 0 || h.payload_bytes == 0 || std::memchr(payload, 0, h.payload_bytes) != nullptr) {
        return fail(DecodeError::Malformed, detail,
                    [&] { return std::string("a rig packet holds JSON text: count 0, no NUL byte"); });
      }
      break;
    default:
      return fail(DecodeError::Malformed, detail,
                  [&] { return std::string("byte 6: unknown packet kind " + std::to_string(kind)); });
  }
  h.kind = static_cast<PacketKind>(kind);
  if (out) {
    out->header = h;
    out->payload = payload;
    out->packet_bytes = packet_bytes;
  }
  return DecodeError::None;
}

RangeMeasurement range_record(const PacketView& p, size_t index) {
  const unsigned char* r = p.payload + index * kRangeRecordBytes;
  RangeMeasurement m;
  m.time = load<double>(r);
  m.range = load<double>(r + 8);
  m.sigma = load<double>(r + 16);
  m.from = load<uint32_t>(r + 24);
  m.to = load<uint32_t>(r + 28);
  m.flags = load<uint32_t>(r + 32);
  return m;
}

TruthRecord truth_record(const PacketView& p, size_t index) {
  const unsigned char* r = p.payload + index * kTruthRecordBytes;
  TruthRecord t;
  t.time = load<double>(r);
  t.transceiver = load<uint32_t>(r + 8);
  t.position = Vec3(load<double>(r + 16), load<double>(r + 24), load<double>(r + 32));
  return t;
}

ClockInfo clock_record(const PacketView& p) {
  return {load<double>(p.payload), load<double>(p.payload + 8), load<double>(p.payload + 16)};
}

std::string rig_text(const PacketView& p) {
  return std::string(reinterpret_cast<const char*>(p.payload), p.header.payload_bytes);
}

void encode_ranges(uint32_t sender, uint32_t sequence, const RangeMeasurement* records, size_t count,
                   std::vector<unsigned char>* out) {
  const size_t payload = count * kRangeRecordBytes;
  unsigned char* p = grow(out, payload);
  write_header(p, PacketKind::Measurements, sender, sequence, static_cast<uint32_t>(count),
               static_cast<uint32_t>(payload));
  for (size_t i = 0; i < count; ++i) write_range(p + kHeaderBytes + i * kRangeRecordBytes, records[i]);
  finish(p, payload);
}

size_t encode_ranges_into(uint32_t sender, uint32_t sequence, const RangeMeasurement* records,
                          size_t count, unsigned char* buffer, size_t capacity) {
  const size_t payload = count * kRangeRecordBytes;
  if (capacity < kPacketOverhead + payload) return 0;
  write_header(buffer, PacketKind::Measurements, sender, sequence, static_cast<uint32_t>(count),
               static_cast<uint32_t>(payload));
  for (size_t i = 0; i < count; ++i) write_range(buffer + kHeaderBytes + i * kRangeRecordBytes, records[i]);
  finish(buffer, payload);
  return kPacketOverhead + payload;
}

void encode_truth(uint32_t sender, uint32_t sequence, const TruthRecord* records, size_t count,
                  std::vector<unsigned char>* out) {
  const size_t payload = count * kTruthRecordBytes;
  unsigned char* p = grow(out, payload);
  write_header(p, PacketKind::Truth, sender, sequence, static_cast<uint32_t>(count),
               static_cast<uint32_t>(payload));
  for (size_t i = 0; i < count; ++i) {
    unsigned char* r = p + kHeaderBytes + i * kTruthRecordBytes;
    store<double>(r, records[i].time);
    store<uint32_t>(r + 8, records[i].transceiver);
    store<uint32_t>(r + 12, 0u);
    for (int a = 0; a < 3; ++a) store<double>(r + 16 + 8 * a, records[i].position(a));
  }
  finish(p, payload);
}

void encode_clock(uint32_t sender, uint32_t sequence, const ClockInfo& clock,
                  std::vector<unsigned char>* out) {
  unsigned char* p = grow(out, kClockRecordBytes);
  write_header(p, PacketKind::Clock, sender, sequence, 1u, static_cast<uint32_t>(kClockRecordBytes));
  store<double>(p + kHeaderBytes, clock.sender_time);
  store<double>(p + kHeaderBytes + 8, clock.offset);
  store<double>(p + kHeaderBytes + 16, clock.rate_ppm);
  finish(p, kClockRecordBytes);
}

void encode_rig(uint32_t sender, uint32_t sequence, const std::string& rig_json,
                std::vector<unsigned char>* out) {
  unsigned char* p = grow(out, rig_json.size());
  write_header(p, PacketKind::Rig, sender, sequence, 0u, static_cast<uint32_t>(rig_json.size()));
  std::memcpy(p + kHeaderBytes, rig_json.data(), rig_json.size());
  finish(p, rig_json.size());
}

}  // namespace comocap::io
