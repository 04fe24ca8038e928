// The plugin as a host sees it: loaded with dlopen, everything through the negotiated table.
// Negotiation and its refusals, the table's completeness and growth rule, the exports, and the
// inbox's contracts (full policy, refusals at drain, equivalence with pushing directly).
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "comocap/comocap_plugin.h"

namespace {

class Plugin : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    library_ = dlopen(COMOCAP_PLUGIN_PATH, RTLD_NOW | RTLD_LOCAL);
    ASSERT_NE(library_, nullptr) << dlerror();
    void* symbol = dlsym(library_, COMOCAP_PLUGIN_ENTRY_POINT_NAME);
    ASSERT_NE(symbol, nullptr);
    std::memcpy(&get_api_, &symbol, sizeof get_api_);
  }
  static void TearDownTestSuite() {
    if (library_) dlclose(library_);
    library_ = nullptr;
  }
  void SetUp() override {
    ASSERT_NE(get_api_, nullptr);
    ASSERT_EQ(get_api_(COMOCAP_PLUGIN_API_VERSION, &api_), COMOCAP_SUCCESS);
    ASSERT_NE(api_, nullptr);
  }

  // One user wearing four transceivers (ids 0-3) in a room with four anchors (ids 100-103).
  comocap_tracker make_tracker(uint32_t max_pending = 65536) {
    comocap_rig rig = nullptr;
    EXPECT_EQ(api_->rig_create(&rig), COMOCAP_SUCCESS);
    comocap_user_info user = COMOCAP_USER_INFO_INIT;
    user.user_id = 1;
    EXPECT_EQ(api_->rig_add_user(rig, &user), COMOCAP_SUCCESS);
    for (int i = 0; i < 4; ++i) {
      comocap_transceiver_info info = COMOCAP_TRANSCEIVER_INFO_INIT;
      info.transceiver_id = 100u + static_cast<uint32_t>(i);
      info.user_id = COMOCAP_ENVIRONMENT_USER;
      for (int a = 0; a < 3; ++a) info.position[a] = kAnchors[i][a];
      EXPECT_EQ(api_->rig_add_transceiver(rig, &info), COMOCAP_SUCCESS);
      info.transceiver_id = static_cast<uint32_t>(i);
      info.user_id = 1;
      EXPECT_EQ(api_->rig_add_transceiver(rig, &info), COMOCAP_SUCCESS);
    }
    comocap_tracker_config config = COMOCAP_TRACKER_CONFIG_INIT;
    config.max_pending = max_pending;
    comocap_tracker tracker = nullptr;
    EXPECT_EQ(api_->tracker_create(rig, &config, &tracker), COMOCAP_SUCCESS) << api_->rig_last_error(rig);
    api_->rig_destroy(rig);
    return tracker;
  }

  // The 16 exact ranges from the four body points to the four anchors at time t.
  static std::vector<comocap_range_measurement> frame(double t) {
    std::vector<comocap_range_measurement> out;
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) {
        comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
        const double dx = kBody[i][0] - kAnchors[j][0], dy = kBody[i][1] - kAnchors[j][1],
                     dz = kBody[i][2] - kAnchors[j][2];
        m.time = t;
        m.from_id = static_cast<uint32_t>(i);
        m.to_id = 100u + static_cast<uint32_t>(j);
        m.range = std::sqrt(dx * dx + dy * dy + dz * dz);
        m.sigma = 0.002;
        out.push_back(m);
      }
    }
    return out;
  }

  comocap_plugin_inbox make_inbox(comocap_tracker tracker, uint32_t capacity) {
    comocap_plugin_inbox_config config = COMOCAP_PLUGIN_INBOX_CONFIG_INIT;
    config.capacity = capacity;
    comocap_plugin_inbox inbox = nullptr;
    EXPECT_EQ(api_->inbox_create(tracker, &config, &inbox), COMOCAP_SUCCESS);
    return inbox;
  }

  comocap_plugin_inbox_stats stats(comocap_plugin_inbox inbox) {
    comocap_plugin_inbox_stats s = COMOCAP_PLUGIN_INBOX_STATS_INIT;
    EXPECT_EQ(api_->inbox_get_stats(inbox, &s), COMOCAP_SUCCESS);
    return s;
  }

  static constexpr double kAnchors[4][3] = {{0, 0, 0}, {4, 0, 0}, {0, 3, 0}, {0, 0, 4}};
  static constexpr double kBody[4][3] = {{1.0, 1.7, 1.0}, {1.2, 1.2, 1.0}, {0.8, 1.2, 1.0}, {1.0, 0.1, 1.1}};
  static void* library_;
  static comocap_plugin_get_api_fn get_api_;
  const comocap_plugin_api* api_ = nullptr;
};

void* Plugin::library_ = nullptr;
comocap_plugin_get_api_fn Plugin::get_api_ = nullptr;

/* ---- negotiation ----------------------------------------------------------------------------- */

