// RGBA8 images and the ID pass as the renderer returns them (top row first), PNG in and out through
// stb, and the comparison used by the golden-image tests.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace comocap::render {

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // width * height * 4, top row first
  const uint8_t* pixel(int x, int y) const { return &rgba[(static_cast<size_t>(y) * width + x) * 4]; }
};

// The ID pass: 0 for background and floor; for avatars (instance index + 1) << 16 | (node + 1).
struct IdImage {
  int width = 0, height = 0;
  std::vector<uint32_t> ids;  // top row first
  uint32_t at(int x, int y) const { return ids[static_cast<size_t>(y) * width + x]; }
};

inline constexpr uint32_t make_object_id(int instance, int node) {
  return (static_cast<uint32_t>(instance + 1) << 16) | static_cast<uint32_t>(node + 1);
}
inline constexpr uint32_t kOverlayIdBase = 0xFFFF0000u;  // overlays: kOverlayIdBase | kind

// Decodes PNG/JPEG/... bytes to RGBA8. `what` names the source in the error. COMOCAP_ERROR_IMAGE
// when the bytes do not decode.
Status decode_image(const uint8_t* bytes, size_t size, const std::string& what, Image* out);
Status read_png(const std::string& path, Image* out);
// COMOCAP_ERROR_IMAGE when the image is empty or inconsistent, or the file cannot be written.
Status write_png(const std::string& path, const Image& image);

struct ImageDifference {
  bool same_size = false;
  int max_channel_difference = 0;   // largest |a - b| over all pixels and channels
  size_t pixels_over_threshold = 0; // pixels with any channel differing by more than the threshold
};
ImageDifference compare_images(const Image& a, const Image& b, int channel_threshold);
// |a - b| per channel, amplified 4x so that small differences show; opaque.
void difference_image(const Image& a, const Image& b, Image* out);

// Frames laid out in `columns` columns, each scaled (box filter) to `cell_width` pixels wide.
Status contact_sheet(const std::vector<Image>& frames, int columns, int cell_width, Image* out);

}  // namespace comocap::render
