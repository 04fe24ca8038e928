// The bench commands refuse bad input with exit code 2 and a message naming the file and line.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <string>

#include "common/run_tool.hpp"

namespace {

using comocap::testing::kTool;
using comocap::testing::ToolRun;
const std::string kData = COMOCAP_TEST_DATA_DIR "/sim/";
const std::string kCmu = COMOCAP_SAMPLE_DATA_DIR "/mocap/cmu/";

ToolRun run(const std::string& args) { return comocap::testing::run_tool(args); }

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::ifstream(kTool).good()) GTEST_SKIP() << "build the comocap_tool target first";
  }
  std::string json() const {
    return " --json " + ::testing::TempDir() + "/comocap_cli_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".json";
  }
};

TEST_F(Cli, BadBvhFilesExitWithCode2) {
  struct Case {
    const char* file;
    const char* where;
  } cases[] = {{"truncated_motion.bvh", ":20:"}, {"unknown_channel.bvh", ":9:"}, {"non_numeric.bvh", ":20:"},
               {"frame_count_more.bvh", ":20:"}, {"frame_count_fewer.bvh", ":20:"}};
  for (const auto& c : cases) {
    const ToolRun r = run("bench paper" + json() + " --mocap " + kData + c.file + " " + kCmu + "19_01.bvh");
    EXPECT_EQ(r.code, 2) << c.file << ": " << r.err;
    EXPECT_NE(r.err.find(std::string(c.file) + c.where), std::string::npos) << r.err;
  }
}

// comocap sim: a BVH declaring 1e14 frames exits with code 2 and the parser's file:line message.
TEST_F(Cli, SimAbsurdFrameCountNamesFileAndLine) {
  const std::string huge = ::testing::TempDir() + "/comocap_cli_huge.bvh";
  {
    std::ofstream f(huge);
    f << "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\n"
         "MOTION\nFrames: 100000000000000\nFrame Time: 0.0083333\n0 0 0\n";
  }
  const ToolRun r = run("sim --mocap " + huge + " " + kCmu + "19_01.bvh --rig-out " + ::testing::TempDir() + "/comocap_cli_huge.json");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(huge + ":8: Frames: 100000000000000 declared"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  std::remove(huge.c_str());
}

TEST_F(Cli, BadCsvPlacementAndLayoutExitWithCode2) {
  ToolRun r = run("bench paper" + json() + " --trajectories " + kData + "traj_missing_sample.csv");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("traj_missing_sample.csv:"), std::string::npos) << r.err;
  r = run("bench paper" + json() + " --placement " + kData + "placement_missing_joint.json");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("placement_missing_joint.json:4:"), std::string::npos) << r.err;
  r = run("bench paper" + json() + " --env " + kData + "layout_bad.json");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("layout_bad.json:2:"), std::string::npos) << r.err;
  r = run("bench paper" + json() + " --trajectories " + kData + "traj_good.csv --wrists foot");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("foot"), std::string::npos) << r.err;
  r = run("bench uwb" + json() + " --ranges " + kData + "traj_good.csv");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("traj_good.csv:1:"), std::string::npos) << r.err;
}

TEST_F(Cli, PaperFromCsvWritesEveryKey) {
  const std::string out = ::testing::TempDir() + "/comocap_cli_paper.json";
  const ToolRun r = run("bench paper --json " + out + " --trajectories " + kData + "traj_good.csv --wrists hand --seed 5");
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* k : {"alignment_shift_m", "frames", "rate_hz", "env_layout", "noise_mm", "seed", "crlb_rms_mm",
                        "pcrlb_rms_mm", "crlb_null_modes", "initialisation"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_EQ(j["frames"].get<int>(), 121);
  EXPECT_EQ(j["seed"].get<int>(), 5);
  EXPECT_EQ(j["alignment_shift_m"].get<double>(), 0.0);
  for (const char* m : {"comocap", "ms-comocap", "env-only", "joint"}) {
    const auto& jm = j["methods"][m];
    for (const char* k : {"rms_mm", "shape_rms_mm", "wrist_rms_mm", "rel_wrist_rms_mm_near", "measurements_per_cycle",
                          "nees_mean", "occluded_rms_mm", "occluded_shape_rms_mm", "occluded_rel_wrist_rms_mm_near",
                          "occluded_nees_mean", "occluded_flagged", "headset_occluded_rms_mm",
                          "headset_occluded_shape_rms_mm", "headset_occluded_rel_wrist_rms_mm_near"}) {
      EXPECT_TRUE(jm.contains(k)) << m << "." << k;
    }
    EXPECT_LT(jm["rms_mm"].get<double>(), 10.0) << m;
  }
}

TEST_F(Cli, UwbDefaultRun) {
  const std::string out = ::testing::TempDir() + "/comocap_cli_uwb.json";
  const ToolRun r = run("bench uwb --json " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* k : {"ls_rms_m", "ekf_rms_m", "ekf_rigid_rms_m", "ls_rms_3d_m", "bias_handling", "outlier_handling",
                        "quaternion_convention", "rms_kind"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_LT(j["ls_rms_m"].get<double>(), 0.2);
  EXPECT_LT(j["ekf_rigid_rms_m"].get<double>(), j["ls_rms_m"].get<double>());
}

}  // namespace