TEST_F(Plugin, AnswersTheCurrentVersionWithTheWholeTable) {
  EXPECT_EQ(api_->version, COMOCAP_PLUGIN_API_VERSION);
  EXPECT_EQ(api_->struct_size, sizeof(comocap_plugin_api));
  EXPECT_EQ(api_->struct_size, COMOCAP_PLUGIN_API_SIZE_2_1);
  // Every member after the two header words is a function pointer and none is missing (the
  // layout itself is checked slot by slot at compile time: plugin/src/plugin_table.inc).
  const size_t functions = (api_->struct_size - offsetof(comocap_plugin_api, get_version)) / sizeof(void*);
  EXPECT_EQ(offsetof(comocap_plugin_api, get_version), 8u);
  EXPECT_EQ(8u + functions * sizeof(void*), sizeof(comocap_plugin_api));
  for (size_t i = 0; i < functions; ++i) {
    void* fn = nullptr;
    std::memcpy(&fn, reinterpret_cast<const char*>(api_) + offsetof(comocap_plugin_api, get_version) + i * sizeof(void*),
                sizeof fn);
    EXPECT_NE(fn, nullptr) << "table member " << i;
  }
  EXPECT_EQ(COMOCAP_VERSION_MAJOR(api_->get_version()), COMOCAP_VERSION_MAJOR(COMOCAP_HEADER_VERSION));
  EXPECT_STREQ(api_->result_to_string(COMOCAP_ERROR_QUEUE_FULL), "COMOCAP_ERROR_QUEUE_FULL");
  EXPECT_STREQ(api_->structure_type_to_string(COMOCAP_TYPE_PLUGIN_INBOX_STATS), "COMOCAP_TYPE_PLUGIN_INBOX_STATS");
  EXPECT_STREQ(api_->structure_type_to_string(static_cast<comocap_structure_type>(12345)), "COMOCAP_TYPE_UNKNOWN");
}

TEST_F(Plugin, AnswersTheHighestCompatibleMinorAndIgnoresThePatch) {
  const comocap_plugin_api* newer = nullptr;
  // A host from the future (minor 9) gets what this plugin has: minor 1, and can see it.
  ASSERT_EQ(get_api_(COMOCAP_MAKE_VERSION(2, 9, 3), &newer), COMOCAP_SUCCESS);
  EXPECT_EQ(newer->version, COMOCAP_MAKE_VERSION(2, 1, 0));
  EXPECT_EQ(newer->struct_size, COMOCAP_PLUGIN_API_SIZE_2_1);
  EXPECT_TRUE(COMOCAP_PLUGIN_API_HAS(newer, tracker_locate_relative));
  const comocap_plugin_api* patched = nullptr;
  ASSERT_EQ(get_api_(COMOCAP_MAKE_VERSION(2, 1, 77), &patched), COMOCAP_SUCCESS);
  EXPECT_EQ(patched->version, COMOCAP_MAKE_VERSION(2, 1, 0));
  EXPECT_EQ(patched, newer);  // one static table per minor
  // A 2.0 host gets the 2.0 prefix: everything but the locate calls, which stay NULL there.
  const comocap_plugin_api* old = nullptr;
  ASSERT_EQ(get_api_(COMOCAP_PLUGIN_API_VERSION_2_0, &old), COMOCAP_SUCCESS);
  EXPECT_EQ(old->version, COMOCAP_MAKE_VERSION(2, 0, 0));
  EXPECT_EQ(old->struct_size, COMOCAP_PLUGIN_API_SIZE_2_0);
  EXPECT_TRUE(COMOCAP_PLUGIN_API_HAS(old, scheduler_choose));
  EXPECT_FALSE(COMOCAP_PLUGIN_API_HAS(old, tracker_locate));
  EXPECT_EQ(old->tracker_locate, nullptr);
  EXPECT_EQ(std::memcmp(reinterpret_cast<const char*>(old) + 8, reinterpret_cast<const char*>(newer) + 8,
                        COMOCAP_PLUGIN_API_SIZE_2_0 - 8),
            0);
}

