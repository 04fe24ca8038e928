#include "motion/bvh.hpp"

#include <gtest/gtest.h>

#include <pthread.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <new>
#include <sstream>
#include <string>

#include "core/limits.hpp"
#include "fuzz/bvh_generator.hpp"

// The largest single allocation while g_track is set: a parser that allocates from a declared
// count, before checking it, shows up here.
namespace {
std::atomic<bool> g_track{false};
std::atomic<size_t> g_largest{0};
}  // namespace
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (g_track.load(std::memory_order_relaxed)) {
    size_t seen = g_largest.load(std::memory_order_relaxed);
    while (n > seen && !g_largest.compare_exchange_weak(seen, n)) {
    }
  }
  if (void* p = std::malloc(n ? n : 1)) return p;  // NOLINT: paired with the free below
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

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

// The fuzz corpus (seeds and inputs the fuzzer found interesting) replayed: no crash, and every
// refusal names its origin.
TEST(Bvh, FuzzCorpusReplays) {
  const std::filesystem::path dir = COMOCAP_TEST_DATA_DIR "/../fuzz/corpus/bvh";
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(entry.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    BvhClip clip;
    const Status s = parse_bvh(ss.str(), "corpus", 1.0, &clip);
    if (s.is_ok()) {
      std::vector<Eigen::Vector3d> p;
      if (clip.frames > 0) clip.world_positions(clip.frames - 1, &p);
    } else {
      EXPECT_EQ(s.message().rfind("corpus", 0), 0u) << s.message();
    }
    ++n;
  }
  EXPECT_GT(n, 5);
}

// ---- hostile files, generated here --------------------------------------------------------

// Runs `f` on a thread with a 256 KB stack: a parser that recurses on the file's nesting crashes.
void on_small_stack(const std::function<void()>& f) {
  pthread_attr_t attr;
  ASSERT_EQ(pthread_attr_init(&attr), 0);
  ASSERT_EQ(pthread_attr_setstacksize(&attr, 256 * 1024), 0);
  pthread_t thread;
  auto body = [](void* arg) -> void* {
    (*static_cast<const std::function<void()>*>(arg))();
    return nullptr;
  };
  ASSERT_EQ(pthread_create(&thread, &attr, body, const_cast<std::function<void()>*>(&f)), 0);
  pthread_join(thread, nullptr);
  pthread_attr_destroy(&attr);
}

// A chain of `depth` joints, each the child of the one before, one rotation channel each.
std::string deep_bvh(int depth, int frames = 1) {
  std::string t = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n";
  for (int i = 1; i < depth; ++i) t += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n";
  t += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int i = 0; i < depth; ++i) t += "}\n";
  t += "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.01\n";
  for (int f = 0; f < frames; ++f) {
    for (int i = 0; i < depth; ++i) t += i ? " 0" : "0";
    t += "\n";
  }
  return t;
}

// `count` joints side by side under the root, no channels but the root's one.
std::string flat_bvh(int count, const std::string& prefix = "joint") {
  std::string t = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Yrotation\n";
  for (int i = 0; i < count; ++i) {
    t += "JOINT " + prefix + std::to_string(i) + "\n{\nOFFSET 1 0 0\nCHANNELS 0\n}\n";
  }
  t += "}\nMOTION\nFrames: 2\nFrame Time: 0.5\n10\n20\n";
  return t;
}

TEST(BvhHostile, DeepHierarchiesRefusedWithoutRecursion) {
  for (const int depth : {20000, 200000}) {
    const std::string text = deep_bvh(depth);
    Status s;
    BvhClip clip;
    on_small_stack([&] { s = parse_bvh(text, "deep.bvh", 1.0, &clip); });
    EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE) << depth << ": " << s.message();
    // The joint after the limit's last one: ROOT on line 2, each joint 4 lines.
    const std::string line = ":" + std::to_string(2 + 4 * limits::kMaxBvhJoints) + ":";
    EXPECT_EQ(s.message().rfind("deep.bvh" + line, 0), 0u) << s.message();
    EXPECT_NE(s.message().find(std::to_string(limits::kMaxBvhJoints)), std::string::npos) << s.message();
    EXPECT_TRUE(clip.joints.empty());
  }
}

