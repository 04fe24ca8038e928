// PNG in and out, image comparison and contact sheets.
#include "render/image.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace comocap::render {
namespace {

Image gradient(int w, int h) {
  Image im;
  im.width = w, im.height = h;
  im.rgba.resize(static_cast<size_t>(w) * h * 4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = &im.rgba[(static_cast<size_t>(y) * w + x) * 4];
      p[0] = uint8_t(x * 7), p[1] = uint8_t(y * 5), p[2] = uint8_t(x ^ y), p[3] = 255;
    }
  return im;
}

TEST(Image, PngRoundTripIsExact) {
  const std::string path = std::string(COMOCAP_BINARY_DIR) + "/image-test.png";
  const Image a = gradient(37, 23);
  ASSERT_TRUE(write_png(path, a).is_ok());
  Image b;
  ASSERT_TRUE(read_png(path, &b).is_ok());
  EXPECT_EQ(b.width, 37);
  EXPECT_EQ(b.height, 23);
  EXPECT_EQ(a.rgba, b.rgba);
  EXPECT_EQ(b.pixel(3, 2)[0], 21);  // top row first
  EXPECT_EQ(b.pixel(3, 2)[1], 10);
}

TEST(Image, BytesThatDoNotDecodeAreAnImageError) {
  const uint8_t garbage[] = {0x89, 'P', 'N', 'G', 0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  Image out;
  out.width = 5;
  Status s = decode_image(garbage, sizeof(garbage), "texture 3 of x.glb", &out);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_IMAGE);
  EXPECT_NE(s.message().find("texture 3 of x.glb"), std::string::npos) << s.message();
  EXPECT_EQ(out.width, 5);  // unchanged
  EXPECT_EQ(decode_image(nullptr, 0, "empty", &out).code(), COMOCAP_ERROR_IMAGE);
  const std::string path = std::string(COMOCAP_BINARY_DIR) + "/not-a-png.png";
  std::ofstream(path) << "hello";
  EXPECT_EQ(read_png(path, &out).code(), COMOCAP_ERROR_IMAGE);
  EXPECT_EQ(read_png("/nonexistent/x.png", &out).code(), COMOCAP_ERROR_FILE_IO);
}

TEST(Image, InconsistentImagesAreNotWritten) {
  Image bad = gradient(4, 4);
  bad.rgba.pop_back();
  EXPECT_EQ(write_png(std::string(COMOCAP_BINARY_DIR) + "/bad.png", bad).code(), COMOCAP_ERROR_IMAGE);
  EXPECT_EQ(write_png("/nonexistent/dir/x.png", gradient(2, 2)).code(), COMOCAP_ERROR_IMAGE);
}

TEST(Image, ComparisonCountsPixelsOverTheThreshold) {
  const Image a = gradient(10, 10);
  Image b = a;
  b.rgba[0] += 5;             // pixel 0: within a threshold of 8
  b.rgba[4 * 7 + 2] ^= 0x40;  // pixel 7: 64 off
  ImageDifference d = compare_images(a, b, 8);
  EXPECT_TRUE(d.same_size);
  EXPECT_EQ(d.pixels_over_threshold, 1u);
  EXPECT_EQ(d.max_channel_difference, 64);
  EXPECT_FALSE(compare_images(a, gradient(10, 9), 8).same_size);
  Image diff;
  difference_image(a, b, &diff);
  EXPECT_EQ(diff.pixel(7, 0)[2], 255);  // 4 x 64, clamped
  EXPECT_EQ(diff.pixel(1, 0)[0], 0);
}

TEST(Image, ContactSheetTilesScaledFrames) {
  std::vector<Image> frames(5, gradient(40, 20));
  for (auto& f : frames[4].rgba) f = 255;
  Image sheet;
  ASSERT_TRUE(contact_sheet(frames, 3, 20, &sheet).is_ok());
  EXPECT_EQ(sheet.width, 60);
  EXPECT_EQ(sheet.height, 20);  // 2 rows of 10
  EXPECT_EQ(sheet.pixel(25, 15)[0], 255);  // frame 4: second row, second cell
  EXPECT_EQ(contact_sheet({}, 3, 20, &sheet).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  frames[1] = gradient(4, 4);
  EXPECT_EQ(contact_sheet(frames, 3, 20, &sheet).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
}

}  // namespace
}  // namespace comocap::render
