// Comparison with the golden images in tests/golden/.
//
// Tolerance (stated, per image): a pixel "differs" when any channel differs by more than
// kChannelThreshold; at most kMaxDifferingFraction of the pixels may differ. On the machine that
// made the goldens the images match exactly; the slack is for other llvmpipe builds and CPUs.
// A failure writes <build>/golden-failures/<name>.actual.png and <name>.diff.png.
// Re-baselining is two steps (scripts/rebaseline-golden.sh): COMOCAP_REBASELINE_GOLDEN=1 writes
// candidates with a golden | actual | difference review image and the comparison, and never
// touches tests/golden/; `--accept NAME` then copies a reviewed candidate over its golden.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "render/image.hpp"

namespace comocap::render::testing {

inline constexpr int kChannelThreshold = 24;
inline constexpr double kMaxDifferingFraction = 0.002;

// Side by side for review: golden | actual | 4x difference (the golden missing: actual alone).
inline Image review_image(const Image& expected, const Image& actual) {
  std::vector<const Image*> panels;
  Image diff;
  if (expected.width > 0) panels.push_back(&expected);
  panels.push_back(&actual);
  if (expected.width == actual.width && expected.height == actual.height && expected.width > 0) {
    difference_image(actual, expected, &diff);
    panels.push_back(&diff);
  }
  Image out;
  out.height = 0;
  for (const Image* p : panels) {
    out.width += p->width;
    out.height = std::max(out.height, p->height);
  }
  out.rgba.assign(static_cast<size_t>(out.width) * out.height * 4, 0);
  int x0 = 0;
  for (const Image* p : panels) {
    for (int y = 0; y < p->height; ++y)
      std::copy_n(p->pixel(0, y), static_cast<size_t>(p->width) * 4,
                  &out.rgba[(static_cast<size_t>(y) * out.width + x0) * 4]);
    x0 += p->width;
  }
  return out;
}

inline void expect_matches_golden(const Image& actual, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path golden = fs::path(COMOCAP_SOURCE_DIR) / "tests" / "golden" / (name + ".png");
  const char* rebaseline = std::getenv("COMOCAP_REBASELINE_GOLDEN");
  if (rebaseline && std::string(rebaseline) == "1") {
    // Never overwrites: the candidate, a review image and the comparison go to
    // <build>/golden-candidates/; scripts/rebaseline-golden.sh --accept copies a reviewed one.
    const fs::path dir = fs::path(COMOCAP_BINARY_DIR) / "golden-candidates";
    fs::create_directories(dir);
    Image old_golden;
    const bool had = read_png(golden.string(), &old_golden).is_ok();
    std::string verdict = "new (no golden yet)";
    if (had) {
      const ImageDifference d = compare_images(actual, old_golden, kChannelThreshold);
      const size_t allowed = static_cast<size_t>(kMaxDifferingFraction * actual.width * actual.height);
      verdict = std::string(d.same_size ? "" : "size differs; ") + std::to_string(d.pixels_over_threshold) +
                " pixels differ by more than " + std::to_string(kChannelThreshold) + " (allowed " +
                std::to_string(allowed) + "), largest channel difference " +
                std::to_string(d.max_channel_difference) +
                (d.same_size && d.pixels_over_threshold <= allowed ? ": within tolerance" : ": OUTSIDE tolerance");
    }
    ASSERT_TRUE(write_png((dir / (name + ".png")).string(), actual).is_ok());
    ASSERT_TRUE(write_png((dir / (name + ".review.png")).string(), review_image(old_golden, actual)).is_ok());
    FILE* f = std::fopen((dir / (name + ".txt")).c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fprintf(f, "%s\n", verdict.c_str());
    std::fclose(f);
    std::printf("candidate %s: %s; review %s\n", name.c_str(), verdict.c_str(),
                (dir / (name + ".review.png")).c_str());
    return;
  }
  Image expected;
  const Status read = read_png(golden.string(), &expected);
  const fs::path failures = fs::path(COMOCAP_BINARY_DIR) / "golden-failures";
  auto keep_evidence = [&] {
    fs::create_directories(failures);
    (void)write_png((failures / (name + ".actual.png")).string(), actual);
    if (expected.width > 0) {
      Image diff;
      difference_image(actual, expected, &diff);
      (void)write_png((failures / (name + ".diff.png")).string(), diff);
    }
  };
  if (!read) {
    keep_evidence();
    FAIL() << read.message() << " (run scripts/rebaseline-golden.sh to create it)";
  }
  const ImageDifference d = compare_images(actual, expected, kChannelThreshold);
  const size_t allowed = static_cast<size_t>(kMaxDifferingFraction * actual.width * actual.height);
  if (!d.same_size || d.pixels_over_threshold > allowed) {
    keep_evidence();
    FAIL() << name << ": " << (d.same_size ? "" : "size differs; ") << d.pixels_over_threshold
           << " pixels differ by more than " << kChannelThreshold << " (allowed " << allowed
           << "), largest channel difference " << d.max_channel_difference << "; see " << failures.string();
  }
}

}  // namespace comocap::render::testing