TEST(BvhHostile, DeepHierarchyUnderTheLimitParsesOnASmallStack) {
  const int depth = limits::kMaxBvhJoints - 1;  // and its end site: exactly the limit
  const std::string text = deep_bvh(depth, 2);
  Status s;
  BvhClip clip;
  std::vector<Eigen::Vector3d> p;
  on_small_stack([&] {
    s = parse_bvh(text, "deep.bvh", 1.0, &clip);
    if (s) clip.world_positions(1, &p);
  });
  ASSERT_TRUE(s.is_ok()) << s.message();
  ASSERT_EQ(clip.joints.size(), static_cast<size_t>(limits::kMaxBvhJoints));
  EXPECT_EQ(clip.joints.back().parent, depth - 1);
  EXPECT_EQ(clip.channel_count, depth);
  EXPECT_EQ(clip.joints[static_cast<size_t>(depth - 1)].channel_offset, depth - 1);
  ASSERT_EQ(p.size(), clip.joints.size());
  EXPECT_TRUE(p[1].isApprox(Eigen::Vector3d(0, 1, 0)));
  EXPECT_TRUE(p.back().isApprox(Eigen::Vector3d(0, depth, 0)));
}

TEST(BvhHostile, ManySiblingsParseAndTimeIsPrinted) {
  const std::string text = flat_bvh(4000);
  BvhClip clip;
  const Status s = parse_bvh(text, "flat.bvh", 1.0, &clip);
  ASSERT_TRUE(s.is_ok()) << s.message();
  EXPECT_EQ(clip.joints.size(), 4001u);
  EXPECT_EQ(clip.joints[4000].name, "joint3999");
  EXPECT_EQ(clip.joints[4000].parent, 0);
  // For the record (no assertion): parse time for 2k / 4k / 8k siblings (8k is over the limit).
  for (const int n : {2000, 4000, 8000}) {
    const std::string t = flat_bvh(n);
    BvhClip c;
    const auto t0 = std::chrono::steady_clock::now();
    const Status r = parse_bvh(t, "flat.bvh", 1.0, &c);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::printf("flat hierarchy of %d joints: %.2f ms (%s)\n", n, ms, r ? "parsed" : r.message().c_str());
  }
}

TEST(BvhHostile, DuplicateNameNamesBothLines) {
  std::string text = flat_bvh(3);
  text.replace(text.find("joint2"), 6, "joint0");  // joint0 on line 6, its twin on line 16
  BvhClip clip;
  const Status s = parse_bvh(text, "dup.bvh", 1.0, &clip);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_EQ(s.message(), "dup.bvh:16: joint \"joint0\" appears twice (first at line 6)");
  // An end site's name is taken too.
  text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\nEnd Site\n{\nOFFSET 0 0 0\n}\n"
         "JOINT A_end\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\n}\nMOTION\nFrames: 0\nFrame Time: 1\n";
  const Status e = parse_bvh(text, "dup.bvh", 1.0, &clip);
  EXPECT_EQ(e.message(), "dup.bvh:10: joint \"A_end\" appears twice (first at line 6)");
}

std::string small_with_frames(const std::string& frames, const std::string& frame_time = "0.5") {
  return "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\n"
         "MOTION\nFrames: " + frames + "\nFrame Time: " + frame_time + "\n1 2 3\n4 5 6\n";
}

// The parse, with the largest single allocation made during it.
Status parse_tracked(const std::string& text, const std::string& origin, size_t* largest, BvhClip* clip) {
  g_largest = 0;
  g_track = true;
  Status s;
  try {
    s = parse_bvh(text, origin, 1.0, clip);
  } catch (const std::exception& e) {
    s = Status(COMOCAP_ERROR_RUNTIME_FAILURE, std::string("exception: ") + e.what());
  }
  g_track = false;
  *largest = g_largest;
  return s;
}

TEST(BvhHostile, AbsurdFrameCountRefusedBeforeAnyAllocation) {
  BvhClip clip;
  size_t largest = 0;
  Status s = parse_tracked(small_with_frames("100000000000000"), "huge.bvh", &largest, &clip);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE) << s.message();
  EXPECT_EQ(s.message().rfind("huge.bvh:8: Frames: 100000000000000 declared, more than the limit of", 0), 0u)
      << s.message();
  EXPECT_NE(s.message().find("can hold at most"), std::string::npos) << s.message();
  EXPECT_LT(largest, size_t(1) << 16) << "allocated " << largest << " bytes";
  // Beyond a long's range: the same refusal.
  s = parse_tracked(small_with_frames("99999999999999999999999"), "huge.bvh", &largest, &clip);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_NE(s.message().find("huge.bvh:8: Frames: 99999999999999999999999 declared"), std::string::npos) << s.message();
  // Under the frame limit but far more than the file holds: nothing reserved beyond what it can
  // hold, refused as a truncated file when its frames run out.
  s = parse_tracked(small_with_frames("999999"), "short.bvh", &largest, &clip);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_TRUNCATED) << s.message();
  EXPECT_NE(s.message().find("short.bvh:11: file ends after 2 of the 999999 frames that \"Frames:\" announces at line 8"),
            std::string::npos)
      << s.message();
  EXPECT_LT(largest, size_t(1) << 16) << "allocated " << largest << " bytes";
  // Frames x channels over the value limit (1 M frames of 4096 joints x 6 channels).
  std::string wide = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n";
  for (int i = 1; i < limits::kMaxBvhJoints; ++i) {
    wide += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n}\n";
  }
  wide += "}\nMOTION\nFrames: 1000000\nFrame Time: 0.01\n";
  s = parse_tracked(wide, "wide.bvh", &largest, &clip);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE);
  EXPECT_NE(s.message().find("Frames: 1000000 x 24576 channels = 24576000000 values, more than the limit"),
            std::string::npos) << s.message();
  EXPECT_LT(largest, size_t(1) << 20) << "allocated " << largest << " bytes";
}

