#include "motion/motion.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <thread>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace comocap::sim {
namespace {

const std::string kData = COMOCAP_TEST_DATA_DIR "/sim/";
const std::string kA = COMOCAP_SAMPLE_DATA_DIR "/mocap/cmu/18_01.bvh";
const std::string kB = COMOCAP_SAMPLE_DATA_DIR "/mocap/cmu/19_01.bvh";

TEST(Motion, BvhPairSkipsTposeAndPlacesSites) {
  MotionSet m;
  ASSERT_TRUE(motion_from_bvh_pair(kA, kB, kCmuUnitM, default_placement(), &m).is_ok());
  ASSERT_EQ(m.users.size(), 2u);
  EXPECT_EQ(m.times.size(), 303u);
  EXPECT_NEAR(m.duration(), 302.0 / 120.0, 1e-3);
  EXPECT_EQ(m.users[0].points.size(), 13u);
  // A site is its joint's transform applied to the offset: check one against the BVH directly.
  BvhClip clip;
  ASSERT_TRUE(load_bvh(kA, kCmuUnitM, &clip).is_ok());
  std::vector<Eigen::Isometry3d> w;
  clip.world_transforms(1, &w);
  const int head = m.point_index(0, "head");
  const Vec3 expected = w[static_cast<size_t>(clip.joint_index("Head"))] * Vec3(0.0, 0.08, 0.10);
  EXPECT_TRUE(m.point_at(0, head, 0.0).isApprox(expected));
  // Interpolation halfway between samples 0 and 1.
  const Vec3 mid = 0.5 * (m.point_at(0, head, 0.0) + m.point_at(0, head, m.times[1]));
  EXPECT_TRUE(m.point_at(0, head, 0.5 * m.times[1]).isApprox(mid, 1e-9));
}

TEST(Motion, AlignmentReachesContactDistance) {
  MotionSet m;
  ASSERT_TRUE(motion_from_bvh_pair(kA, kB, kCmuUnitM, default_placement(), &m).is_ok());
  const Vec3 before = m.point_at(1, 0, 1.0);
  ASSERT_TRUE(align_pair(&m, "right_wrist", 0.12).is_ok());
  EXPECT_TRUE(m.alignment.applied);
  EXPECT_NEAR(m.alignment.closest_before_m, 0.376, 0.01);  // the wrist joints, as PROVENANCE measures
  EXPECT_NEAR(m.alignment.contact_m, 0.12, 1e-6);
  EXPECT_GT(m.alignment.shift_m, 0.2);
  EXPECT_LT(m.alignment.shift_m, 0.4);
  EXPECT_NEAR(m.alignment.axis.y(), 0.0, 1e-12);
  EXPECT_GT(std::fabs(m.alignment.axis.z()), 0.95);  // they approach along Z
  EXPECT_TRUE((m.point_at(1, 0, 1.0) - before).isApprox(m.alignment.shift_m * m.alignment.axis));
  MotionSet m2 = m;
  EXPECT_FALSE(align_pair(&m2, "tail", 0.12).is_ok());
  EXPECT_FALSE(align_pair(&m2, "right_wrist", -1.0).is_ok());
}

TEST(Motion, PlacementJointMissingFromSkeleton) {
  Placement p;
  ASSERT_TRUE(load_placement_json(kData + "placement_missing_joint.json", &p).is_ok());
  MotionSet m;
  m.times = {1, 2, 3};
  const Status s = motion_from_bvh_pair(kA, kB, kCmuUnitM, p, &m);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_NE(s.message().find("placement_missing_joint.json:4:"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("\"Tailbone\""), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("18_01.bvh"), std::string::npos) << s.message();
  EXPECT_EQ(m.times.size(), 3u);
}

TEST(Motion, CsvGood) {
  MotionSet m;
  ASSERT_TRUE(load_trajectory_csv(kData + "traj_good.csv", &m).is_ok());
  ASSERT_EQ(m.users.size(), 2u);
  EXPECT_EQ(m.users[0].name, "alice");
  EXPECT_EQ(m.users[1].points[1], "hand");
  ASSERT_EQ(m.times.size(), 3u);
  EXPECT_TRUE(m.point_at(1, 0, 1.0).isApprox(Vec3(0, 1.7, 0.8)));
  EXPECT_TRUE(m.point_at(0, 1, 0.25).isApprox(Vec3(0.3, 1.0, 0.05)));
  EXPECT_TRUE(m.users[0].capsules.empty());
}

struct CsvCase {
  const char* file;
  comocap_result code;
  const char* where;
  const char* phrase;
};
class CsvBad : public ::testing::TestWithParam<CsvCase> {};
TEST_P(CsvBad, ClearError) {
  const CsvCase c = GetParam();
  MotionSet m;
  m.times = {7};
  const Status s = load_trajectory_csv(kData + c.file, &m);
  EXPECT_EQ(s.code(), c.code) << s.message();
  EXPECT_NE(s.message().find(std::string(c.file) + c.where), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(c.phrase), std::string::npos) << s.message();
  EXPECT_EQ(m.times.size(), 1u);
}
INSTANTIATE_TEST_SUITE_P(
    Files, CsvBad,
    ::testing::Values(CsvCase{"traj_truncated.csv", COMOCAP_ERROR_TRUNCATED, ":13:", "found 4"},
                      CsvCase{"traj_non_numeric.csv", COMOCAP_ERROR_PARSE, ":9:", "y \"one\" is not a number"},
                      CsvCase{"traj_missing_sample.csv", COMOCAP_ERROR_PARSE, ":", "without a sample of bob/hand at t=0.5"},
                      CsvCase{"traj_fields.csv", COMOCAP_ERROR_PARSE, ":9:", "found 7"},
                      CsvCase{"traj_duplicate.csv", COMOCAP_ERROR_PARSE, ":14:", "first at line 6"}));

TEST(Motion, FuzzCorpusReplays) {
  const std::filesystem::path dir = COMOCAP_TEST_DATA_DIR "/../fuzz/corpus/sim_csv";
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(entry.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    MotionSet m;
    const Status s = parse_trajectory_csv(ss.str(), "corpus", &m);
    if (!s.is_ok()) {
      EXPECT_EQ(s.message().rfind("corpus", 0), 0u) << s.message();
    }
    ++n;
  }
  EXPECT_GT(n, 5);
}

// Times at the ends of the double range: their span is not finite; refused by the parser.
TEST(Motion, CsvTimesSpanningTooWideRefused) {
  MotionSet m;
  Status s = parse_trajectory_csv("-1e308,A,head,0,1,0\n1e308,A,head,0,1,0\n", "wide.csv", &m);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE) << s.message();
  EXPECT_EQ(s.message().rfind("wide.csv:1: times span", 0), 0u) << s.message();
  // Distinct in the file, one time once shifted to start at zero.
  s = parse_trajectory_csv("-1e20,A,head,0,1,0\n1,A,head,0,1,0\n2,A,head,0,1,0\n", "fine.csv", &m);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE) << s.message();
}

