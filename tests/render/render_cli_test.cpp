// `comocap render --recording`: a recording written by `comocap sim --record` is tracked,
// retargeted and drawn like the same scene simulated in process, and bad recordings are refused
// with exit code 2 and a message that says what is wrong.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/run_tool.hpp"
#include "render/image.hpp"

namespace comocap::render {
namespace {

using comocap::testing::run_tool;
using comocap::testing::test_dir;
using comocap::testing::ToolRun;

const std::string kAvatars = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars/human-male.glb," +
                             COMOCAP_SAMPLE_DATA_DIR + "/avatars/cryptovoxels_vrm0.vrm";

class RenderCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!comocap::testing::tool_built()) GTEST_SKIP() << "build the comocap_tool target first";
    dir_ = test_dir();
    std::filesystem::create_directories(dir_);
  }
  // The CMU handshake with the simulator's defaults (room4, 2 mm, 120 Hz), or its first seconds.
  std::string record(const std::string& name, const std::string& options = "") {
    const std::string path = dir_ + "/" + name;
    const ToolRun r = run_tool("sim " + options + " --record " + path);
    EXPECT_EQ(r.code, 0) << r.err;
    return path;
  }
  std::string dir_;
};

TEST_F(RenderCli, RecordingIsDrawnLikeTheSimulatedScene) {
  const std::string recording = record("handshake.rec");
  const std::string common = " --avatar " + kAvatars + " --frames 150:150 --camera side --size 256x256 --out ";
  const ToolRun rec = run_tool("render --recording " + recording + common + dir_ + "/from_recording");
  ASSERT_EQ(rec.code, 0) << rec.err;
  const ToolRun sim = run_tool("render --scenario handshake" + common + dir_ + "/from_scenario");
  ASSERT_EQ(sim.code, 0) << sim.err;
  Image a, b;
  ASSERT_TRUE(read_png(dir_ + "/from_recording/frame_00150.png", &a).is_ok());
  ASSERT_TRUE(read_png(dir_ + "/from_scenario/frame_00150.png", &b).is_ok());
  // Same motion, rig and filter; only the range noise draws differ (the recording's seed against
  // the scenario's), so the avatars' outlines may move by a pixel. Tolerance: at most 2 % of the
  // pixels differ by more than 48 in a channel. Here the two differed in 0.7 %, and the
  // scenario's frame 120 (a quarter second earlier) from its frame 150 in 10.7 %.
  const ImageDifference d = compare_images(a, b, 48);
  ASSERT_TRUE(d.same_size);
  const double fraction = static_cast<double>(d.pixels_over_threshold) / (256.0 * 256.0);
  EXPECT_LT(fraction, 0.02) << "recording and scenario frames differ in " << 100.0 * fraction << " % of the pixels";
}

TEST_F(RenderCli, BadRecordingsAreRefusedWithTheReason) {
  const std::string out = " --out " + dir_ + "/refused";
  const std::string recording = record("handshake.rec", "--duration 2");
  ToolRun r = run_tool("render --recording " + recording + " --avatar " + std::string(COMOCAP_SAMPLE_DATA_DIR) +
                       "/avatars/human-male.glb" + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("2 users"), std::string::npos) << r.err;

  r = run_tool("render --recording " + record("short.rec", "--duration 1") + " --avatar " + kAvatars + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("calibrating"), std::string::npos) << r.err;

  const std::string garbage = dir_ + "/garbage.rec";
  std::ofstream(garbage) << "not a recording at all";
  r = run_tool("render --recording " + garbage + " --avatar " + kAvatars + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("garbage.rec"), std::string::npos) << r.err;

  r = run_tool("render --recording " + recording + " --scenario handshake --avatar " + kAvatars + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("exactly one"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/refused")) << "a refused command writes nothing";
}

}  // namespace
}  // namespace comocap::render
