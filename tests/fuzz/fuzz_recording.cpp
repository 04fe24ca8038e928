// libFuzzer target: the recording reader (chunk framing, resynchronisation after corruption, rig
// JSON). Fuzz builds compile the whole library with coverage instrumentation (COMOCAP_FUZZ).
#include <cstdint>
#include <cstdlib>

#include "io/crc32.hpp"
#include "io/recording.hpp"
#include "io/wire.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace comocap::io;
  Recording rec;
  const comocap::Status s = parse_recording(data, size, "fuzz", &rec);
  if (!s) {
    if (s.message().find("fuzz") == std::string::npos) std::abort();  // errors name the file
    return 0;
  }
  if (!rec.has_rig || rec.skipped_bytes > size || rec.bytes != size) std::abort();
  size_t chunk_bytes = 0;
  for (const auto& c : rec.chunks) chunk_bytes += kPacketOverhead + c.ranges.size() * kRangeRecordBytes;
  if (chunk_bytes + rec.skipped_bytes > size) std::abort();
  return 0;
}
