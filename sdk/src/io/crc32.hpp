// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF): the
// checksum of every datagram and recording chunk. Slicing-by-8 tables, built once at compile time.
#pragma once

#include <cstddef>
#include <cstdint>

namespace comocap::io {

// CRC of `size` bytes. To continue a running CRC, pass the previous result as `crc`.
uint32_t crc32(const void* data, size_t size, uint32_t crc = 0);

}  // namespace comocap::io
