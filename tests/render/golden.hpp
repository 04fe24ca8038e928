// Comparison with the golden images in tests/golden/.
//
// Tolerance (stated, per image): a pixel "differs" when any channel differs by more than
// kChannelThreshold; at most kMaxDifferingFraction of the pixels may differ. On the machine that
// made the goldens the images match exactly; the slack is for other llvmpipe builds and CPUs.
// A failure writes <build>/golden-failures/<name>.actual.png and <name>.diff.png.
// scripts/rebaseline-golden.sh rewrites the goldens on purpose (COMOCAP_REBASELINE_GOLDEN=1).
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "render/image.hpp"

namespace comocap::render::testing {

inline constexpr int kChannelThreshold = 24;
inline constexpr double kMaxDifferingFraction = 0.002;

inline void expect_matches_golden(const Image& actual, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path golden = fs::path(COMOCAP_SOURCE_DIR) / "tests" / "golden" / (name + ".png");
  const char* rebaseline = std::getenv("COMOCAP_REBASELINE_GOLDEN");
  if (rebaseline && std::string(rebaseline) == "1") {
    const Status s = write_png(golden.string(), actual);
    ASSERT_TRUE(s.is_ok()) << s.message();
    std::printf("re-baselined %s\n", golden.c_str());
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
