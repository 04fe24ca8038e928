// comocap_avatar.h through the shared library's C API only: loading (and every bad input), node
// and skin queries, and the whole chain on the simulated CMU handshake: ranges -> tracker ->
// retarget -> posed avatars whose hands meet.
#include "comocap/comocap_avatar.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "comocap/comocap.h"
#include "comocap/comocap_sim.h"

namespace {

const std::string kAvatars = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars/";
const std::string kFixtures = std::string(COMOCAP_TEST_DATA_DIR) + "/avatar/";
const std::string kMocap = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/mocap/cmu/";

comocap_avatar load(const std::string& path, const char* bone_map = nullptr, comocap_result* result = nullptr) {
  comocap_avatar a = nullptr;
  EXPECT_EQ(comocap_avatar_create(&a), COMOCAP_SUCCESS);
  comocap_avatar_load_info info = COMOCAP_AVATAR_LOAD_INFO_INIT;
  std::string p = path;
  info.path = p.c_str();
  info.bone_map_path = bone_map;
  const comocap_result r = comocap_avatar_load(a, &info);
  if (result) *result = r;
  return a;
}

TEST(AvatarApi, LoadErrorsNameTheProblemAndChangeNothing) {
  struct Case { std::string path; const char* bone_map; comocap_result code; const char* needle; };
  const std::string map = kFixtures + "bone_map_missing_node.json";
  const Case cases[] = {
      {kFixtures + "does_not_exist.glb", nullptr, COMOCAP_ERROR_FILE_IO, "does_not_exist.glb"},
      {kFixtures + "truncated.glb", nullptr, COMOCAP_ERROR_AVATAR_LOAD, "truncated.glb"},
      {kFixtures + "corrupt.glb", nullptr, COMOCAP_ERROR_AVATAR_LOAD, "corrupt.glb"},
      {kFixtures + "no_skin.gltf", nullptr, COMOCAP_ERROR_AVATAR_NO_SKIN, "no skin"},
      {kFixtures + "joints_not_in_scene.gltf", nullptr, COMOCAP_ERROR_AVATAR_LOAD, "not in the scene"},
      {kFixtures + "nan_inverse_bind.gltf", nullptr, COMOCAP_ERROR_AVATAR_LOAD, "not finite"},
      {kFixtures + "unnamed_skeleton.gltf", nullptr, COMOCAP_ERROR_BONE_UNMAPPED, "'hips'"},
      {kAvatars + "human-male.glb", map.c_str(), COMOCAP_ERROR_BONE_MAP, "no_such_hand"},
  };
  for (const Case& c : cases) {
    comocap_result r;
    comocap_avatar a = load(c.path, c.bone_map, &r);
    EXPECT_EQ(r, c.code) << c.path << ": " << comocap_avatar_last_error(a);
    EXPECT_NE(std::string(comocap_avatar_last_error(a)).find(c.needle), std::string::npos) << comocap_avatar_last_error(a);
    uint32_t count = 7;
    EXPECT_EQ(comocap_avatar_get_nodes(a, 0, &count, nullptr), COMOCAP_ERROR_CALL_ORDER);  // still empty
    comocap_avatar_destroy(a);
  }
  comocap_avatar a = nullptr;
  ASSERT_EQ(comocap_avatar_create(&a), COMOCAP_SUCCESS);
  comocap_avatar_load_info info = COMOCAP_AVATAR_LOAD_INFO_INIT;
  EXPECT_EQ(comocap_avatar_load(a, &info), COMOCAP_ERROR_INVALID_ARGUMENT);  // no path
  info.type = COMOCAP_TYPE_RANGE_MEASUREMENT;
  const std::string path = kAvatars + "human-male.glb";
  info.path = path.c_str();
  EXPECT_EQ(comocap_avatar_load(a, &info), COMOCAP_ERROR_STRUCTURE_TYPE);
  info.type = COMOCAP_TYPE_AVATAR_LOAD_INFO;
  EXPECT_EQ(comocap_avatar_load(a, &info), COMOCAP_SUCCESS);
  EXPECT_EQ(comocap_avatar_load(a, &info), COMOCAP_ERROR_CALL_ORDER);
  comocap_avatar_destroy(a);
  comocap_avatar_destroy(nullptr);
  EXPECT_EQ(comocap_avatar_load(nullptr, &info), COMOCAP_ERROR_HANDLE_INVALID);
}

TEST(AvatarApi, NodesSkinsAndBones) {
  comocap_result r;
  comocap_avatar a = load(kAvatars + "human-male.glb", nullptr, &r);
  ASSERT_EQ(r, COMOCAP_SUCCESS) << comocap_avatar_last_error(a);
  uint32_t count = 0;
  ASSERT_EQ(comocap_avatar_get_nodes(a, 0, &count, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(count, 68u);
  std::vector<comocap_avatar_node_info> nodes(count, COMOCAP_AVATAR_NODE_INFO_INIT);
  EXPECT_EQ(comocap_avatar_get_nodes(a, 3, &count, nodes.data()), COMOCAP_ERROR_SIZE_INSUFFICIENT);
  EXPECT_EQ(count, 68u);
  ASSERT_EQ(comocap_avatar_get_nodes(a, count, &count, nodes.data()), COMOCAP_SUCCESS);
  int32_t hips = -1, hand = -1;
  ASSERT_EQ(comocap_avatar_get_bone_node(a, COMOCAP_BONE_HIPS, &hips), COMOCAP_SUCCESS);
  ASSERT_EQ(comocap_avatar_get_bone_node(a, COMOCAP_BONE_RIGHT_HAND, &hand), COMOCAP_SUCCESS);
  EXPECT_STREQ(nodes[hips].name, "pelvis");
  EXPECT_EQ(nodes[hips].human_bone, COMOCAP_BONE_HIPS);
  EXPECT_STREQ(nodes[nodes[hand].parent].name, "lowerarm_r");
  uint32_t skins = 0, joints = 0;
  ASSERT_EQ(comocap_avatar_get_skin_count(a, &skins), COMOCAP_SUCCESS);
  EXPECT_EQ(skins, 1u);
  ASSERT_EQ(comocap_avatar_get_skin_joints(a, 0, 0, &joints, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(joints, 66u);
  EXPECT_EQ(comocap_avatar_get_skin_joints(a, 1, 0, &joints, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
  // The rest pose before any retargeting: skinning matrices are identities for this T-pose file.
  std::vector<float> m(16 * 66);
  ASSERT_EQ(comocap_avatar_get_skinning_matrices(a, 0, 66, &joints, m.data()), COMOCAP_SUCCESS);
  for (int k = 0; k < 16; ++k) EXPECT_NEAR(m[k], (k % 5 == 0) ? 1.f : 0.f, 1e-3f);
  comocap_avatar_destroy(a);
}

struct Handshake {
  comocap_sim_scenario sim = nullptr;
  comocap_rig rig = nullptr;
  comocap_tracker tracker = nullptr;
  comocap_retarget retarget = nullptr;
  Handshake() {
    const std::string a = kMocap + "18_01.bvh", b = kMocap + "19_01.bvh";
    EXPECT_EQ(comocap_sim_scenario_create_bvh(a.c_str(), b.c_str(), nullptr, &sim), COMOCAP_SUCCESS) << comocap_thread_last_error();
    EXPECT_EQ(comocap_sim_scenario_create_rig(sim, &rig), COMOCAP_SUCCESS);
    comocap_tracker_config config = COMOCAP_TRACKER_CONFIG_INIT;
    EXPECT_EQ(comocap_tracker_create(rig, &config, &tracker), COMOCAP_SUCCESS) << comocap_rig_last_error(rig);
    EXPECT_EQ(comocap_retarget_create(tracker, nullptr, &retarget), COMOCAP_SUCCESS) << comocap_tracker_last_error(tracker);
  }
  ~Handshake() {
    comocap_retarget_destroy(retarget);
    comocap_tracker_destroy(tracker);
    comocap_rig_destroy(rig);
    comocap_sim_scenario_destroy(sim);
  }
  // One cycle: ranges into the tracker, advance, retarget.
  comocap_result step(double* t) {
    if (comocap_sim_scenario_step(sim, t) != COMOCAP_SUCCESS) return COMOCAP_END_OF_STREAM;
    uint32_t n = 0;
    comocap_sim_scenario_get_ranges(sim, 0, &n, nullptr);
    std::vector<comocap_range_measurement> ranges(n, COMOCAP_RANGE_MEASUREMENT_INIT);
    if (n) {
      EXPECT_EQ(comocap_sim_scenario_get_ranges(sim, n, &n, ranges.data()), COMOCAP_SUCCESS);
    }
    const comocap_result pushed = comocap_tracker_push_ranges(tracker, ranges.data(), n);
    EXPECT_TRUE(COMOCAP_SUCCEEDED(pushed)) << comocap_tracker_last_error(tracker);
    EXPECT_EQ(comocap_tracker_advance(tracker, *t), COMOCAP_SUCCESS) << comocap_tracker_last_error(tracker);
    return comocap_retarget_update(retarget);
  }
};

double hand_distance(comocap_avatar a, comocap_avatar b) {
  double p[2][3];
  comocap_avatar both[2] = {a, b};
  for (int i = 0; i < 2; ++i) {
    uint32_t n = 0;
    comocap_avatar_get_world_matrices(both[i], 0, &n, nullptr);
    std::vector<float> w(16 * n);
    EXPECT_EQ(comocap_avatar_get_world_matrices(both[i], n, &n, w.data()), COMOCAP_SUCCESS);
    int32_t hand = -1;
    comocap_avatar_get_bone_node(both[i], COMOCAP_BONE_RIGHT_HAND, &hand);
    for (int k = 0; k < 3; ++k) p[i][k] = w[16 * hand + 12 + k];
  }
  return std::sqrt((p[0][0] - p[1][0]) * (p[0][0] - p[1][0]) + (p[0][1] - p[1][1]) * (p[0][1] - p[1][1]) +
                   (p[0][2] - p[1][2]) * (p[0][2] - p[1][2]));
}

TEST(AvatarApi, HandshakeFromRangesToPosedAvatars) {
  Handshake h;
  comocap_result r;
  comocap_avatar male = load(kAvatars + "human-male.glb", nullptr, &r);
  ASSERT_EQ(r, COMOCAP_SUCCESS);
  comocap_avatar vrm = load(kAvatars + "cryptovoxels_vrm0.vrm", nullptr, &r);
  ASSERT_EQ(r, COMOCAP_SUCCESS);
  EXPECT_EQ(comocap_retarget_bind(h.retarget, male, 99), COMOCAP_ERROR_UNKNOWN_ID);
  ASSERT_EQ(comocap_retarget_bind(h.retarget, male, 1), COMOCAP_SUCCESS) << comocap_retarget_last_error(h.retarget);
  EXPECT_EQ(comocap_retarget_bind(h.retarget, male, 2), COMOCAP_ERROR_CALL_ORDER);  // already bound
  ASSERT_EQ(comocap_retarget_bind(h.retarget, vrm, 2), COMOCAP_SUCCESS) << comocap_retarget_last_error(h.retarget);
  comocap_retarget_site site = COMOCAP_RETARGET_SITE_INIT;
  EXPECT_EQ(comocap_retarget_set_site(h.retarget, 101, &site), COMOCAP_ERROR_CALL_ORDER);  // user 1 is bound
  EXPECT_EQ(comocap_retarget_set_site(h.retarget, 1000, &site), COMOCAP_ERROR_NOT_BODY_TRANSCEIVER);
  double joints[COMOCAP_BONE_COUNT * 3];
  uint32_t joint_count = 0;
  EXPECT_EQ(comocap_retarget_get_joint_positions(h.retarget, 1, COMOCAP_BONE_COUNT, &joint_count, joints), COMOCAP_ERROR_NOT_CALIBRATED);

  double t = 0, hand_err_sum = 0, contact_err_sum = 0;
  int not_ready = 0, posed = 0, contact_frames = 0;
  for (;;) {
    const comocap_result u = h.step(&t);
    if (u == COMOCAP_END_OF_STREAM) break;
    ASSERT_TRUE(COMOCAP_SUCCEEDED(u)) << comocap_retarget_last_error(h.retarget);
    if (u == COMOCAP_NOT_READY) {
      ++not_ready;
      continue;
    }
    ++posed;
    // The solved right wrist against the simulator's true skeleton.
    double pos[2][COMOCAP_BONE_COUNT * 3];
    for (uint32_t user = 1; user <= 2; ++user) {
      uint32_t n = 0;
      ASSERT_EQ(comocap_retarget_get_joint_positions(h.retarget, user, 0, &n, nullptr), COMOCAP_SUCCESS);
      ASSERT_EQ(n, static_cast<uint32_t>(COMOCAP_BONE_COUNT));  // the two-call idiom: the count first
      ASSERT_EQ(comocap_retarget_get_joint_positions(h.retarget, user, n - 1, &n, pos[user - 1]),
                COMOCAP_ERROR_SIZE_INSUFFICIENT);
      ASSERT_EQ(comocap_retarget_get_joint_positions(h.retarget, user, n, &n, pos[user - 1]), COMOCAP_SUCCESS);
      n = 0;
      comocap_sim_scenario_get_joints(h.sim, user, 0, &n, nullptr);
      std::vector<double> truth(3 * n);
      ASSERT_EQ(comocap_sim_scenario_get_joints(h.sim, user, n, &n, truth.data()), COMOCAP_SUCCESS);
      for (uint32_t j = 0; j < n; ++j)
        if (std::string(comocap_sim_scenario_joint_name(h.sim, user, j)) == "RightHand") {
          const double* e = &pos[user - 1][3 * COMOCAP_BONE_RIGHT_HAND];
          hand_err_sum += std::sqrt((e[0] - truth[3 * j]) * (e[0] - truth[3 * j]) + (e[1] - truth[3 * j + 1]) * (e[1] - truth[3 * j + 1]) +
                                    (e[2] - truth[3 * j + 2]) * (e[2] - truth[3 * j + 2]));
        }
    }
    const double* a = &pos[0][3 * COMOCAP_BONE_RIGHT_HAND];
    const double* b = &pos[1][3 * COMOCAP_BONE_RIGHT_HAND];
    const double tracked = std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
    if (tracked < 0.20) {  // the handshake: the two avatars' right hands as far apart as the people's
      ++contact_frames;
      contact_err_sum += std::abs(hand_distance(male, vrm) - tracked);
    }
  }
  EXPECT_GT(not_ready, 29);  // the 30-frame calibration window, plus the filter's start
  EXPECT_GT(posed, 200);
  EXPECT_LT(hand_err_sum / (2 * posed), 0.03);
  ASSERT_GT(contact_frames, 50);
  EXPECT_LT(contact_err_sum / contact_frames, 0.01);
  // Poses out: finite rotations and skinning matrices, in the documented sizes.
  uint32_t n = 0;
  ASSERT_EQ(comocap_avatar_get_local_transforms(vrm, 0, &n, nullptr, nullptr), COMOCAP_SUCCESS);
  std::vector<float> rot(4 * n), tr(3 * n);
  ASSERT_EQ(comocap_avatar_get_local_transforms(vrm, n, &n, rot.data(), tr.data()), COMOCAP_SUCCESS);
  for (uint32_t i = 0; i < n; ++i) {
    EXPECT_NEAR(rot[4 * i] * rot[4 * i] + rot[4 * i + 1] * rot[4 * i + 1] + rot[4 * i + 2] * rot[4 * i + 2] + rot[4 * i + 3] * rot[4 * i + 3], 1.0, 1e-4);
  }
  uint32_t m = 0;
  ASSERT_EQ(comocap_avatar_get_skinning_matrices(vrm, 0, 0, &m, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(m, 57u);
  std::vector<float> sk(16 * m);
  EXPECT_EQ(comocap_avatar_get_skinning_matrices(vrm, 0, 2, &m, sk.data()), COMOCAP_ERROR_SIZE_INSUFFICIENT);
  ASSERT_EQ(comocap_avatar_get_skinning_matrices(vrm, 0, m, &m, sk.data()), COMOCAP_SUCCESS);
  for (float v : sk) ASSERT_TRUE(std::isfinite(v));
  // Destroying a bound avatar unbinds it; the retarget goes on with the other.
  comocap_avatar_destroy(male);
  comocap_sim_scenario_reset(h.sim);
  EXPECT_TRUE(COMOCAP_SUCCEEDED(comocap_retarget_update(h.retarget))) << comocap_retarget_last_error(h.retarget);
  comocap_retarget_destroy(h.retarget);
  h.retarget = nullptr;
  EXPECT_EQ(comocap_avatar_get_local_transforms(vrm, n, &n, rot.data(), nullptr), COMOCAP_SUCCESS);  // keeps its last pose
  comocap_avatar_destroy(vrm);
}

TEST(AvatarApi, RetargetBadArguments) {
  Handshake h;
  comocap_retarget r = nullptr;
  comocap_retarget_config c = COMOCAP_RETARGET_CONFIG_INIT;
  c.release_distance = 0.1;  // below the contact distance
  EXPECT_EQ(comocap_retarget_create(h.tracker, &c, &r), COMOCAP_ERROR_CONFIG_INVALID);
  EXPECT_EQ(r, nullptr);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("release_distance"), std::string::npos);
  c = COMOCAP_RETARGET_CONFIG_INIT;
  c.type = COMOCAP_TYPE_TRACKER_CONFIG;
  EXPECT_EQ(comocap_retarget_create(h.tracker, &c, &r), COMOCAP_ERROR_STRUCTURE_TYPE);
  EXPECT_EQ(comocap_retarget_create(nullptr, nullptr, &r), COMOCAP_ERROR_HANDLE_INVALID);
  comocap_avatar empty = nullptr;
  ASSERT_EQ(comocap_avatar_create(&empty), COMOCAP_SUCCESS);
  EXPECT_EQ(comocap_retarget_bind(h.retarget, empty, 1), COMOCAP_ERROR_CALL_ORDER);
  comocap_retarget_site site = COMOCAP_RETARGET_SITE_INIT;
  site.offset[0] = NAN;
  EXPECT_EQ(comocap_retarget_set_site(h.retarget, 101, &site), COMOCAP_ERROR_NOT_FINITE);
  site.offset[0] = 0;
  site.bone = COMOCAP_BONE_UPPER_CHEST;
  EXPECT_EQ(comocap_retarget_set_site(h.retarget, 101, &site), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(comocap_retarget_set_site(h.retarget, 4242, &site), COMOCAP_ERROR_UNKNOWN_ID);
  EXPECT_EQ(comocap_retarget_update(nullptr), COMOCAP_ERROR_HANDLE_INVALID);
  comocap_avatar_destroy(empty);
  comocap_retarget_destroy(nullptr);
}

}  // namespace
