// `comocap render --recording`: a recording written by `comocap sim --record` is tracked,
// retargeted and drawn like the same scene simulated in process, and bad recordings are refused
// with exit code 2 and a message that says what is wrong.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "render/image.hpp"

namespace comocap::render {
namespace {

const std::string kTool = COMOCAP_BINARY_DIR "/bin/comocap";
const std::string kAvatars = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars/human-male.glb," +
                             COMOCAP_SAMPLE_DATA_DIR + "/avatars/cryptovoxels_vrm0.vrm";

struct ToolRun {
  int code;
  std::string err;
};

std::string work_dir() { return ::testing::TempDir() + "/comocap_render_cli"; }

ToolRun run(const std::string& args) {
  const std::string err_path = work_dir() + "/stderr.txt";
  const std::string cmd = kTool + " " + args + " > /dev/null 2> " + err_path;
  const int status = std::system(cmd.c_str());
  std::ifstream in(err_path);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

class RenderCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::filesystem::create_directories(work_dir());
    if (!std::ifstream(kTool).good()) return;
    // The CMU handshake (the simulator's defaults: room4, 2 mm, 120 Hz), and a 1 s cut of it.
    full_ = run("sim --record " + work_dir() + "/handshake.rec");
    short_ = run("sim --duration 1 --record " + work_dir() + "/short.rec");
  }
  void SetUp() override {
    if (!std::ifstream(kTool).good()) GTEST_SKIP() << "build the comocap_tool target first";
    ASSERT_EQ(full_.code, 0) << full_.err;
    ASSERT_EQ(short_.code, 0) << short_.err;
  }
  static ToolRun full_, short_;
};
ToolRun RenderCli::full_, RenderCli::short_;

TEST_F(RenderCli, RecordingIsDrawnLikeTheSimulatedScene) {
  const std::string common = " --avatar " + kAvatars + " --frames 150:150 --camera side --size 256x256 --out ";
  const ToolRun rec = run("render --recording " + work_dir() + "/handshake.rec" + common + work_dir() + "/from_recording");
  ASSERT_EQ(rec.code, 0) << rec.err;
  const ToolRun sim = run("render --scenario handshake" + common + work_dir() + "/from_scenario");
  ASSERT_EQ(sim.code, 0) << sim.err;
  Image a, b;
  ASSERT_TRUE(read_png(work_dir() + "/from_recording/frame_00150.png", &a).is_ok());
  ASSERT_TRUE(read_png(work_dir() + "/from_scenario/frame_00150.png", &b).is_ok());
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
  const std::string out = " --out " + work_dir() + "/refused";
  ToolRun r = run("render --recording " + work_dir() + "/handshake.rec --avatar " +
                  std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars/human-male.glb" + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("2 users"), std::string::npos) << r.err;

  r = run("render --recording " + work_dir() + "/short.rec --avatar " + kAvatars + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("calibrating"), std::string::npos) << r.err;

  const std::string garbage = work_dir() + "/garbage.rec";
  std::ofstream(garbage) << "not a recording at all";
  r = run("render --recording " + garbage + " --avatar " + kAvatars + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("garbage.rec"), std::string::npos) << r.err;

  r = run("render --recording " + work_dir() + "/handshake.rec --scenario handshake --avatar " + kAvatars + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("exactly one"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace comocap::render
