#include "motion/text_file.hpp"

#include <fstream>

namespace comocap::sim {

Status read_text_file(const std::string& path, size_t max_bytes, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {COMOCAP_ERROR_FILE_IO, path + ": cannot open"};
  std::string text;
  // A regular file's size is known: refuse an oversized one before reading it.
  const std::streamoff size = in.seekg(0, std::ios::end) ? static_cast<std::streamoff>(in.tellg()) : -1;
  in.clear();  // a pipe cannot seek: nothing was read, read it from where it is
  if (size >= 0) {
    if (static_cast<unsigned long long>(size) > max_bytes) {
      return {COMOCAP_ERROR_PARSE, path + ": " + std::to_string(size) + " bytes, more than the limit of " +
                                       std::to_string(max_bytes) + " bytes"};
    }
    in.seekg(0, std::ios::beg);
    text.reserve(static_cast<size_t>(size));
  }
  // Read in chunks so that a file without a size (a pipe) is held to the same limit.
  char chunk[1 << 16];
  for (;;) {
    in.read(chunk, sizeof chunk);
    const std::streamsize n = in.gcount();
    if (n > 0) {
      if (text.size() + static_cast<size_t>(n) > max_bytes) {
        return {COMOCAP_ERROR_PARSE, path + ": more than the limit of " + std::to_string(max_bytes) + " bytes"};
      }
      text.append(chunk, static_cast<size_t>(n));
    }
    if (!in) break;
  }
  if (in.bad()) return {COMOCAP_ERROR_FILE_IO, path + ": read error"};
  *out = std::move(text);
  return Status::ok();
}

}  // namespace comocap::sim
