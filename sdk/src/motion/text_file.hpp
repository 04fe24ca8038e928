// Reading the simulator's input files (BVH, trajectory CSV, placement and layout JSON) whole, with
// a stated size limit checked while reading (a FIFO or device has no size to check up front).
#pragma once

#include <cstddef>
#include <string>

#include "core/status.hpp"

namespace comocap::sim {

// FILE_IO if the file cannot be opened or read; PARSE if it holds more than max_bytes (the
// message names the file and the limit). `out` is untouched on error.
Status read_text_file(const std::string& path, size_t max_bytes, std::string* out);

}  // namespace comocap::sim
