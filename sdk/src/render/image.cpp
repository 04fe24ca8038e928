#include "render/image.hpp"

#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iterator>

namespace comocap::render {

Status decode_image(const uint8_t* bytes, size_t size, const std::string& what, Image* out) {
  if (out == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "decode_image: out is NULL");
  if (bytes == nullptr || size == 0) return Status(COMOCAP_ERROR_IMAGE, what + ": no image bytes");
  if (size > static_cast<size_t>(INT32_MAX)) return Status(COMOCAP_ERROR_IMAGE, what + ": image larger than 2 GB");
  int w = 0, h = 0, channels = 0;
  stbi_uc* pixels = stbi_load_from_memory(bytes, static_cast<int>(size), &w, &h, &channels, 4);
  if (pixels == nullptr) {
    const char* why = stbi_failure_reason();
    return Status(COMOCAP_ERROR_IMAGE, what + ": cannot decode the image (" + std::to_string(size) +
                                           " bytes): " + (why ? why : "unknown format"));
  }
  out->width = w, out->height = h;
  out->rgba.assign(pixels, pixels + static_cast<size_t>(w) * h * 4);
  stbi_image_free(pixels);
  return Status::ok();
}

Status read_png(const std::string& path, Image* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(COMOCAP_ERROR_FILE_IO, path + ": cannot open");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return decode_image(bytes.data(), bytes.size(), path, out);
}

Status write_png(const std::string& path, const Image& image) {
  if (image.width < 1 || image.height < 1 ||
      image.rgba.size() != static_cast<size_t>(image.width) * image.height * 4)
    return Status(COMOCAP_ERROR_IMAGE, path + ": image of " + std::to_string(image.width) + "x" +
                                           std::to_string(image.height) + " with " +
                                           std::to_string(image.rgba.size()) + " bytes is inconsistent");
  if (!stbi_write_png(path.c_str(), image.width, image.height, 4, image.rgba.data(), image.width * 4))
    return Status(COMOCAP_ERROR_IMAGE, path + ": cannot write the PNG");
  return Status::ok();
}

ImageDifference compare_images(const Image& a, const Image& b, int channel_threshold) {
  ImageDifference d;
  d.same_size = a.width == b.width && a.height == b.height && a.rgba.size() == b.rgba.size();
  if (!d.same_size) return d;
  for (size_t p = 0; p < a.rgba.size(); p += 4) {
    int worst = 0;
    for (int c = 0; c < 4; ++c) worst = std::max(worst, std::abs(int(a.rgba[p + c]) - int(b.rgba[p + c])));
    d.max_channel_difference = std::max(d.max_channel_difference, worst);
    if (worst > channel_threshold) ++d.pixels_over_threshold;
  }
  return d;
}

void difference_image(const Image& a, const Image& b, Image* out) {
  out->width = std::max(a.width, b.width), out->height = std::max(a.height, b.height);
  out->rgba.assign(static_cast<size_t>(out->width) * out->height * 4, 0);
  for (int y = 0; y < out->height; ++y)
    for (int x = 0; x < out->width; ++x) {
      uint8_t* o = &out->rgba[(static_cast<size_t>(y) * out->width + x) * 4];
      o[3] = 255;
      const bool in_a = x < a.width && y < a.height, in_b = x < b.width && y < b.height;
      if (!in_a || !in_b) {  // outside one of them: mark magenta
        o[0] = 255, o[2] = 255;
        continue;
      }
      const uint8_t* pa = a.pixel(x, y);
      const uint8_t* pb = b.pixel(x, y);
      for (int c = 0; c < 3; ++c) o[c] = static_cast<uint8_t>(std::min(255, 4 * std::abs(int(pa[c]) - int(pb[c]))));
    }
}

Status contact_sheet(const std::vector<Image>& frames, int columns, int cell_width, Image* out) {
  if (frames.empty() || columns < 1 || cell_width < 1)
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "contact sheet: no frames, columns or cell width");
  const Image& first = frames.front();
  for (const Image& f : frames)
    if (f.width != first.width || f.height != first.height || f.width < 1)
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "contact sheet: frames differ in size");
  const int cell_height = std::max(1, first.height * cell_width / first.width);
  const int cols = std::min<int>(columns, static_cast<int>(frames.size()));
  const int rows = (static_cast<int>(frames.size()) + cols - 1) / cols;
  out->width = cols * cell_width, out->height = rows * cell_height;
  out->rgba.assign(static_cast<size_t>(out->width) * out->height * 4, 32);
  for (size_t i = 0; i < frames.size(); ++i) {
    const int ox = static_cast<int>(i % cols) * cell_width, oy = static_cast<int>(i / cols) * cell_height;
    const Image& f = frames[i];
    for (int y = 0; y < cell_height; ++y)
      for (int x = 0; x < cell_width; ++x) {
        // Box filter over the source pixels this cell covers.
        const int x0 = x * f.width / cell_width, x1 = std::max(x0 + 1, (x + 1) * f.width / cell_width);
        const int y0 = y * f.height / cell_height, y1 = std::max(y0 + 1, (y + 1) * f.height / cell_height);
        int sum[4] = {0, 0, 0, 0}, n = 0;
        for (int sy = y0; sy < y1; ++sy)
          for (int sx = x0; sx < x1; ++sx, ++n)
            for (int c = 0; c < 4; ++c) sum[c] += f.pixel(sx, sy)[c];
        uint8_t* o = &out->rgba[(static_cast<size_t>(oy + y) * out->width + ox + x) * 4];
        for (int c = 0; c < 4; ++c) o[c] = static_cast<uint8_t>(sum[c] / n);
      }
  }
  return Status::ok();
}

}  // namespace comocap::render
