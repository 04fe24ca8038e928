#include "sim/bvh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace comocap::sim {
namespace {

const std::string kData = COMOCAP_TEST_DATA_DIR "/sim/";
const std::string kCmu = COMOCAP_SAMPLE_DATA_DIR "/mocap/cmu/";

TEST(Bvh, SmallFileStructure) {
  BvhClip clip;
  ASSERT_TRUE(load_bvh(kData + "good_small.bvh", 1.0, &clip).is_ok());
  ASSERT_EQ(clip.joints.size(), 3u);
  EXPECT_EQ(clip.joints[0].name, "Hips");
  EXPECT_EQ(clip.joints[1].name, "Arm");
  EXPECT_EQ(clip.joints[2].name, "Arm_end");
  EXPECT_TRUE(clip.joints[2].end_site);
  EXPECT_EQ(clip.joints[1].parent, 0);
  EXPECT_EQ(clip.joints[2].parent, 1);
  EXPECT_EQ(clip.joints[1].channel_offset, 6);
  EXPECT_EQ(clip.channel_count, 9);
  EXPECT_EQ(clip.frames, 2);
  EXPECT_DOUBLE_EQ(clip.frame_time, 0.5);
  EXPECT_EQ(clip.motion.size(), 18u);
  EXPECT_EQ(clip.joint_index("Arm"), 1);
  EXPECT_EQ(clip.joint_index("Leg"), -1);
  ASSERT_EQ(clip.joints[0].channels.size(), 6u);
  EXPECT_EQ(clip.joints[0].channels[3], BvhChannel::Zrotation);
  EXPECT_EQ(clip.joints[0].channels[5], BvhChannel::Xrotation);
}

TEST(Bvh, ForwardKinematicsFollowsChannelOrderAndUnits) {
  BvhClip clip;
  ASSERT_TRUE(load_bvh(kData + "good_small.bvh", 0.5, &clip).is_ok());
  std::vector<Eigen::Vector3d> p;
  clip.world_positions(0, &p);
  EXPECT_TRUE(p[1].isApprox(Eigen::Vector3d(0.5, 0, 0)));
  EXPECT_TRUE(p[2].isApprox(Eigen::Vector3d(1.5, 0, 0)));
  // Frame 1: root at (1,2,3) turned 90 deg about Z; the arm turned 90 deg about Y.
  // Arm = (1,2,3) + Rz(1,0,0) = (1,3,3); end = arm + Rz Ry (2,0,0) = arm + (0,0,-2).
  clip.world_positions(1, &p);
  EXPECT_TRUE(p[0].isApprox(0.5 * Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE(p[1].isApprox(0.5 * Eigen::Vector3d(1, 3, 3)));
  EXPECT_TRUE(p[2].isApprox(0.5 * Eigen::Vector3d(1, 3, 1)));
  std::vector<Eigen::Isometry3d> w;
  clip.world_transforms(1, &w);
  const Eigen::Matrix3d expected =
      (Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  EXPECT_TRUE(w[1].linear().isApprox(expected));
}

TEST(Bvh, CmuPairMatchesProvenanceMeasurements) {
  BvhClip a, b;
  ASSERT_TRUE(load_bvh(kCmu + "18_01.bvh", kCmuUnitM, &a).is_ok());
  ASSERT_TRUE(load_bvh(kCmu + "19_01.bvh", kCmuUnitM, &b).is_ok());
  EXPECT_EQ(a.frames, 304);
  EXPECT_NEAR(a.frame_time, 1.0 / 120.0, 1e-6);
  EXPECT_EQ(a.channel_count, 6 + 30 * 3);
  int named = 0;
  for (const auto& j : a.joints) named += j.end_site ? 0 : 1;
  EXPECT_EQ(named, 31);
  const int ra = a.joint_index("RightHand"), rb = b.joint_index("RightHand");
  ASSERT_GE(ra, 0);
  ASSERT_GE(rb, 0);
  std::vector<Eigen::Vector3d> pa, pb;
  a.world_positions(1, &pa);
  b.world_positions(1, &pb);
  // Root-to-root 1.98 m at frame 1; closest right-wrist distance 0.376 m near frame 124.
  EXPECT_NEAR((pa[0] - pb[0]).norm(), 1.98, 0.02);
  double best = 1e9;
  int best_frame = -1;
  for (int f = 1; f < a.frames; ++f) {
    a.world_positions(f, &pa);
    b.world_positions(f, &pb);
    const double d = (pa[static_cast<size_t>(ra)] - pb[static_cast<size_t>(rb)]).norm();
    if (d < best) best = d, best_frame = f;
  }
  EXPECT_NEAR(best, 0.376, 0.01);
  EXPECT_NEAR(best_frame, 124, 4);
  // A standing adult: head well above the hips, feet near the floor, height about 1.5-1.9 m.
  a.world_positions(1, &pa);
  const int head = a.joint_index("Head_end"), foot = a.joint_index("LeftToeBase");
  ASSERT_GE(head, 0);
  ASSERT_GE(foot, 0);
  EXPECT_GT(pa[static_cast<size_t>(head)].y() - pa[static_cast<size_t>(foot)].y(), 1.4);
  EXPECT_LT(pa[static_cast<size_t>(head)].y() - pa[static_cast<size_t>(foot)].y(), 2.0);
}

struct BadCase {
  const char* file;
  comocap_result code;
  const char* line;    // ":N:" expected in the message
  const char* phrase;  // a word of the problem
};

class BvhBadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(BvhBadInput, ClearErrorAndOutputUntouched) {
  const BadCase c = GetParam();
  BvhClip clip;
  clip.frames = 77;
  const std::string path = kData + c.file;
  const Status s = load_bvh(path, 1.0, &clip);
  ASSERT_FALSE(s.is_ok());
  EXPECT_EQ(s.code(), c.code) << s.message();
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(c.line), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(c.phrase), std::string::npos) << s.message();
  EXPECT_EQ(clip.frames, 77);
  EXPECT_TRUE(clip.joints.empty());
}

INSTANTIATE_TEST_SUITE_P(
    Files, BvhBadInput,
    ::testing::Values(BadCase{"truncated_motion.bvh", COMOCAP_ERROR_TRUNCATED, ":20:", "has 4 values"},
                      BadCase{"truncated_hierarchy.bvh", COMOCAP_ERROR_TRUNCATED, ":9:", "file ends"},
                      BadCase{"unknown_channel.bvh", COMOCAP_ERROR_PARSE, ":9:", "unknown channel \"Wrotation\""},
                      BadCase{"non_numeric.bvh", COMOCAP_ERROR_PARSE, ":20:", "\"abc\" is not a number"},
                      BadCase{"frame_count_more.bvh", COMOCAP_ERROR_PARSE, ":20:", "frame count mismatch"},
                      BadCase{"frame_count_fewer.bvh", COMOCAP_ERROR_TRUNCATED, ":20:", "2 of the 3 frames"},
                      BadCase{"frame_width.bvh", COMOCAP_ERROR_PARSE, ":20:", "has 10 values"}));

TEST(Bvh, MissingFileAndBadUnit) {
  BvhClip clip;
  Status s = load_bvh(kData + "no_such_file.bvh", 1.0, &clip);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_FILE_IO);
  EXPECT_NE(s.message().find("no_such_file.bvh"), std::string::npos);
  s = load_bvh(kData + "good_small.bvh", -1.0, &clip);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_INVALID_ARGUMENT);
}

TEST(Bvh, GarbageTextNeverCrashes) {
  const char* inputs[] = {"", "HIERARCHY", "HIERARCHY\nROOT", "HIERARCHY\nROOT A\n{\nOFFSET 1 2\n",
                          "HIERARCHY\nROOT A\n{\nOFFSET 1 2 3\nCHANNELS 9\n}\n",
                          "HIERARCHY\nROOT A\n{\nOFFSET 1 2 3\nCHANNELS 0\n}\nMOTION\nFrames: -1\n",
                          "HIERARCHY\nROOT A\n{\nOFFSET 1 2 3\nCHANNELS 0\n}\n}\nMOTION\n"};
  for (const char* text : inputs) {
    BvhClip clip;
    const Status s = parse_bvh(text, "mem", 1.0, &clip);
    EXPECT_FALSE(s.is_ok()) << text;
    EXPECT_EQ(s.message().rfind("mem:", 0), 0u) << s.message();
  }
}

}  // namespace
}  // namespace comocap::sim
