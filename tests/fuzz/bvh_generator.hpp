// Builds BVH text from arbitrary bytes, for the structure-aware fuzzer (fuzz_bvh_structure.cpp)
// and for replaying its corpus in the tests. The bytes are a program: each op byte picks an
// action (open a joint, nest or add siblings by the thousand, end site, close, channels, offsets,
// junk), the bytes after it its arguments (a zero byte, as after the input's end, takes the plain choice); then the MOTION header (frame counts and frame times
// from a list of edge values, or from the bytes) and data lines. A few bytes reach deep nesting,
// many siblings, duplicate names, absurd declared counts, odd channel lists and numbers at the
// edges of double parsing. The output is held to kMaxOutput bytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace comocap::fuzz {

class BvhGenerator {
 public:
  static constexpr size_t kMaxOutput = size_t(8) << 20;

  BvhGenerator(const uint8_t* data, size_t size) : p_(data), end_(data + size) {}

  std::string build() {
    out_.reserve(4096);
    if (byte() % 16 != 15) out_ += "HIERARCHY\n";
    out_ += byte() % 16 != 15 ? "ROOT " : "JOINT ";
    open_joint(name(), true);
    while (p_ < end_ && out_.size() < kMaxOutput) {
      const uint8_t op = byte();
      switch (op % 10) {
        case 0: out_ += "JOINT "; open_joint(name(), true); break;
        case 1: {  // a chain of n joints, left open
          const uint32_t n = count();
          for (uint32_t i = 0; i < n && out_.size() < kMaxOutput; ++i) {
            out_ += "JOINT d" + std::to_string(serial_++) + "\n";
            open_joint(std::string(), false);
          }
          break;
        }
        case 2: {  // n leaf siblings, closed
          const uint32_t n = count();
          const bool same = byte() % 8 == 7;  // all one name: duplicates
          for (uint32_t i = 0; i < n && out_.size() < kMaxOutput; ++i) {
            out_ += "JOINT " + (same ? std::string("twin") : "s" + std::to_string(serial_++)) +
                    "\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\n";
          }
          break;
        }
        case 3: out_ += "End Site\n{\nOFFSET " + number() + " " + number() + " " + number() + "\n}\n"; break;
        case 4: close(); break;
        case 5: channels(); break;
        case 6: out_ += "OFFSET " + number() + " " + number() + " " + number() + "\n"; break;
        case 7: out_ += junk() + "\n"; break;
        case 8: out_ += "End Site\n{\n"; ++open_; break;  // possibly left open or given children
        default: goto motion;
      }
    }
  motion:
    const uint8_t closing = byte();
    if (closing % 8 != 7) {
      while (open_ > 0) close();
    }
    if (byte() % 16 != 15) out_ += "MOTION\n";
    const uint8_t form = byte();
    out_ += (form % 16 == 14 ? "Frames " : "Frames: ") + frames() + "\n";
    out_ += (form % 16 == 15 ? "Frame Time " : "Frame Time: ") + frame_time() + "\n";
    const uint32_t lines = count() % 4096;
    for (uint32_t l = 0; l < lines && out_.size() < kMaxOutput; ++l) {
      const int width = static_cast<int>(channels_) + (byte() % 16 == 15 ? static_cast<int>(byte() % 5) - 2 : 0);
      for (int v = 0; v < width && out_.size() < kMaxOutput; ++v) {
        if (v) out_ += byte() % 32 == 31 ? "\t" : " ";
        out_ += byte() % 4 == 3 ? number() : std::to_string(v % 10);
      }
      out_ += byte() % 32 == 31 ? "\r\n" : "\n";
    }
    if (byte() % 8 == 7 && !out_.empty()) out_.resize(out_.size() - 1 - byte() % (out_.size()));  // cut off
    return out_;
  }

