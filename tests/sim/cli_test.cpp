// The bench commands refuse bad input with exit code 2 and a message naming the file and line.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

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
  // The accuracy against the physical limit. pcrlb is the posterior CRLB of the filter's own PV
  // model (q = 10 and the tracker's prior), every range linearised at the truth: the covariance an
  // efficient EKF with all 22 ranges of a cycle reaches, as comocap and joint use them. The truth
  // of traj_good.csv moves at constant velocity (no acceleration, which the model's q allows for),
  // so their error is expected at or a little below it. The RMS over the 61 scored frames of 4
  // transceivers still varies with the draws: on seeds 1-4 and 6-20, rms / pcrlb was 0.91-1.03
  // (comocap) and 0.88-1.01 (joint), sd 0.035, so the bound is pcrlb + 15 % (about five sd).
  // ms-comocap keeps 17 of the 22 ranges, env-only the 16 to anchors (none of the 6 between body
  // transceivers): with 4 instead of 7 ranges per transceiver the counting estimate is
  // sqrt(7/4) = 1.32 x; on the same seeds they gave 1.00-1.19 and 1.19-1.38 x pcrlb (sd 0.05),
  // bounds 1.35 and 1.5 x. Dropping the ranges between body transceivers from comocap (the env-only
  // figure, 1.22 x on this seed) fails the first bound. Measured on seed 5 (pcrlb 2.735 mm, the
  // same in the Release and the -O1 build): comocap 2.592, joint 2.549, ms-comocap 2.987,
  // env-only 3.333 mm.
  const double pcrlb = j["pcrlb_rms_mm"].get<double>();
  // The posterior bound has the prior and every earlier cycle besides one cycle's ranges: below the
  // snapshot bound (3.135 mm) frame by frame, and no null modes in this geometry.
  EXPECT_EQ(j["crlb_null_modes"].get<int>(), 0);
  EXPECT_LT(pcrlb, j["crlb_rms_mm"].get<double>());
  const std::map<std::string, double> bound = {{"comocap", 1.15}, {"joint", 1.15}, {"ms-comocap", 1.35}, {"env-only", 1.5}};
  for (const auto& [m, k] : bound) EXPECT_LT(j["methods"][m]["rms_mm"].get<double>(), k * pcrlb) << m;
  // env-only uses a subset of joint's ranges: clearly worse (1.28-1.42 x joint on the seeds above).
  EXPECT_GT(j["methods"]["env-only"]["rms_mm"].get<double>(), 1.1 * j["methods"]["joint"]["rms_mm"].get<double>());
  for (const char* m : {"comocap", "ms-comocap", "env-only", "joint"}) {
    const auto& jm = j["methods"][m];
    for (const char* k : {"rms_mm", "shape_rms_mm", "wrist_rms_mm", "rel_wrist_rms_mm_near", "measurements_per_cycle",
                          "nees_mean", "occluded_rms_mm", "occluded_shape_rms_mm", "occluded_rel_wrist_rms_mm_near",
                          "occluded_nees_mean", "occluded_flagged", "headset_occluded_rms_mm",
                          "headset_occluded_shape_rms_mm", "headset_occluded_rel_wrist_rms_mm_near"}) {
      EXPECT_TRUE(jm.contains(k)) << m << "." << k;
    }
  }
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// The shipped LIAS-CUHKSZ run is deterministic, so the figures below are the measured ones
// (docs/paper-experiments.md: ls 0.075, ekf 0.070 = 0.93 x, ekf_rigid 0.061 = 0.82 x) with a
// margin of about 0.02 in the ratios and 0.005 m in the RMS: no run-to-run noise, but builds with
// other compilers or -march (FMA contraction) moved these figures by up to 2 % before.
TEST_F(Cli, UwbDefaultRun) {
  const std::string out = ::testing::TempDir() + "/comocap_cli_uwb.json";
  const ToolRun r = run("bench uwb --json " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = read_json(out);
  for (const char* k : {"ls_rms_m", "ekf_rms_m", "ekf_rigid_rms_m", "ls_rms_3d_m", "bias_handling", "outlier_handling",
                        "quaternion_convention", "rms_kind", "fitted_on", "scored_on", "fitted", "bias_model",
                        "anchor_delay_m", "tag_delay_m", "range_sigma_m"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  // Fitted on the first 10 s, scored on everything after it and nothing else.
  EXPECT_EQ(j["fitted_on"]["start_s"].get<double>(), 0.0);
  EXPECT_EQ(j["fitted_on"]["end_s"].get<double>(), 10.0);
  ASSERT_EQ(j["scored_on"].size(), 1u);
  EXPECT_EQ(j["scored_on"][0]["start_s"].get<double>(), 10.0);
  EXPECT_NEAR(j["scored_on"][0]["end_s"].get<double>(), 129.1, 0.01);
  EXPECT_EQ(j["bias_model"].get<std::string>(), "device");
  EXPECT_EQ(j["bias_parameters"].get<int>(), 10);
  // The convention the calibration segment picks; the equivalent inverse (a flipped body turning
  // about the vertical) is the only other acceptable answer.
  const std::string conv = j["quaternion_convention"].get<std::string>();
  EXPECT_TRUE(conv == "w,x,y,z, half turn about local x" || conv == "w,x,y,z, inverse, half turn about local x") << conv;
  const double ls = j["ls_rms_m"].get<double>(), ekf = j["ekf_rms_m"].get<double>(),
               rigid = j["ekf_rigid_rms_m"].get<double>();
  EXPECT_LT(ls, 0.080);
  EXPECT_LT(ekf, 0.075);
  EXPECT_LT(rigid, 0.066);
  EXPECT_LT(ekf / ls, 0.955);
  EXPECT_LT(rigid / ls, 0.845);
  EXPECT_NEAR(j["ekf_over_ls"].get<double>(), ekf / ls, 1e-12);
  // The calibration removes most of the error: the raw ranges are three times worse for least squares.
  EXPECT_GT(j["uncalibrated"]["ls_rms_m"].get<double>(), 2.5 * ls);
}

// Nothing fitted may depend on the truth outside the calibration segment: the same run with the
// truth after the segment mangled (positions moved 1 m, the quaternion's order rotated) fits the
// same convention, biases and sigma; only the scores change.
TEST_F(Cli, UwbFitsOnlyOnCalibrationSegment) {
  const std::string dir = COMOCAP_SAMPLE_DATA_DIR "/uwb/lias_cuhksz/";
  const std::string truth = ::testing::TempDir() + "/comocap_cli_uwb_truth_mangled.csv";
  {
    std::ifstream in(dir + "motion_capture_dynamic_exp_mid.csv");
    ASSERT_TRUE(in.good());
    std::ofstream o(truth);
    std::string line;
    int mangled = 0;
    while (std::getline(in, line)) {
      // The first range epoch is at 9:37:27.039, so the segment ends at 9:37:37.039; interpolation
      // reads the pose after it, so keep 0.2 s more.
      int h = 0, m = 0;
      double sec = 0;
      const size_t sp = line.find(' ');
      if (sp != std::string::npos && std::sscanf(line.c_str() + sp + 1, "%d:%d:%lf", &h, &m, &sec) == 3 &&
          h * 3600 + m * 60 + sec > 9 * 3600 + 37 * 60 + 37.24) {
        std::vector<std::string> f;
        std::stringstream ss(line);
        std::string cell;
        while (std::getline(ss, cell, ',')) f.push_back(cell);
        ASSERT_EQ(f.size(), 8u) << line;
        line = f[0] + "," + std::to_string(std::stod(f[1]) + 1.0) + "," + f[2] + "," + f[3] + "," + f[5] + "," + f[6] +
               "," + f[7] + "," + f[4];
        ++mangled;
      }
      o << line << "\n";
    }
    ASSERT_GT(mangled, 10000);
  }
  const std::string a = ::testing::TempDir() + "/comocap_cli_uwb_a.json";
  const std::string b = ::testing::TempDir() + "/comocap_cli_uwb_b.json";
  ToolRun r = run("bench uwb --json " + a);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run("bench uwb --json " + b + " --truth " + truth);
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json ja = read_json(a), jb = read_json(b);
  for (const char* k : {"quaternion_convention", "per_link_bias_m", "range_sigma_m", "quaternion_check_calibrated_sigma_m",
                        "anchor_delay_m", "tag_delay_m", "calibration_samples", "fitted_on"}) {
    EXPECT_TRUE(ja.contains(k)) << k;
    EXPECT_EQ(ja[k], jb[k]) << k;
  }
  EXPECT_GT(jb["ls_rms_m"].get<double>(), ja["ls_rms_m"].get<double>() + 0.5);  // the scores do see the change
}

// A calibration segment elsewhere (the robustness line in docs/paper-experiments.md): fitted there,
// scored before and after it.
TEST_F(Cli, UwbCalibrationInTheMiddle) {
  const std::string out = ::testing::TempDir() + "/comocap_cli_uwb_mid.json";
  const ToolRun r = run("bench uwb --json " + out + " --calibration-start-s 60");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = read_json(out);
  EXPECT_EQ(j["fitted_on"]["start_s"].get<double>(), 60.0);
  EXPECT_EQ(j["fitted_on"]["end_s"].get<double>(), 70.0);
  ASSERT_EQ(j["scored_on"].size(), 2u);
  EXPECT_EQ(j["scored_on"][0]["start_s"].get<double>(), 0.0);
  EXPECT_EQ(j["scored_on"][0]["end_s"].get<double>(), 60.0);
  EXPECT_EQ(j["scored_on"][1]["start_s"].get<double>(), 70.0);
  // Three tags over about 119 of the 129 s at about 100 Hz (35,484 with the segment at the start).
  EXPECT_GT(j["scored_tag_epochs"].get<int>(), 35000);
  EXPECT_LT(j["scored_tag_epochs"].get<int>(), 36000);
  // Measured 0.073 / 0.068 / 0.059 m.
  EXPECT_LT(j["ls_rms_m"].get<double>(), 0.078);
  EXPECT_LT(j["ekf_rms_m"].get<double>(), j["ls_rms_m"].get<double>());
  EXPECT_LT(j["ekf_rigid_rms_m"].get<double>(), 0.85 * j["ls_rms_m"].get<double>());
}

}  // namespace