TEST(BvhHostile, FrameTimeOutsideItsRangeRefused) {
  for (const char* t : {"0", "-0.01", "nan", "inf", "1e-300", "1e300", "1e-7", "61"}) {
    BvhClip clip;
    const Status s = parse_bvh(small_with_frames("2", t), "ft.bvh", 1.0, &clip);
    EXPECT_EQ(s.code(), COMOCAP_ERROR_PARSE) << t;
    EXPECT_EQ(s.message().rfind("ft.bvh:9: ", 0), 0u) << s.message();
    EXPECT_NE(s.message().find("Frame Time"), std::string::npos) << s.message();
  }
  BvhClip clip;
  EXPECT_TRUE(parse_bvh(small_with_frames("2", "1e-6"), "ft.bvh", 1.0, &clip).is_ok());
  EXPECT_TRUE(parse_bvh(small_with_frames("2", "60"), "ft.bvh", 1.0, &clip).is_ok());
}

TEST(BvhHostile, LongNumbersStillParse) {
  BvhClip clip;
  const std::string zeros(200, '0');
  std::string text = small_with_frames("2");
  text.replace(text.find("1 2 3"), 1, "0." + zeros + "1e201");
  ASSERT_TRUE(parse_bvh(text, "long.bvh", 1.0, &clip).is_ok());
  EXPECT_DOUBLE_EQ(clip.motion[0], 1.0);
}

// The CMU pair as the parser has always read it: joint structure and a checksum of every value.
TEST(BvhHostile, RealDataParsesAsBefore) {
  struct Expect {
    const char* file;
    size_t joints;
    int frames, channels;
    double motion_sum, offset_sum;
    int parent_sum;
  } cases[] = {{"18_01.bvh", 38, 304, 96, -4983227.161, -14.13193, 624},
               {"19_01.bvh", 38, 304, 96, 2358518.089, -14.05343, 624}};
  for (const auto& c : cases) {
    BvhClip clip;
    ASSERT_TRUE(load_bvh(kCmu + c.file, kCmuUnitM, &clip).is_ok());
    double motion_sum = 0, offset_sum = 0;
    for (size_t i = 0; i < clip.motion.size(); ++i) motion_sum += clip.motion[i] * static_cast<double>(i % 97 + 1);
    int parent_sum = 0;
    for (const auto& j : clip.joints) offset_sum += j.offset.sum(), parent_sum += j.parent;
    std::printf("%s: joints %zu frames %d channels %d motion %.10g offsets %.10g parents %d\n", c.file,
                clip.joints.size(), clip.frames, clip.channel_count, motion_sum, offset_sum, parent_sum);
    EXPECT_EQ(clip.joints.size(), c.joints);
    EXPECT_EQ(clip.frames, c.frames);
    EXPECT_EQ(clip.channel_count, c.channels);
    EXPECT_NEAR(motion_sum, c.motion_sum, 1e-3);
    EXPECT_NEAR(offset_sum, c.offset_sum, 1e-5);
    EXPECT_EQ(parent_sum, c.parent_sum);
  }
}

// The structure-aware fuzzer's corpus (tests/fuzz/corpus/bvh_structure/: generator programs)
// replayed through the same generator, on a small stack: no crash, every refusal names its origin,
// what is accepted is within the limits.
TEST(BvhHostile, StructureFuzzCorpusReplays) {
  const std::filesystem::path dir = COMOCAP_TEST_DATA_DIR "/../fuzz/corpus/bvh_structure";
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(entry.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string text = fuzz::bvh_from_bytes(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    Status s;
    BvhClip clip;
    on_small_stack([&] { s = parse_bvh(text, "corpus", 1.0, &clip); });
    if (s.is_ok()) {
      EXPECT_LE(clip.joints.size(), static_cast<size_t>(limits::kMaxBvhJoints)) << entry.path();
      EXPECT_EQ(clip.motion.size(), static_cast<size_t>(clip.frames) * static_cast<size_t>(clip.channel_count));
    } else {
      EXPECT_EQ(s.message().rfind("corpus", 0), 0u) << s.message();
    }
    ++n;
  }
  EXPECT_GT(n, 5);
}

}  // namespace
}  // namespace comocap::sim