 private:
  uint8_t byte() { return p_ < end_ ? *p_++ : 0; }
  uint32_t count() {  // mostly small, sometimes thousands
    const uint8_t scale = byte();
    const uint32_t v = static_cast<uint32_t>(byte()) | static_cast<uint32_t>(byte()) << 8;
    switch (scale % 4) {
      case 0: return v % 8;
      case 1: return v % 300;
      case 2: return v % 5000;
      default: return v + (scale >> 2) * 65536u;  // up to ~4 M
    }
  }
  std::string name() {
    const uint8_t b = byte();
    switch (b % 8) {
      case 0: return "twin";
      case 1: return "{";
      case 2: return "MOTION";
      case 3: return "}";
      case 4: return "Hips";
      default: return "n" + std::to_string(b);
    }
  }
  void open_joint(const std::string& n, bool body) {
    if (!n.empty()) out_ += n + "\n";
    out_ += "{\n";
    ++open_;
    if (body || byte() % 4 == 3) {
      out_ += "OFFSET " + number() + " " + number() + " " + number() + "\n";
      channels();
    } else {
      out_ += "OFFSET 0 1 0\nCHANNELS 1 Zrotation\n";
      ++channels_;
    }
  }
  void close() {
    out_ += "}\n";
    if (open_ > 0) --open_;
  }
  void channels() {
    static const char* const kNames[] = {"Xposition", "Yposition", "Zposition", "Xrotation",
                                         "Yrotation", "Zrotation", "Wrotation", "xrotation"};
    const uint8_t n = byte() % 10;  // 7..9: out of range
    const uint8_t said = byte() % 16 == 15 ? static_cast<uint8_t>(byte() % 10) : n;  // a count that lies
    out_ += "CHANNELS " + (byte() % 32 == 31 ? junk() : std::to_string(said));
    for (uint8_t c = 0; c < n; ++c) {
      const uint8_t b = byte();
      out_ += " ";
      out_ += kNames[b % 32 >= 30 ? 6 + b % 2 : b % 6];
    }
    out_ += "\n";
    channels_ += said;
  }
  std::string number() {
    static const char* const kEdges[] = {"0", "-0", "1", "-1", "1e308", "-1e308", "1e309", "1e-320",
                                         "4.9e-324", "nan", "inf", "-inf", "0x1p3", "+5", "1e", ".",
                                         "-", "00000000000000000000000000000000000000000000000000000000000000000001",
                                         "0.1234567890123456789", "2147483648", "9223372036854775808", "1,5"};
    const uint8_t b = byte();
    if (b % 2 == 0) return std::to_string(b % 100);
    return kEdges[b / 2 % (sizeof kEdges / sizeof kEdges[0])];
  }
  std::string frames() {
    static const char* const kEdges[] = {"0", "1", "2", "3", "-1", "100000000000000", "2147483647",
                                         "2147483648", "4294967296", "9223372036854775807",
                                         "9223372036854775808", "99999999999999999999999", "1000000",
                                         "1000001", "999999", "1e14", "+3", "0x10", "", "3 3"};
    const uint8_t b = byte();
    if (b % 2 == 0) return std::to_string(count());
    return kEdges[b / 2 % (sizeof kEdges / sizeof kEdges[0])];
  }
  std::string frame_time() {
    static const char* const kEdges[] = {"0.0083333", "0", "-0.01", "nan", "inf", "1e-300", "1e300",
                                         "1e-6", "9.9e-7", "60", "60.0001", "4.9e-324", "1e309", "x"};
    const uint8_t b = byte();
    return kEdges[b % (sizeof kEdges / sizeof kEdges[0])];
  }
  std::string junk() {
    static const char* const kWords[] = {"ROOT", "JOINT", "End", "Site", "{", "}", "OFFSET", "CHANNELS",
                                         "MOTION", "HIERARCHY", "Frames:", "\xff\xfe", "\t", ""};
    return kWords[byte() % (sizeof kWords / sizeof kWords[0])];
  }

  const uint8_t* p_;
  const uint8_t* end_;
  std::string out_;
  uint64_t serial_ = 0;
  uint64_t open_ = 0;
  uint64_t channels_ = 0;
};

inline std::string bvh_from_bytes(const uint8_t* data, size_t size) { return BvhGenerator(data, size).build(); }

}  // namespace comocap::fuzz