// A sparse file (one point at many times, many points at one) is refused before its grid of
// times x points is allocated, with the first missing sample as before; a duplicate still comes first.
TEST(Motion, CsvSparseGridRefusedWithFirstMissingSample) {
  std::string text;
  for (int k = 0; k < 99; ++k) text += "0,A,p" + std::to_string(k) + ",0,0,0\n";
  for (int t = 1; t <= 20000; ++t) text += std::to_string(t) + ",A,p0,0,0,0\n";
  MotionSet m;
  Status s = parse_trajectory_csv(text, "sparse.csv", &m);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_EQ(s.message(), "sparse.csv:20099: file ends without a sample of A/p1 at t=1.000000 s (every transceiver needs one at every time)");
  text += "5,A,p0,1,1,1\n";
  s = parse_trajectory_csv(text, "sparse.csv", &m);
  EXPECT_EQ(s.message(), "sparse.csv:20100: a second sample of A/p0 at t=5.000000 (first at line 104)");
}

// A file without a size (a pipe) is read whole, under the same limit.
TEST(Motion, CsvFromAPipe) {
  const std::string fifo = ::testing::TempDir() + "/comocap_motion_fifo.csv";
  std::remove(fifo.c_str());
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&] {
    std::ofstream out(fifo);
    out << "0,A,head,0,1,0\n1,A,head,0,2,0\n";
  });
  MotionSet m;
  const Status s = load_trajectory_csv(fifo, &m);
  writer.join();
  std::remove(fifo.c_str());
  ASSERT_TRUE(s.is_ok()) << s.message();
  EXPECT_EQ(m.times.size(), 2u);
  EXPECT_EQ(m.origin, fifo);
}

}  // namespace
}  // namespace comocap::sim