TEST_F(Plugin, RefusesAHostOfAnotherMajor) {
  // Table 2.0 retyped members of 1.x (the creation-failure and two-call changes): a 1.x host
  // would call them with the old arguments, so it is refused, with *out_api NULL.
  for (uint32_t v : {COMOCAP_MAKE_VERSION(1, 4, 0), COMOCAP_MAKE_VERSION(1, 0, 0), COMOCAP_MAKE_VERSION(3, 0, 0)}) {
    const comocap_plugin_api* api = reinterpret_cast<const comocap_plugin_api*>(this);
    EXPECT_EQ(get_api_(v, &api), COMOCAP_ERROR_VERSION_UNSUPPORTED);
    EXPECT_EQ(api, nullptr);
  }
  EXPECT_EQ(get_api_(COMOCAP_PLUGIN_API_VERSION, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
}

// The scheduler through the table: transceiver 2 left uninitialised is planned first, the
// two-call idiom works, and a misuse gets its code.
TEST_F(Plugin, SchedulesTransmittersThroughTheTable) {
  ASSERT_TRUE(COMOCAP_PLUGIN_API_HAS(api_, scheduler_choose));
  comocap_tracker tracker = make_tracker();
  const double v[3] = {0, 0, 0};
  for (uint32_t i : {0u, 1u, 3u}) {
    ASSERT_EQ(api_->tracker_set_initial_state(tracker, i, kBody[i], v, 0.01, 0.1), COMOCAP_SUCCESS);
  }
  comocap_scheduler scheduler = nullptr;
  ASSERT_EQ(api_->scheduler_create(tracker, &scheduler), COMOCAP_SUCCESS);
  comocap_schedule_info request = COMOCAP_SCHEDULE_INFO_INIT;
  request.slots = 2;
  uint32_t count = 0;
  ASSERT_EQ(api_->scheduler_choose(scheduler, &request, 0, &count, nullptr, nullptr), COMOCAP_SUCCESS);
  ASSERT_EQ(count, 2u);
  uint32_t ids[2] = {0, 0};
  double gains[2] = {0, 0};
  ASSERT_EQ(api_->scheduler_choose(scheduler, &request, 2, &count, ids, gains), COMOCAP_SUCCESS)
      << api_->scheduler_last_error(scheduler);
  EXPECT_EQ(ids[0], 2u);
  EXPECT_NE(ids[1], 2u);
  EXPECT_GT(gains[0], gains[1]);
  request.type = COMOCAP_TYPE_TRACKER_CONFIG;
  EXPECT_EQ(api_->scheduler_choose(scheduler, &request, 2, &count, ids, gains), COMOCAP_ERROR_STRUCTURE_TYPE);
  EXPECT_STRNE(api_->scheduler_last_error(scheduler), "");
  api_->scheduler_destroy(scheduler);
  api_->tracker_destroy(tracker);
}

TEST_F(Plugin, RunsTheSimulatorThroughTheTable) {
  ASSERT_TRUE(COMOCAP_PLUGIN_API_HAS(api_, sim_scenario_joint_name));
  const std::string dir = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/mocap/cmu/";
  comocap_sim_scenario scenario = nullptr;
  ASSERT_EQ(api_->sim_scenario_create_bvh((dir + "18_01.bvh").c_str(), (dir + "19_01.bvh").c_str(), nullptr,
                                          &scenario),
            COMOCAP_SUCCESS)
      << api_->thread_last_error();
  comocap_sim_info info = COMOCAP_SIM_INFO_INIT;
  ASSERT_EQ(api_->sim_scenario_get_info(scenario, &info), COMOCAP_SUCCESS);
  EXPECT_EQ(info.users, 2u);
  EXPECT_EQ(info.body_transceivers, 26u);
  EXPECT_EQ(info.environment_transceivers, 4u);
  comocap_rig rig = nullptr;
  ASSERT_EQ(api_->sim_scenario_create_rig(scenario, &rig), COMOCAP_SUCCESS);
  uint32_t users = 0, body = 0, env = 0;
  ASSERT_EQ(api_->rig_get_counts(rig, &users, &body, &env), COMOCAP_SUCCESS);
  EXPECT_EQ(body, 26u);
  api_->rig_destroy(rig);
  // Before the first step there are no ranges; after it, 429 for two people in room4.
  uint32_t count = 0;
  EXPECT_EQ(api_->sim_scenario_get_ranges(scenario, 0, &count, nullptr), COMOCAP_ERROR_CALL_ORDER);
  double t = -1.0;
  ASSERT_EQ(api_->sim_scenario_step(scenario, &t), COMOCAP_SUCCESS);
  ASSERT_EQ(api_->sim_scenario_get_ranges(scenario, 0, &count, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(count, 429u);
  EXPECT_NE(api_->sim_scenario_joint_name(scenario, 1, 0), nullptr);
  EXPECT_EQ(api_->sim_scenario_joint_name(scenario, 99, 0), nullptr);
  api_->sim_scenario_destroy(scenario);
  api_->sim_scenario_destroy(nullptr);  // a no-op
  // A missing file: refused with a message naming it, and no scenario.
  scenario = reinterpret_cast<comocap_sim_scenario>(&count);
  EXPECT_EQ(api_->sim_scenario_create_bvh((dir + "no-such.bvh").c_str(), (dir + "19_01.bvh").c_str(), nullptr,
                                          &scenario),
            COMOCAP_ERROR_FILE_IO);
  EXPECT_EQ(scenario, nullptr);
  EXPECT_NE(std::string(api_->thread_last_error()).find("no-such.bvh"), std::string::npos) << api_->thread_last_error();
}

TEST_F(Plugin, RetargetsTheHandshakeOntoAnAvatarThroughTheTable) {
  ASSERT_TRUE(COMOCAP_PLUGIN_API_HAS(api_, retarget_get_joint_positions));
  const std::string data = std::string(COMOCAP_SAMPLE_DATA_DIR);
  comocap_sim_scenario scenario = nullptr;
  ASSERT_EQ(api_->sim_scenario_create_bvh((data + "/mocap/cmu/18_01.bvh").c_str(),
                                          (data + "/mocap/cmu/19_01.bvh").c_str(), nullptr, &scenario),
            COMOCAP_SUCCESS)
      << api_->thread_last_error();
  comocap_rig rig = nullptr;
  ASSERT_EQ(api_->sim_scenario_create_rig(scenario, &rig), COMOCAP_SUCCESS);
  comocap_tracker tracker = nullptr;
  ASSERT_EQ(api_->tracker_create(rig, nullptr, &tracker), COMOCAP_SUCCESS) << api_->rig_last_error(rig);
  api_->rig_destroy(rig);

  comocap_avatar avatar = nullptr;
  ASSERT_EQ(api_->avatar_create(&avatar), COMOCAP_SUCCESS);
  comocap_avatar_load_info load = COMOCAP_AVATAR_LOAD_INFO_INIT;
  const std::string missing = data + "/avatars/no-such.glb";
  load.path = missing.c_str();
  EXPECT_LT(api_->avatar_load(avatar, &load), 0);
  EXPECT_NE(std::string(api_->avatar_last_error(avatar)).find("no-such.glb"), std::string::npos)
      << api_->avatar_last_error(avatar);
  const std::string glb = data + "/avatars/human-male.glb";
  load.path = glb.c_str();
  ASSERT_EQ(api_->avatar_load(avatar, &load), COMOCAP_SUCCESS) << api_->avatar_last_error(avatar);
  int32_t hand = -1;
  ASSERT_EQ(api_->avatar_get_bone_node(avatar, COMOCAP_BONE_RIGHT_HAND, &hand), COMOCAP_SUCCESS);
  EXPECT_GE(hand, 0);

  comocap_retarget retarget = nullptr;
  ASSERT_EQ(api_->retarget_create(tracker, nullptr, &retarget), COMOCAP_SUCCESS) << api_->tracker_last_error(tracker);
  ASSERT_EQ(api_->retarget_bind(retarget, avatar, 1), COMOCAP_SUCCESS) << api_->retarget_last_error(retarget);
  // Track and retarget until the user is calibrated and posed (30 frames of estimates by default).
  std::vector<comocap_range_measurement> ranges;
  comocap_result posed = COMOCAP_NOT_READY;
  double t = 0.0;
  for (int cycle = 0; cycle < 150 && posed != COMOCAP_SUCCESS; ++cycle) {
    ASSERT_EQ(api_->sim_scenario_step(scenario, &t), COMOCAP_SUCCESS);
    uint32_t count = 0;
    ASSERT_EQ(api_->sim_scenario_get_ranges(scenario, 0, &count, nullptr), COMOCAP_SUCCESS);
    comocap_range_measurement init = COMOCAP_RANGE_MEASUREMENT_INIT;
    ranges.assign(count, init);
    ASSERT_EQ(api_->sim_scenario_get_ranges(scenario, count, &count, ranges.data()), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->tracker_push_ranges(tracker, ranges.data(), count), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->tracker_advance(tracker, t), COMOCAP_SUCCESS);
    posed = api_->retarget_update(retarget);
    ASSERT_GE(posed, 0) << api_->retarget_last_error(retarget);
  }
  ASSERT_EQ(posed, COMOCAP_SUCCESS) << "not posed within 150 cycles";
  // The solved right hand is near A's true right-wrist joint (RightHand), within a few cm.
  double joints[COMOCAP_BONE_COUNT * 3];
  uint32_t bone_count = 0;
  ASSERT_EQ(api_->retarget_get_joint_positions(retarget, 1, COMOCAP_BONE_COUNT, &bone_count, joints), COMOCAP_SUCCESS);
  ASSERT_EQ(bone_count, static_cast<uint32_t>(COMOCAP_BONE_COUNT));
  uint32_t joint_count = 0;
  ASSERT_EQ(api_->sim_scenario_get_joints(scenario, 1, 0, &joint_count, nullptr), COMOCAP_SUCCESS);
  std::vector<double> xyz(3 * joint_count);
  ASSERT_EQ(api_->sim_scenario_get_joints(scenario, 1, joint_count, &joint_count, xyz.data()), COMOCAP_SUCCESS);
  int right_hand = -1;
  for (uint32_t j = 0; j < joint_count; ++j) {
    const char* name = api_->sim_scenario_joint_name(scenario, 1, j);
    if (name && std::string(name) == "RightHand") right_hand = static_cast<int>(j);
  }
  ASSERT_GE(right_hand, 0);
  double sq = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double d = joints[3 * COMOCAP_BONE_RIGHT_HAND + a] - xyz[3 * right_hand + a];
    sq += d * d;
  }
  EXPECT_LT(std::sqrt(sq), 0.10) << "solved right hand " << std::sqrt(sq) << " m from the true joint";
  uint32_t nodes = 0;
  ASSERT_EQ(api_->avatar_get_world_matrices(avatar, 0, &nodes, nullptr), COMOCAP_SUCCESS);
  EXPECT_GT(nodes, 0u);
  api_->retarget_destroy(retarget);
  api_->avatar_destroy(avatar);
  api_->tracker_destroy(tracker);
  api_->sim_scenario_destroy(scenario);
}

// The handshake's ranges sent as datagrams of the wire format into a "push:" source that applies
// them to a tracker (stepped), recorded on the way, all through the table; then read back.
TEST_F(Plugin, StreamsTheHandshakeThroughASourceAndARecorder) {
  ASSERT_TRUE(COMOCAP_PLUGIN_API_HAS(api_, encode_ranges));
  const std::string data = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/mocap/cmu/";
  comocap_sim_scenario scenario = nullptr;
  ASSERT_EQ(api_->sim_scenario_create_bvh((data + "18_01.bvh").c_str(), (data + "19_01.bvh").c_str(), nullptr,
                                          &scenario),
            COMOCAP_SUCCESS)
      << api_->thread_last_error();
  comocap_rig rig = nullptr;
  ASSERT_EQ(api_->sim_scenario_create_rig(scenario, &rig), COMOCAP_SUCCESS);
  comocap_tracker streamed = nullptr, direct = nullptr;
  ASSERT_EQ(api_->tracker_create(rig, nullptr, &streamed), COMOCAP_SUCCESS);
  ASSERT_EQ(api_->tracker_create(rig, nullptr, &direct), COMOCAP_SUCCESS);
  const std::string recording = ::testing::TempDir() + "plugin_handshake.ccrec";
  comocap_recorder recorder = nullptr;
  ASSERT_EQ(api_->recorder_create(recording.c_str(), rig, nullptr, &recorder), COMOCAP_SUCCESS)
      << api_->thread_last_error();
  api_->rig_destroy(rig);

  comocap_source source = nullptr;
  EXPECT_LT(api_->source_create("gopher://nowhere", nullptr, &source), 0);
  EXPECT_STRNE(api_->thread_last_error(), "");
  ASSERT_EQ(api_->source_create("push:", nullptr, &source), COMOCAP_SUCCESS) << api_->thread_last_error();
  ASSERT_EQ(api_->source_attach(source, streamed), COMOCAP_SUCCESS) << api_->source_last_error(source);
  ASSERT_EQ(api_->source_set_recorder(source, recorder), COMOCAP_SUCCESS) << api_->source_last_error(source);

  const int cycles = 60;
  std::vector<comocap_range_measurement> ranges;
  std::vector<unsigned char> datagram(65536);
  uint64_t sent = 0, applied_total = 0;
  double t = 0.0;
  for (int cycle = 1; cycle <= cycles; ++cycle) {
    ASSERT_EQ(api_->sim_scenario_step(scenario, &t), COMOCAP_SUCCESS);
    uint32_t count = 0;
    ASSERT_EQ(api_->sim_scenario_get_ranges(scenario, 0, &count, nullptr), COMOCAP_SUCCESS);
    comocap_range_measurement init = COMOCAP_RANGE_MEASUREMENT_INIT;
    ranges.assign(count, init);
    ASSERT_EQ(api_->sim_scenario_get_ranges(scenario, count, &count, ranges.data()), COMOCAP_SUCCESS);
    size_t size = 0;
    ASSERT_EQ(api_->encode_ranges(1, static_cast<uint32_t>(cycle), ranges.data(), count, datagram.data(),
                                  datagram.size(), &size),
              COMOCAP_SUCCESS);
    ASSERT_EQ(api_->source_push_datagram(source, datagram.data(), size), COMOCAP_SUCCESS)
        << api_->source_last_error(source);
    sent += count;
    uint32_t applied = 0;
    ASSERT_GE(api_->source_drain(source, 0, &applied), 0) << api_->source_last_error(source);
    applied_total += applied;
    ASSERT_EQ(api_->tracker_push_ranges(direct, ranges.data(), count), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->tracker_advance(direct, t), COMOCAP_SUCCESS);
  }
  uint32_t applied = 0;
  ASSERT_GE(api_->source_finish(source, &applied), 0) << api_->source_last_error(source);
  applied_total += applied;
  EXPECT_EQ(applied_total, sent);
  comocap_source_totals totals = COMOCAP_SOURCE_TOTALS_INIT;
  ASSERT_EQ(api_->source_get_totals(source, &totals), COMOCAP_SUCCESS);
  EXPECT_EQ(totals.datagrams, static_cast<uint64_t>(cycles));
  EXPECT_EQ(totals.all.applied, sent);
  EXPECT_EQ(totals.all.malformed, 0u);
  // A corrupted datagram is refused and counted, and changes nothing else.
  datagram[datagram.size() / 2] ^= 0xFF;
  EXPECT_LT(api_->source_push_datagram(source, datagram.data(), 8), 0);
  // The streamed tracker reached the last cycle and agrees with feeding the ranges directly.
  EXPECT_DOUBLE_EQ(api_->tracker_time(streamed), t);
  double worst = 0.0;
  for (uint32_t id : {100u, 108u, 200u, 208u}) {
    comocap_transceiver_state a = COMOCAP_TRANSCEIVER_STATE_INIT, b = COMOCAP_TRANSCEIVER_STATE_INIT;
    ASSERT_EQ(api_->tracker_get_state(streamed, id, &a), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->tracker_get_state(direct, id, &b), COMOCAP_SUCCESS);
    for (int k = 0; k < 3; ++k) worst = std::max(worst, std::fabs(a.position[k] - b.position[k]));
  }
  EXPECT_LT(worst, 1e-6) << "streamed vs direct estimates differ by " << worst << " m";
  std::printf("streamed vs direct: %llu ranges in %d datagrams, largest position difference %g m\n",
              static_cast<unsigned long long>(sent), cycles, worst);

  ASSERT_EQ(api_->source_set_recorder(source, nullptr), COMOCAP_SUCCESS);
  uint64_t records = 0;
  ASSERT_EQ(api_->recorder_flush(recorder), COMOCAP_SUCCESS) << api_->recorder_last_error(recorder);
  ASSERT_EQ(api_->recorder_get_counts(recorder, nullptr, &records), COMOCAP_SUCCESS);
  EXPECT_EQ(records, sent);
  api_->source_destroy(source);
  api_->recorder_destroy(recorder);

  // The recording opens as a file source with the scenario's rig.
  comocap_source file = nullptr;
  ASSERT_EQ(api_->source_create(("file://" + recording).c_str(), nullptr, &file), COMOCAP_SUCCESS)
      << api_->thread_last_error();
  comocap_rig replayed = nullptr;
  ASSERT_EQ(api_->rig_create(&replayed), COMOCAP_SUCCESS);
  ASSERT_EQ(api_->source_get_rig(file, replayed), COMOCAP_SUCCESS) << api_->source_last_error(file);
  uint32_t users = 0, body = 0, env = 0;
  ASSERT_EQ(api_->rig_get_counts(replayed, &users, &body, &env), COMOCAP_SUCCESS);
  EXPECT_EQ(users, 2u);
  EXPECT_EQ(body, 26u);
  EXPECT_EQ(env, 4u);
  api_->rig_destroy(replayed);
  api_->source_destroy(file);
  api_->tracker_destroy(streamed);
  api_->tracker_destroy(direct);
  api_->sim_scenario_destroy(scenario);
}

TEST_F(Plugin, RefusesAnotherMajorAndClearsTheOutPointer) {
  const comocap_plugin_api* out = api_;
  EXPECT_EQ(get_api_(COMOCAP_MAKE_VERSION(3, 0, 0), &out), COMOCAP_ERROR_VERSION_UNSUPPORTED);
  EXPECT_EQ(out, nullptr);
  out = api_;
  // The library's own version (0.1.0) is not a table version: a host mixing them up is refused.
  EXPECT_EQ(get_api_(COMOCAP_HEADER_VERSION, &out), COMOCAP_ERROR_VERSION_UNSUPPORTED);
  EXPECT_EQ(out, nullptr);
  EXPECT_EQ(get_api_(COMOCAP_MAKE_VERSION(1023, 1023, 4095), &out), COMOCAP_ERROR_VERSION_UNSUPPORTED);
}

TEST_F(Plugin, RefusesANullOutPointer) {
  EXPECT_EQ(get_api_(COMOCAP_PLUGIN_API_VERSION, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
}

TEST_F(Plugin, HasMacroTellsWhatAnOlderTableCovers) {
  // A plugin of an older minor fills a shorter prefix: the macro stops at its end.
  comocap_plugin_api shorter = *api_;
  shorter.struct_size = static_cast<uint32_t>(offsetof(comocap_plugin_api, inbox_create));
  EXPECT_TRUE(COMOCAP_PLUGIN_API_HAS(&shorter, tracker_get_user_status));
  EXPECT_FALSE(COMOCAP_PLUGIN_API_HAS(&shorter, inbox_create));
  EXPECT_FALSE(COMOCAP_PLUGIN_API_HAS(static_cast<const comocap_plugin_api*>(nullptr), get_version));
}

TEST_F(Plugin, ExportsOnlyTheEntryPoint) {
  EXPECT_EQ(dlsym(library_, "comocap_tracker_create"), nullptr);
  EXPECT_EQ(dlsym(library_, "comocap_rig_create"), nullptr);
  EXPECT_EQ(dlsym(library_, "comocap_get_version"), nullptr);
}

/* ---- the C API behind the table ------------------------------------------------------------- */

TEST_F(Plugin, TracksThroughTheTableWithMessages) {
  comocap_tracker tracker = make_tracker();
  ASSERT_NE(tracker, nullptr);
  for (int step = 1; step <= 20; ++step) {
    const auto batch = frame(0.01 * step);
    ASSERT_EQ(api_->tracker_push_ranges(tracker, batch.data(), static_cast<uint32_t>(batch.size())), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->tracker_advance(tracker, 0.01 * step), COMOCAP_SUCCESS);
  }
  comocap_transceiver_state state = COMOCAP_TRANSCEIVER_STATE_INIT;
  ASSERT_EQ(api_->tracker_get_state(tracker, 0, &state), COMOCAP_SUCCESS);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(state.position[a], kBody[0][a], 0.01);
  // A failed call through the table leaves its message on the handle.
  comocap_range_measurement bad = frame(0.3)[0];
  bad.to_id = 999;
  EXPECT_EQ(api_->tracker_push_ranges(tracker, &bad, 1), COMOCAP_ERROR_UNKNOWN_ID);
  EXPECT_NE(std::string(api_->tracker_last_error(tracker)).find("999"), std::string::npos)
      << api_->tracker_last_error(tracker);
  api_->tracker_destroy(tracker);
  api_->tracker_destroy(nullptr);
  api_->rig_destroy(nullptr);
}

/* ---- the inbox ---------------------------------------------------------------------------------- */

TEST_F(Plugin, InboxCreateRefusesBadArguments) {
  comocap_tracker tracker = make_tracker();
  comocap_plugin_inbox inbox = reinterpret_cast<comocap_plugin_inbox>(this);
  EXPECT_EQ(api_->inbox_create(tracker, nullptr, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(api_->inbox_create(nullptr, nullptr, &inbox), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(inbox, nullptr);
  comocap_plugin_inbox_config config = COMOCAP_PLUGIN_INBOX_CONFIG_INIT;
  config.type = COMOCAP_TYPE_TRACKER_CONFIG;
  EXPECT_EQ(api_->inbox_create(tracker, &config, &inbox), COMOCAP_ERROR_STRUCTURE_TYPE);
  config = COMOCAP_PLUGIN_INBOX_CONFIG_INIT;
  config.capacity = 0;
  EXPECT_EQ(api_->inbox_create(tracker, &config, &inbox), COMOCAP_ERROR_CONFIG_INVALID);
  config.capacity = 16777217u;
  EXPECT_EQ(api_->inbox_create(tracker, &config, &inbox), COMOCAP_ERROR_CONFIG_INVALID);
  EXPECT_EQ(inbox, nullptr);
  EXPECT_EQ(api_->inbox_create(tracker, nullptr, &inbox), COMOCAP_SUCCESS);  // defaults
  EXPECT_EQ(stats(inbox).capacity, 8192u);
  api_->inbox_destroy(inbox);
  api_->inbox_destroy(nullptr);
  api_->tracker_destroy(tracker);
}

TEST_F(Plugin, InboxRefusesAWholeBatchWhenFullAndCountsIt) {
  comocap_tracker tracker = make_tracker();
  comocap_plugin_inbox inbox = make_inbox(tracker, 20);
  const auto batch = frame(0.01);  // 16 ranges
  EXPECT_EQ(api_->inbox_push_ranges(inbox, batch.data(), 16), COMOCAP_SUCCESS);
  EXPECT_EQ(api_->inbox_push_ranges(inbox, batch.data(), 5), COMOCAP_ERROR_QUEUE_FULL);  // 21 > 20
  EXPECT_EQ(api_->inbox_push_ranges(inbox, batch.data(), 4), COMOCAP_SUCCESS);           // exactly full
  EXPECT_EQ(api_->inbox_push_ranges(inbox, batch.data(), 1), COMOCAP_ERROR_QUEUE_FULL);
  comocap_plugin_inbox_stats s = stats(inbox);
  EXPECT_EQ(s.pushed, 20u);
  EXPECT_EQ(s.dropped, 6u);
  EXPECT_EQ(s.dropped_batches, 2u);
  EXPECT_EQ(s.queued, 20u);
  EXPECT_EQ(s.high_water, 20u);
  uint32_t delivered = 0, refused = 99;
  EXPECT_EQ(api_->inbox_drain(inbox, &delivered, &refused), COMOCAP_SUCCESS);
  EXPECT_EQ(delivered, 20u);
  EXPECT_EQ(refused, 0u);
  // Drained: room again. A batch larger than the capacity never fits.
  EXPECT_EQ(stats(inbox).queued, 0u);
  const auto two = frame(0.02), three = frame(0.03);
  std::vector<comocap_range_measurement> big(two);
  big.insert(big.end(), three.begin(), three.end());
  EXPECT_EQ(api_->inbox_push_ranges(inbox, big.data(), static_cast<uint32_t>(big.size())), COMOCAP_ERROR_QUEUE_FULL);
  s = stats(inbox);
  EXPECT_EQ(s.delivered, 20u);
  EXPECT_EQ(s.dropped, 38u);
  EXPECT_EQ(s.queued, 0u);
  api_->inbox_destroy(inbox);
  api_->tracker_destroy(tracker);
}

TEST_F(Plugin, InboxPushRefusesBadArgumentsAndQueuesNothing) {
  comocap_tracker tracker = make_tracker();
  comocap_plugin_inbox inbox = make_inbox(tracker, 64);
  auto batch = frame(0.01);
  EXPECT_EQ(api_->inbox_push_ranges(nullptr, batch.data(), 1), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(api_->inbox_push_ranges(inbox, nullptr, 3), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(api_->inbox_push_ranges(inbox, nullptr, 0), COMOCAP_SUCCESS);
  batch[7].type = COMOCAP_TYPE_POSITION_FIX;
  EXPECT_EQ(api_->inbox_push_ranges(inbox, batch.data(), 16), COMOCAP_ERROR_STRUCTURE_TYPE);
  const comocap_plugin_inbox_stats s = stats(inbox);
  EXPECT_EQ(s.pushed, 0u);
  EXPECT_EQ(s.dropped, 0u);
  EXPECT_EQ(s.queued, 0u);
  comocap_plugin_inbox_stats wrong = COMOCAP_PLUGIN_INBOX_STATS_INIT;
  wrong.type = COMOCAP_TYPE_STEP_DIAGNOSTICS;
  EXPECT_EQ(api_->inbox_get_stats(inbox, &wrong), COMOCAP_ERROR_STRUCTURE_TYPE);
  EXPECT_EQ(api_->inbox_get_stats(inbox, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(api_->inbox_get_stats(nullptr, &wrong), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(api_->inbox_drain(nullptr, nullptr, nullptr), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_STREQ(api_->inbox_last_error(nullptr), "invalid comocap_plugin_inbox handle (NULL)");
  api_->inbox_destroy(inbox);
  api_->tracker_destroy(tracker);
}

// Every inbox member, given a destroyed inbox, forged values, a tracker handle, or NULL: refused
// without the value being dereferenced (make sanitize runs this under AddressSanitizer). The
// table's members that take an inbox are read from the header, so a new one must be added here.
TEST_F(Plugin, InboxMembersRefuseDestroyedForgedAndWrongTypeHandles) {
  comocap_tracker tracker = make_tracker();
  comocap_plugin_inbox dead = make_inbox(tracker, 16);
  api_->inbox_destroy(dead);
  comocap_plugin_inbox live = make_inbox(tracker, 16);
  const auto batch = frame(0.01);
  ASSERT_EQ(api_->inbox_push_ranges(live, batch.data(), 4), COMOCAP_SUCCESS);
  unsigned char stack_object[256];
  std::memset(stack_object, 0xC5, sizeof stack_object);
  const std::vector<std::pair<std::string, uintptr_t>> bad = {
      {"destroyed", reinterpret_cast<uintptr_t>(dead)},
      {"a stack object", reinterpret_cast<uintptr_t>(stack_object)},
      {"random bits", uintptr_t(0x5a5a1234u)},
      {"all bits", ~uintptr_t(0)},
      {"a tracker", reinterpret_cast<uintptr_t>(tracker)},
      {"NULL", 0}};
  std::set<std::string> covered;
  for (const auto& [what, value] : bad) {
    SCOPED_TRACE(what);
    const auto h = reinterpret_cast<comocap_plugin_inbox>(value);
    EXPECT_EQ(api_->inbox_push_ranges(h, batch.data(), 1), COMOCAP_ERROR_HANDLE_INVALID);
    covered.insert("inbox_push_ranges");
    uint32_t delivered = 9, refused = 9;
    EXPECT_EQ(api_->inbox_drain(h, &delivered, &refused), COMOCAP_ERROR_HANDLE_INVALID);
    EXPECT_EQ(delivered, 0u);
    covered.insert("inbox_drain");
    comocap_plugin_inbox_stats st = COMOCAP_PLUGIN_INBOX_STATS_INIT;
    EXPECT_EQ(api_->inbox_get_stats(h, &st), COMOCAP_ERROR_HANDLE_INVALID);
    covered.insert("inbox_get_stats");
    ASSERT_NE(api_->inbox_last_error(h), nullptr);
    EXPECT_NE(std::string(api_->inbox_last_error(h)).find("invalid comocap_plugin_inbox handle"), std::string::npos);
    covered.insert("inbox_last_error");
    api_->inbox_destroy(h);  // harmless
    covered.insert("inbox_destroy");
    // An inbox handle where a tracker is expected is refused too.
    comocap_plugin_inbox made = reinterpret_cast<comocap_plugin_inbox>(this);
    if (value != reinterpret_cast<uintptr_t>(tracker)) {
      EXPECT_EQ(api_->inbox_create(reinterpret_cast<comocap_tracker>(value), nullptr, &made), COMOCAP_ERROR_HANDLE_INVALID);
      EXPECT_EQ(made, nullptr);
    }
    covered.insert("inbox_create");
  }
  EXPECT_EQ(api_->tracker_advance(reinterpret_cast<comocap_tracker>(live), 1.0), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_STREQ(api_->inbox_last_error(dead), "invalid comocap_plugin_inbox handle (destroyed)");
  // Nothing live was touched: the live inbox still holds its four ranges, the tracker works.
  EXPECT_EQ(stats(live).queued, 4u);
  uint32_t delivered = 0;
  EXPECT_EQ(api_->inbox_drain(live, &delivered, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(delivered, 4u);
  // A live inbox whose tracker was destroyed: the tracker calls refuse it, the drain counts them.
  ASSERT_EQ(api_->inbox_push_ranges(live, batch.data(), 2), COMOCAP_SUCCESS);
  api_->tracker_destroy(tracker);
  uint32_t refused = 0;
  EXPECT_EQ(api_->inbox_drain(live, &delivered, &refused), COMOCAP_SUCCESS);
  EXPECT_EQ(refused, 2u);
  EXPECT_EQ(stats(live).last_refusal, COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_NE(std::string(api_->inbox_last_error(live)).find("destroyed"), std::string::npos) << api_->inbox_last_error(live);
  EXPECT_EQ(api_->tracker_advance(tracker, 1.0), COMOCAP_ERROR_HANDLE_INVALID);
  api_->inbox_destroy(live);
  // Every table member that takes an inbox was called above.
  std::ifstream in(COMOCAP_PLUGIN_HEADER);
  ASSERT_TRUE(in) << COMOCAP_PLUGIN_HEADER;
  std::stringstream text;
  text << in.rdbuf();
  const std::string header = text.str();
  const std::regex member(R"(\(\*(inbox_\w+)\)\(([^)]*)\))");
  size_t members = 0;
  for (std::sregex_iterator it(header.begin(), header.end(), member), end; it != end; ++it) {
    const std::string params = (*it)[2].str();
    if (params.find("comocap_plugin_inbox inbox") == std::string::npos &&
        params.find("comocap_tracker tracker") == std::string::npos)
      continue;
    ++members;
    EXPECT_EQ(covered.count((*it)[1].str()), 1u) << (*it)[1].str() << " takes a handle and is not covered";
  }
  EXPECT_EQ(members, 6u);
}

TEST_F(Plugin, InboxDrainLosesOnlyTheRangesTheTrackerRefuses) {
  comocap_tracker tracker = make_tracker();
  comocap_plugin_inbox inbox = make_inbox(tracker, 64);
  auto batch = frame(0.01);
  batch[3].to_id = 4242;    // unknown transceiver
  batch[9].range = -1.0;    // negative range
  ASSERT_EQ(api_->inbox_push_ranges(inbox, batch.data(), 16), COMOCAP_SUCCESS);
  uint32_t delivered = 0, refused = 0;
  EXPECT_EQ(api_->inbox_drain(inbox, &delivered, &refused), COMOCAP_SUCCESS);
  EXPECT_EQ(delivered, 14u);
  EXPECT_EQ(refused, 2u);
  const std::string message = api_->inbox_last_error(inbox);
  EXPECT_NE(message.find("range 0->4242"), std::string::npos) << message;
  comocap_plugin_inbox_stats s = stats(inbox);
  EXPECT_EQ(s.delivered, 14u);
  EXPECT_EQ(s.refused, 2u);
  EXPECT_EQ(s.last_refusal, COMOCAP_ERROR_UNKNOWN_ID);
  // The 14 reached the tracker: advancing uses them.
  ASSERT_EQ(api_->tracker_advance(tracker, 0.01), COMOCAP_SUCCESS);
  comocap_step_diagnostics d = COMOCAP_STEP_DIAGNOSTICS_INIT;
  ASSERT_EQ(api_->tracker_get_diagnostics(tracker, &d), COMOCAP_SUCCESS);
  EXPECT_EQ(d.offered, 14u);
  // A clean drain clears the message; an empty one too.
  const auto next = frame(0.02);
  ASSERT_EQ(api_->inbox_push_ranges(inbox, next.data(), 16), COMOCAP_SUCCESS);
  EXPECT_EQ(api_->inbox_drain(inbox, &delivered, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(delivered, 16u);
  EXPECT_STREQ(api_->inbox_last_error(inbox), "");
  EXPECT_EQ(api_->inbox_drain(inbox, &delivered, &refused), COMOCAP_SUCCESS);
  EXPECT_EQ(delivered, 0u);
  EXPECT_EQ(refused, 0u);
  api_->inbox_destroy(inbox);
  api_->tracker_destroy(tracker);
}

TEST_F(Plugin, InboxDrainCountsWhatTheTrackersQueueCannotHold) {
  comocap_tracker tracker = make_tracker(/*max_pending=*/10);
  comocap_plugin_inbox inbox = make_inbox(tracker, 64);
  const auto batch = frame(0.01);
  ASSERT_EQ(api_->inbox_push_ranges(inbox, batch.data(), 16), COMOCAP_SUCCESS);
  uint32_t delivered = 0, refused = 0;
  EXPECT_EQ(api_->inbox_drain(inbox, &delivered, &refused), COMOCAP_SUCCESS);
  EXPECT_EQ(delivered, 10u);
  EXPECT_EQ(refused, 6u);
  EXPECT_EQ(stats(inbox).last_refusal, COMOCAP_ERROR_QUEUE_FULL);
  api_->inbox_destroy(inbox);
  api_->tracker_destroy(tracker);
}

TEST_F(Plugin, InboxGivesTheSameEstimatesAsPushingDirectly) {
  comocap_tracker direct = make_tracker(), fed = make_tracker();
  comocap_plugin_inbox inbox = make_inbox(fed, 256);
  int dummy = 0;
  for (int step = 1; step <= 30; ++step) {
    const double t = 0.01 * step;
    auto batch = frame(t);
    batch[0].sigma = 0.001 * (1 + step % 3);
    ASSERT_EQ(api_->tracker_push_ranges(direct, batch.data(), 16), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->tracker_advance(direct, t), COMOCAP_SUCCESS);
    for (auto& m : batch) m.next = &dummy;  // not followed, not kept
    // In two pushes, so batches are joined in the inbox.
    ASSERT_EQ(api_->inbox_push_ranges(inbox, batch.data(), 7), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->inbox_push_ranges(inbox, batch.data() + 7, 9), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->inbox_drain(inbox, nullptr, nullptr), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->tracker_advance(fed, t), COMOCAP_SUCCESS);
  }
  for (uint32_t id = 0; id < 4; ++id) {
    comocap_transceiver_state a = COMOCAP_TRANSCEIVER_STATE_INIT, b = COMOCAP_TRANSCEIVER_STATE_INIT;
    ASSERT_EQ(api_->tracker_get_state(direct, id, &a), COMOCAP_SUCCESS);
    ASSERT_EQ(api_->tracker_get_state(fed, id, &b), COMOCAP_SUCCESS);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(a.position[k], b.position[k]);
    for (int k = 0; k < 9; ++k) EXPECT_EQ(a.position_covariance[k], b.position_covariance[k]);
  }
  api_->inbox_destroy(inbox);
  api_->tracker_destroy(fed);
  api_->tracker_destroy(direct);
}

}  // namespace
