// The simulator through the public C API only, as the handshake sample drives it.
#include <gtest/gtest.h>

#include <thread>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "comocap/comocap_sim.h"

namespace {

const std::string kA = COMOCAP_SAMPLE_DATA_DIR "/mocap/cmu/18_01.bvh";
const std::string kB = COMOCAP_SAMPLE_DATA_DIR "/mocap/cmu/19_01.bvh";

TEST(SimApi, HandshakeScenarioDrivesATracker) {
  comocap_sim_config o = COMOCAP_SIM_CONFIG_INIT;
  comocap_sim_scenario s = nullptr;
  ASSERT_EQ(comocap_sim_scenario_create_bvh(kA.c_str(), kB.c_str(), &o, &s), COMOCAP_SUCCESS) << comocap_thread_last_error();
  comocap_sim_info info = COMOCAP_SIM_INFO_INIT;
  ASSERT_EQ(comocap_sim_scenario_get_info(s, &info), COMOCAP_SUCCESS);
  EXPECT_EQ(info.users, 2u);
  EXPECT_EQ(info.body_transceivers, 26u);
  EXPECT_EQ(info.environment_transceivers, 4u);
  EXPECT_EQ(info.cycles, 302u);
  EXPECT_GT(info.alignment_shift, 0.2);
  EXPECT_LT(info.alignment_shift, 0.4);

  comocap_rig rig = nullptr;
  ASSERT_EQ(comocap_sim_scenario_create_rig(s, &rig), COMOCAP_SUCCESS);
  comocap_tracker tracker = nullptr;
  ASSERT_EQ(comocap_tracker_create(rig, nullptr, &tracker), COMOCAP_SUCCESS) << comocap_rig_last_error(rig);
  comocap_rig_destroy(rig);

  uint32_t n = 0;
  EXPECT_EQ(comocap_sim_scenario_get_ranges(s, 0, &n, nullptr), COMOCAP_ERROR_CALL_ORDER);
  std::vector<comocap_range_measurement> ranges;
  std::vector<comocap_sim_truth> truth(26);
  for (auto& t : truth) t = COMOCAP_SIM_TRUTH_INIT;
  double t = -1;
  double sq = 0, predicted_sq = 0;
  int scored = 0;
  for (int k = 0; k < 120; ++k) {
    ASSERT_EQ(comocap_sim_scenario_step(s, &t), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_sim_scenario_get_ranges(s, 0, &n, nullptr), COMOCAP_SUCCESS);
    ASSERT_EQ(n, 26u * 4u + 26u * 25u / 2u);
    ranges.assign(n, COMOCAP_RANGE_MEASUREMENT_INIT);
    if (k == 0) {
      uint32_t m = 0;
      EXPECT_EQ(comocap_sim_scenario_get_ranges(s, 3, &m, ranges.data()), COMOCAP_ERROR_SIZE_INSUFFICIENT);
      EXPECT_EQ(m, n);
    }
    ASSERT_EQ(comocap_sim_scenario_get_ranges(s, n, &n, ranges.data()), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_tracker_push_ranges(tracker, ranges.data(), n), COMOCAP_SUCCESS) << comocap_tracker_last_error(tracker);
    ASSERT_EQ(comocap_tracker_advance(tracker, t), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_sim_scenario_get_truth(s, 26, &n, truth.data()), COMOCAP_SUCCESS);
    if (t < 0.5) continue;
    for (const auto& tr : truth) {
      comocap_transceiver_state st = COMOCAP_TRANSCEIVER_STATE_INIT;
      ASSERT_EQ(comocap_tracker_get_state(tracker, tr.transceiver_id, &st), COMOCAP_SUCCESS);
      for (int a = 0; a < 3; ++a) sq += (st.position[a] - tr.position[a]) * (st.position[a] - tr.position[a]);
      predicted_sq += st.position_covariance[0] + st.position_covariance[4] + st.position_covariance[8];
      ++scored;
    }
  }
  EXPECT_NEAR(t, 119.0 / 120.0, 1e-12);
  ASSERT_GT(scored, 0);
  // The error against what the tracker's own covariance predicts over the same samples (trace P):
  // 1.72 mm against 1.60 mm on this seed (1); 1.00-1.09 x on seeds 2-20, so the bound is 1.25 x.
  // The prediction itself is below sqrt(3) x sigma (3.5 mm): each transceiver has 29 ranges of
  // 2 mm a cycle (4 anchors, 25 other transceivers), averaged over cycles by the motion model.
  const double rms = std::sqrt(sq / scored), predicted = std::sqrt(predicted_sq / scored);
  EXPECT_LT(predicted, std::sqrt(3.0) * o.noise_sigma);
  EXPECT_LT(rms, 1.25 * predicted);

  // Joints: the BVH skeleton with its end sites.
  uint32_t nj = 0;
  ASSERT_EQ(comocap_sim_scenario_get_joints(s, 1, 0, &nj, nullptr), COMOCAP_SUCCESS);
  EXPECT_GT(nj, 30u);
  std::vector<double> xyz(3 * nj);
  ASSERT_EQ(comocap_sim_scenario_get_joints(s, 1, nj, &nj, xyz.data()), COMOCAP_SUCCESS);
  EXPECT_STREQ(comocap_sim_scenario_joint_name(s, 1, 0), "Hips");
  EXPECT_EQ(comocap_sim_scenario_joint_name(s, 1, nj), nullptr);
  EXPECT_EQ(comocap_sim_scenario_get_joints(s, 9, 0, &nj, nullptr), COMOCAP_ERROR_UNKNOWN_ID);

  // Wrong tags, the end of the run, reset.
  truth[0].type = COMOCAP_TYPE_RANGE_MEASUREMENT;
  EXPECT_EQ(comocap_sim_scenario_get_truth(s, 26, &n, truth.data()), COMOCAP_ERROR_STRUCTURE_TYPE);
  EXPECT_NE(std::string(comocap_sim_scenario_last_error(s)).find("comocap_sim_truth"), std::string::npos);
  while (comocap_sim_scenario_step(s, &t) == COMOCAP_SUCCESS) {
  }
  EXPECT_EQ(comocap_sim_scenario_step(s, &t), COMOCAP_END_OF_STREAM);
  EXPECT_EQ(comocap_sim_scenario_reset(s), COMOCAP_SUCCESS);
  EXPECT_EQ(comocap_sim_scenario_step(s, &t), COMOCAP_SUCCESS);
  EXPECT_EQ(t, 0.0);
  comocap_tracker_destroy(tracker);
  comocap_sim_scenario_destroy(s);
  comocap_sim_scenario_destroy(nullptr);
}

TEST(SimApi, HeadsetFixesAndOptions) {
  comocap_sim_config o = COMOCAP_SIM_CONFIG_INIT;
  o.headset = 1;
  o.layout = "paper2";
  o.contact_distance = -1.0;
  comocap_sim_scenario s = nullptr;
  ASSERT_EQ(comocap_sim_scenario_create_bvh(kA.c_str(), kB.c_str(), &o, &s), COMOCAP_SUCCESS);
  EXPECT_STREQ(comocap_thread_last_error(), "");  // a successful create clears the thread's message
  comocap_sim_info info = COMOCAP_SIM_INFO_INIT;
  ASSERT_EQ(comocap_sim_scenario_get_info(s, &info), COMOCAP_SUCCESS);
  EXPECT_EQ(info.environment_transceivers, 2u);
  EXPECT_EQ(info.alignment_shift, 0.0);
  uint32_t total = 0, n = 0;
  while (comocap_sim_scenario_step(s, nullptr) == COMOCAP_SUCCESS) {
    ASSERT_EQ(comocap_sim_scenario_get_fixes(s, 0, &n, nullptr), COMOCAP_SUCCESS);
    std::vector<comocap_position_fix> f(n, COMOCAP_POSITION_FIX_INIT);
    if (n) {
      ASSERT_EQ(comocap_sim_scenario_get_fixes(s, n, &n, f.data()), COMOCAP_SUCCESS);
    }
    for (const auto& x : f) EXPECT_TRUE(x.transceiver_id == 100u || x.transceiver_id == 200u);
    total += n;
  }
  EXPECT_NEAR(total, 2.0 * 90.0 * info.duration, 4.0);
  comocap_sim_scenario_destroy(s);
}

TEST(SimApi, BadInputGivesClearErrors) {
  comocap_sim_scenario s = reinterpret_cast<comocap_sim_scenario>(0x1);
  EXPECT_EQ(comocap_sim_scenario_create_bvh("/no/such.bvh", kB.c_str(), nullptr, &s), COMOCAP_ERROR_FILE_IO);
  EXPECT_EQ(s, nullptr);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("/no/such.bvh"), std::string::npos) << comocap_thread_last_error();
  const std::string truncated = COMOCAP_TEST_DATA_DIR "/sim/truncated_motion.bvh";
  EXPECT_EQ(comocap_sim_scenario_create_bvh(truncated.c_str(), kB.c_str(), nullptr, &s), COMOCAP_ERROR_TRUNCATED);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("truncated_motion.bvh:20:"), std::string::npos) << comocap_thread_last_error();
  const std::string csv = COMOCAP_TEST_DATA_DIR "/sim/traj_non_numeric.csv";
  EXPECT_EQ(comocap_sim_scenario_create_csv(csv.c_str(), nullptr, &s), COMOCAP_ERROR_PARSE);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("traj_non_numeric.csv:9:"), std::string::npos) << comocap_thread_last_error();
  EXPECT_EQ(comocap_sim_scenario_create_csv(csv.c_str(), nullptr, &s), COMOCAP_ERROR_PARSE);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("traj_non_numeric.csv:9:"), std::string::npos);
  // The message is per thread: another thread's slot is untouched ("" before any call there).
  std::string other = "unset";
  std::thread([&] { other = comocap_thread_last_error(); }).join();
  EXPECT_EQ(other, "");
  comocap_sim_config o = COMOCAP_SIM_CONFIG_INIT;
  o.type = COMOCAP_TYPE_TRACKER_CONFIG;
  EXPECT_EQ(comocap_sim_scenario_create_bvh(kA.c_str(), kB.c_str(), &o, &s), COMOCAP_ERROR_STRUCTURE_TYPE);
  o = COMOCAP_SIM_CONFIG_INIT;
  o.rate_hz = -5;
  EXPECT_EQ(comocap_sim_scenario_create_bvh(kA.c_str(), kB.c_str(), &o, &s), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("rate"), std::string::npos);
  o = COMOCAP_SIM_CONFIG_INIT;
  o.body_occlusion = 1;
  const std::string good_csv = COMOCAP_TEST_DATA_DIR "/sim/traj_good.csv";
  EXPECT_EQ(comocap_sim_scenario_create_csv(good_csv.c_str(), &o, &s), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(comocap_sim_scenario_create_csv(good_csv.c_str(), nullptr, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(comocap_sim_scenario_step(nullptr, nullptr), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(comocap_sim_scenario_get_info(nullptr, nullptr), COMOCAP_ERROR_HANDLE_INVALID);
}

// A BVH declaring 1e14 frames: refused by the C API with the file, line and problem (not an
// internal error from an allocation); a trajectory too long for the cycle count likewise.
TEST(SimApi, AbsurdDeclaredSizesGiveTheParsersMessage) {
  const std::string huge = ::testing::TempDir() + "/comocap_api_huge.bvh";
  {
    std::ofstream f(huge);
    f << "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\n"
         "MOTION\nFrames: 100000000000000\nFrame Time: 0.0083333\n0 0 0\n";
  }
  comocap_sim_scenario s = nullptr;
  EXPECT_EQ(comocap_sim_scenario_create_bvh(huge.c_str(), kB.c_str(), nullptr, &s), COMOCAP_ERROR_PARSE);
  EXPECT_EQ(s, nullptr);
  EXPECT_NE(std::string(comocap_thread_last_error()).find(huge + ":8: Frames: 100000000000000 declared, more than the limit"), std::string::npos) << comocap_thread_last_error();
  const std::string csv = ::testing::TempDir() + "/comocap_api_long.csv";
  {
    std::ofstream f(csv);
    f << "0,A,head,0,1,0\n0,A,right_wrist,0,1,0\n30000000,A,head,0,1,0\n30000000,A,right_wrist,0,1,0\n";
  }
  EXPECT_EQ(comocap_sim_scenario_create_csv(csv.c_str(), nullptr, &s), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(s, nullptr);
  EXPECT_NE(std::string(comocap_thread_last_error()).find(csv + ": lasts 3e+07 s"), std::string::npos) << comocap_thread_last_error();
  EXPECT_NE(std::string(comocap_thread_last_error()).find("more than the limit"), std::string::npos) << comocap_thread_last_error();
  std::remove(huge.c_str());
  std::remove(csv.c_str());
}

}  // namespace
