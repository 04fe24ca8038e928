// The comocap wire format (docs/wire-format.md): one little-endian framing for datagrams and for the
// chunks of a recording file.
//
//   packet = header (24 bytes) | payload (payload_bytes) | CRC-32 of header and payload (4 bytes)
//
// Packet kinds: measurements (40-byte range records), rig (the rig as JSON, so a recording is
// self-contained), clock (the sender's clock information) and truth (true positions, for replay
// error). Decoding never allocates and never trusts a length it has not checked.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "core/types.hpp"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the wire codec loads little-endian fields with memcpy: port it before using a big-endian host"
#endif

namespace comocap::io {

inline constexpr uint32_t kMagic = 0x50434D43u;  // the bytes "CMCP"
inline constexpr uint16_t kFormatVersion = 1;
inline constexpr size_t kHeaderBytes = 24;
inline constexpr size_t kCrcBytes = 4;
inline constexpr size_t kPacketOverhead = kHeaderBytes + kCrcBytes;
inline constexpr size_t kRangeRecordBytes = 40;
inline constexpr size_t kTruthRecordBytes = 40;
inline constexpr size_t kClockRecordBytes = 24;
// The largest UDP payload over IPv4; a datagram longer than this is refused as oversized.
inline constexpr size_t kMaxDatagramBytes = 65507;
inline constexpr size_t kMaxRecordsPerDatagram = (kMaxDatagramBytes - kPacketOverhead) / kRangeRecordBytes;
// Recording chunks may be larger than a datagram.
inline constexpr size_t kMaxChunkBytes = 16u << 20;
// Flags the format defines; any other bit set makes a record malformed.
inline constexpr uint32_t kKnownRangeFlags = kRangeFlagNlosSuspected;

enum class PacketKind : uint16_t { Measurements = 1, Rig = 2, Clock = 3, Truth = 4 };

struct PacketHeader {
  uint32_t magic = kMagic;
  uint16_t version = kFormatVersion;
  PacketKind kind = PacketKind::Measurements;
  uint32_t sender = 0;
  uint32_t sequence = 0;
  uint32_t record_count = 0;
  uint32_t payload_bytes = 0;
};

// What a sender says about its clock: its own reading when it sent the packet and the offset that
// maps its timestamps onto the tracker clock (tracker = sender + offset), with the rate error.
struct ClockInfo {
  double sender_time = 0.0;  // s
  double offset = 0.0;       // s
  double rate_ppm = 0.0;
};

// A true position (simulations and instrumented sessions), for error against truth on replay.
struct TruthRecord {
  double time = 0.0;
  uint32_t transceiver = 0;
  Vec3 position = Vec3::Zero();
};

// Why a packet was refused. `code` is the comocap_result the C API reports.
enum class DecodeError {
  None = 0,
  Truncated,      // shorter than its header or than the lengths it declares
  Oversized,      // longer than the limit for its medium
  Magic,          // not a comocap packet
  Version,        // a format version this library cannot read
  Checksum,       // CRC mismatch
  Malformed,      // inconsistent lengths, unknown kind, non-finite values, unknown flags, ...
};
// The number of DecodeError values (None included), for tables indexed by the error.
inline constexpr size_t kDecodeErrorCount = static_cast<size_t>(DecodeError::Malformed) + 1;
const char* decode_error_name(DecodeError e);
comocap_result decode_error_code(DecodeError e);

// A checked view of one packet's bytes (no copy); valid while the bytes are.
struct PacketView {
  PacketHeader header;
  const unsigned char* payload = nullptr;
  size_t packet_bytes = 0;  // header + payload + CRC
};

// Checks framing, lengths, magic, version and CRC, then the records' contents for the kinds whose
// records have fixed meaning. `limit` is the largest packet accepted (kMaxDatagramBytes for
// datagrams, kMaxChunkBytes for file chunks). Trailing bytes after the packet are refused when
// `exact` (datagrams), allowed otherwise (a file holds packets back to back).
// On failure `detail` (if given) says what and at which byte offset.
DecodeError decode_packet(const void* data, size_t size, size_t limit, bool exact, PacketView* out,
                          std::string* detail = nullptr);

// Record accessors of a checked measurement / truth / clock packet (index < record_count).
RangeMeasurement range_record(const PacketView& p, size_t index);
TruthRecord truth_record(const PacketView& p, size_t index);
ClockInfo clock_record(const PacketView& p);
// The rig JSON text of a rig packet.
std::string rig_text(const PacketView& p);

// Encoders: append one whole packet (header, payload, CRC) to `out`. `out` keeps its capacity, so
// a reused buffer does not allocate once it is large enough.
void encode_ranges(uint32_t sender, uint32_t sequence, const RangeMeasurement* records, size_t count,
                   std::vector<unsigned char>* out);
void encode_truth(uint32_t sender, uint32_t sequence, const TruthRecord* records, size_t count,
                  std::vector<unsigned char>* out);
void encode_clock(uint32_t sender, uint32_t sequence, const ClockInfo& clock,
                  std::vector<unsigned char>* out);
void encode_rig(uint32_t sender, uint32_t sequence, const std::string& rig_json,
                std::vector<unsigned char>* out);
// Into a fixed buffer: returns the packet size, or 0 when `capacity` is too small.
size_t encode_ranges_into(uint32_t sender, uint32_t sequence, const RangeMeasurement* records,
                          size_t count, unsigned char* buffer, size_t capacity);

}  // namespace comocap::io
