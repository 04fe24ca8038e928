// Every public call of the shared library in normal use works on a 256 KB thread stack (what
// engines often give their worker threads): loading each shipped avatar, the CMU handshake BVH
// through the simulator, rig and tracker (every method and covariance structure), tracking the
// simulated handshake, retargeting and posing avatars, the scheduler, and the I/O calls (push
// source, recorder, replay from file). Each step runs on its own small-stack thread and prints how
// much of the stack it used; an overflow names the step (tests/common/small_stack.hpp). The
// renderer's calls are in render_test.cpp (a library of their own).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "comocap/comocap.h"
#include "comocap/comocap_avatar.h"
#include "comocap/comocap_io.h"
#include "comocap/comocap_schedule.h"
#include "comocap/comocap_sim.h"
#include "common/small_stack.hpp"

namespace {

using comocap::testing::kSmallStack;
using comocap::testing::run_on_small_stack;
using comocap::testing::StackUse;

const std::string kAvatars = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars/";
const std::string kMocap = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/mocap/cmu/";

// Every avatar the project ships.
std::vector<std::string> shipped_avatars() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(kAvatars)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".glb" || ext == ".vrm") out.push_back(e.path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

void expect_ran(const StackUse& u) {
  EXPECT_TRUE(u.ran);
  EXPECT_LT(u.used, u.size);
}

// The harness itself: it measures what a step uses, so a deep step cannot pass unseen.
TEST(SmallStack, MeasuresWhatAStepUses) {
  const StackUse light = run_on_small_stack("a few bytes", [] {
    volatile int x = 1;
    (void)x;
  });
  expect_ran(light);
  EXPECT_LT(light.used, 16u * 1024u);
  const StackUse heavy = run_on_small_stack("a 64 KB local array", [] {
    volatile unsigned char buf[64 * 1024];
    for (size_t i = 0; i < sizeof buf; i += 512) buf[i] = static_cast<unsigned char>(i);
  });
  expect_ran(heavy);
  EXPECT_GE(heavy.used, 64u * 1024u);
  EXPECT_GE(heavy.size, kSmallStack - 64 * 1024);  // glibc keeps part of the block for the thread's TLS
  EXPECT_LE(heavy.size, kSmallStack);
}

TEST(SmallStackDeathTest, AnOverflowNamesTheStep) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(run_on_small_stack("a 4 x stack local array", [] {
                 volatile unsigned char buf[4 * kSmallStack];
                 for (size_t i = 0; i < sizeof buf; i += 512) buf[sizeof buf - 1 - i] = 1;
               }),
               "stack overflow .*a 4 x stack local array");
}

TEST(SmallStack, EveryShippedAvatarLoadsAndAnswersQueries) {
  const auto files = shipped_avatars();
  ASSERT_GE(files.size(), 4u);
  for (const std::string& f : files) {
    const std::string what = "load and query " + f;
    const StackUse u = run_on_small_stack(what.c_str(), [&] {
      comocap_avatar a = nullptr;
      ASSERT_EQ(comocap_avatar_create(&a), COMOCAP_SUCCESS);
      comocap_avatar_load_info li = COMOCAP_AVATAR_LOAD_INFO_INIT;
      const std::string path = kAvatars + f;
      li.path = path.c_str();
      EXPECT_EQ(comocap_avatar_load(a, &li), COMOCAP_SUCCESS) << f << ": " << comocap_avatar_last_error(a);
      uint32_t n = 0;
      EXPECT_EQ(comocap_avatar_get_nodes(a, 0, &n, nullptr), COMOCAP_SUCCESS);
      std::vector<comocap_avatar_node_info> nodes(n, COMOCAP_AVATAR_NODE_INFO_INIT);
      EXPECT_EQ(comocap_avatar_get_nodes(a, n, &n, nodes.data()), COMOCAP_SUCCESS);
      int32_t hips = -2;
      EXPECT_EQ(comocap_avatar_get_bone_node(a, COMOCAP_BONE_HIPS, &hips), COMOCAP_SUCCESS);
      std::vector<float> rot(4 * n), tr(3 * n), world(16 * n);
      EXPECT_EQ(comocap_avatar_get_local_transforms(a, n, &n, rot.data(), tr.data()), COMOCAP_SUCCESS);
      EXPECT_EQ(comocap_avatar_get_world_matrices(a, n, &n, world.data()), COMOCAP_SUCCESS);
      uint32_t skins = 0;
      EXPECT_EQ(comocap_avatar_get_skin_count(a, &skins), COMOCAP_SUCCESS);
      for (uint32_t s = 0; s < skins; ++s) {
        uint32_t joints = 0;
        EXPECT_EQ(comocap_avatar_get_skin_joints(a, s, 0, &joints, nullptr), COMOCAP_SUCCESS);
        std::vector<int32_t> ids(joints);
        std::vector<float> m(16 * joints);
        EXPECT_EQ(comocap_avatar_get_skin_joints(a, s, joints, &joints, ids.data()), COMOCAP_SUCCESS);
        EXPECT_EQ(comocap_avatar_get_skinning_matrices(a, s, joints, &joints, m.data()), COMOCAP_SUCCESS);
      }
      comocap_avatar_destroy(a);
    });
    expect_ran(u);
  }
}

struct Chain {
  comocap_sim_scenario sim = nullptr;
  comocap_rig rig = nullptr;
  comocap_tracker tracker = nullptr;
  comocap_retarget retarget = nullptr;
  std::vector<comocap_avatar> avatars;
  ~Chain() {
    comocap_retarget_destroy(retarget);
    for (comocap_avatar a : avatars) comocap_avatar_destroy(a);
    comocap_tracker_destroy(tracker);
    comocap_rig_destroy(rig);
    comocap_sim_scenario_destroy(sim);
  }
};

// One cycle of the handshake into the tracker; false at the end of the motion.
bool track_cycle(comocap_sim_scenario sim, comocap_tracker tracker, std::vector<comocap_range_measurement>* ranges) {
  double t = 0;
  if (comocap_sim_scenario_step(sim, &t) != COMOCAP_SUCCESS) return false;
  uint32_t n = 0;
  EXPECT_EQ(comocap_sim_scenario_get_ranges(sim, 0, &n, nullptr), COMOCAP_SUCCESS);
  ranges->assign(n, COMOCAP_RANGE_MEASUREMENT_INIT);
  if (n) {
    EXPECT_EQ(comocap_sim_scenario_get_ranges(sim, n, &n, ranges->data()), COMOCAP_SUCCESS);
  }
  EXPECT_TRUE(COMOCAP_SUCCEEDED(comocap_tracker_push_ranges(tracker, ranges->data(), n)))
      << comocap_tracker_last_error(tracker);
  EXPECT_EQ(comocap_tracker_advance(tracker, t), COMOCAP_SUCCESS) << comocap_tracker_last_error(tracker);
  return true;
}

void load_handshake(Chain* c) {
  const std::string a = kMocap + "18_01.bvh", b = kMocap + "19_01.bvh";
  ASSERT_EQ(comocap_sim_scenario_create_bvh(a.c_str(), b.c_str(), nullptr, &c->sim), COMOCAP_SUCCESS)
      << comocap_thread_last_error();
  comocap_sim_info info = COMOCAP_SIM_INFO_INIT;
  EXPECT_EQ(comocap_sim_scenario_get_info(c->sim, &info), COMOCAP_SUCCESS);
  EXPECT_EQ(info.users, 2u);
  ASSERT_EQ(comocap_sim_scenario_create_rig(c->sim, &c->rig), COMOCAP_SUCCESS);
}

// The handshake from BVH to posed avatars, each stage on its own small-stack thread: the pairs of
// avatars that retarget (the loader fixture VRMAddon_skinned_min_vrm0.vrm has no humanoid body to
// pose and is only loaded, above).
TEST(SmallStack, HandshakeFromBvhToPosedAvatars) {
  const std::vector<std::pair<std::string, std::string>> pairs = {
      {"human-male.glb", "cryptovoxels_vrm0.vrm"}, {"VRMAddon_debug_robot_vrm1.vrm", "human-male.glb"}};
  for (const auto& pair : pairs) {
    Chain c;
    expect_ran(run_on_small_stack("simulator: load the CMU handshake (18_01, 19_01 BVH), create the rig",
                                  [&] { load_handshake(&c); }));
    ASSERT_NE(c.rig, nullptr);
    expect_ran(run_on_small_stack("tracker and retarget create, load and bind two avatars", [&] {
      comocap_tracker_config config = COMOCAP_TRACKER_CONFIG_INIT;
      ASSERT_EQ(comocap_tracker_create(c.rig, &config, &c.tracker), COMOCAP_SUCCESS) << comocap_rig_last_error(c.rig);
      ASSERT_EQ(comocap_retarget_create(c.tracker, nullptr, &c.retarget), COMOCAP_SUCCESS);
      for (const std::string& f : {pair.first, pair.second}) {
        comocap_avatar a = nullptr;
        ASSERT_EQ(comocap_avatar_create(&a), COMOCAP_SUCCESS);
        c.avatars.push_back(a);
        comocap_avatar_load_info li = COMOCAP_AVATAR_LOAD_INFO_INIT;
        const std::string path = kAvatars + f;
        li.path = path.c_str();
        ASSERT_EQ(comocap_avatar_load(a, &li), COMOCAP_SUCCESS) << comocap_avatar_last_error(a);
        ASSERT_EQ(comocap_retarget_bind(c.retarget, a, static_cast<uint32_t>(c.avatars.size())), COMOCAP_SUCCESS)
            << f << ": " << comocap_retarget_last_error(c.retarget);
      }
    }));
    ASSERT_EQ(c.avatars.size(), 2u);
    const std::string what = "track the whole handshake, retarget and pose " + pair.first + " + " + pair.second;
    int posed = 0;
    expect_ran(run_on_small_stack(what.c_str(), [&] {
      std::vector<comocap_range_measurement> ranges;
      while (track_cycle(c.sim, c.tracker, &ranges)) {
        const comocap_result r = comocap_retarget_update(c.retarget);
        ASSERT_TRUE(COMOCAP_SUCCEEDED(r)) << comocap_retarget_last_error(c.retarget);
        if (r == COMOCAP_NOT_READY) continue;
        ++posed;
        double joints[COMOCAP_BONE_COUNT * 3];
        uint32_t bones = 0;
        EXPECT_EQ(comocap_retarget_get_joint_positions(c.retarget, 1, COMOCAP_BONE_COUNT, &bones, joints), COMOCAP_SUCCESS);
        for (comocap_avatar a : c.avatars) {
          uint32_t n = 0;
          comocap_avatar_get_world_matrices(a, 0, &n, nullptr);
          std::vector<float> w(16 * n);
          EXPECT_EQ(comocap_avatar_get_world_matrices(a, n, &n, w.data()), COMOCAP_SUCCESS);
        }
      }
      // The tracker's queries at the end.
      uint32_t n = 0;
      EXPECT_EQ(comocap_tracker_get_states(c.tracker, 0, &n, nullptr), COMOCAP_SUCCESS);
      std::vector<comocap_transceiver_state> states(n, COMOCAP_TRANSCEIVER_STATE_INIT);
      EXPECT_EQ(comocap_tracker_get_states(c.tracker, n, &n, states.data()), COMOCAP_SUCCESS);
      comocap_relative_position rel = COMOCAP_RELATIVE_POSITION_INIT;
      EXPECT_EQ(comocap_tracker_get_relative(c.tracker, states.front().transceiver_id, states.back().transceiver_id, &rel),
                COMOCAP_SUCCESS);
      comocap_step_diagnostics d = COMOCAP_STEP_DIAGNOSTICS_INIT;
      EXPECT_EQ(comocap_tracker_get_diagnostics(c.tracker, &d), COMOCAP_SUCCESS);
      comocap_user_status us = COMOCAP_USER_STATUS_INIT;
      EXPECT_EQ(comocap_tracker_get_user_status(c.tracker, 1, &us), COMOCAP_SUCCESS);
    }));
    EXPECT_GT(posed, 200);
  }
}

// Each method and covariance structure, one second of the handshake on the small stack.
TEST(SmallStack, EveryTrackerMethodAndStructure) {
  struct Variant {
    comocap_method method;
    comocap_structure structure;
  };
  const Variant variants[] = {
      {COMOCAP_METHOD_COMOCAP, COMOCAP_STRUCTURE_DECOUPLED},  {COMOCAP_METHOD_MS_COMOCAP, COMOCAP_STRUCTURE_DECOUPLED},
      {COMOCAP_METHOD_ENV_ONLY, COMOCAP_STRUCTURE_DECOUPLED}, {COMOCAP_METHOD_COMOCAP, COMOCAP_STRUCTURE_AGGREGATE},
      {COMOCAP_METHOD_MS_COMOCAP, COMOCAP_STRUCTURE_AGGREGATE}, {COMOCAP_METHOD_JOINT, COMOCAP_STRUCTURE_DECOUPLED}};
  for (const Variant& v : variants) {
    Chain c;
    load_handshake(&c);
    ASSERT_NE(c.rig, nullptr);
    const std::string what = std::string("track 1 s: ") + comocap_method_name(v.method) +
                             (v.structure == COMOCAP_STRUCTURE_AGGREGATE ? ", aggregate" : ", decoupled");
    expect_ran(run_on_small_stack(what.c_str(), [&] {
      comocap_tracker_config config = COMOCAP_TRACKER_CONFIG_INIT;
      config.method = v.method;
      config.structure = v.structure;
      ASSERT_EQ(comocap_tracker_create(c.rig, &config, &c.tracker), COMOCAP_SUCCESS) << comocap_rig_last_error(c.rig);
      std::vector<comocap_range_measurement> ranges;
      for (int k = 0; k < 120 && track_cycle(c.sim, c.tracker, &ranges); ++k) {
      }
      uint32_t n = 0;
      EXPECT_EQ(comocap_tracker_get_states(c.tracker, 0, &n, nullptr), COMOCAP_SUCCESS);
      std::vector<comocap_transceiver_state> states(n, COMOCAP_TRANSCEIVER_STATE_INIT);
      EXPECT_EQ(comocap_tracker_get_states(c.tracker, n, &n, states.data()), COMOCAP_SUCCESS);
      for (const auto& s : states) EXPECT_TRUE(s.initialised) << s.transceiver_id;
    }));
  }
}

// The scheduler and the I/O calls: a push source feeding the tracker while recording, the
// datagram encoder, and the recording replayed from its file.
TEST(SmallStack, SchedulerAndIo) {
  Chain c;
  load_handshake(&c);
  ASSERT_NE(c.rig, nullptr);
  const std::string file = ::testing::TempDir() + "/comocap_small_stack.cmcr";
  expect_ran(run_on_small_stack("scheduler, push source, encoder, recorder, replay from file", [&] {
    ASSERT_EQ(comocap_tracker_create(c.rig, nullptr, &c.tracker), COMOCAP_SUCCESS);
    comocap_scheduler sch = nullptr;
    ASSERT_EQ(comocap_scheduler_create(c.tracker, &sch), COMOCAP_SUCCESS);
    comocap_source_config sc = COMOCAP_SOURCE_CONFIG_INIT;
    comocap_source src = nullptr;
    ASSERT_EQ(comocap_source_create("push:", &sc, &src), COMOCAP_SUCCESS) << comocap_thread_last_error();
    comocap_recorder rec = nullptr;
    ASSERT_EQ(comocap_recorder_create(file.c_str(), c.rig, nullptr, &rec), COMOCAP_SUCCESS) << comocap_thread_last_error();
    ASSERT_EQ(comocap_source_attach(src, c.tracker), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_source_set_recorder(src, rec), COMOCAP_SUCCESS);
    std::vector<unsigned char> datagram(65536);
    for (uint32_t k = 1; k <= 60; ++k) {
      double t = 0;
      ASSERT_EQ(comocap_sim_scenario_step(c.sim, &t), COMOCAP_SUCCESS);
      uint32_t n = 0;
      comocap_sim_scenario_get_ranges(c.sim, 0, &n, nullptr);
      std::vector<comocap_range_measurement> r(n, COMOCAP_RANGE_MEASUREMENT_INIT);
      ASSERT_EQ(comocap_sim_scenario_get_ranges(c.sim, n, &n, r.data()), COMOCAP_SUCCESS);
      size_t size = 0;
      ASSERT_EQ(comocap_encode_ranges(7, k, r.data(), n, datagram.data(), datagram.size(), &size), COMOCAP_SUCCESS);
      ASSERT_EQ(comocap_source_push_datagram(src, datagram.data(), size), COMOCAP_SUCCESS);
      ASSERT_EQ(comocap_source_push_ranges(src, 8, k, r.data(), n), COMOCAP_SUCCESS);  // the same records, pushed
      uint32_t applied = 0;
      EXPECT_EQ(comocap_source_drain(src, 0, &applied), COMOCAP_SUCCESS);
      comocap_schedule_info req = COMOCAP_SCHEDULE_INFO_INIT;
      req.slots = 4;
      uint32_t ids[4], count = 0;
      double gains[4];
      EXPECT_EQ(comocap_scheduler_choose(sch, &req, 4, &count, ids, gains), COMOCAP_SUCCESS)
          << comocap_scheduler_last_error(sch);
    }
    uint32_t applied = 0;
    EXPECT_EQ(comocap_source_finish(src, &applied), COMOCAP_SUCCESS);
    comocap_source_totals totals = COMOCAP_SOURCE_TOTALS_INIT;
    EXPECT_EQ(comocap_source_get_totals(src, &totals), COMOCAP_SUCCESS);
    EXPECT_GT(totals.all.applied, 0u);
    uint32_t senders = 0;
    EXPECT_EQ(comocap_source_get_sender_stats(src, 0, &senders, nullptr), COMOCAP_SUCCESS);
    comocap_source_set_recorder(src, nullptr);
    comocap_recorder_destroy(rec);
    comocap_source_destroy(src);
    comocap_scheduler_destroy(sch);

    // The recording back through a fresh tracker built from the file's own rig.
    comocap_source replay = nullptr;
    const std::string url = "file://" + file;
    ASSERT_EQ(comocap_source_create(url.c_str(), nullptr, &replay), COMOCAP_SUCCESS) << comocap_thread_last_error();
    comocap_rig rig = nullptr;
    ASSERT_EQ(comocap_rig_create(&rig), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_source_get_rig(replay, rig), COMOCAP_SUCCESS);
    comocap_tracker fresh = nullptr;
    ASSERT_EQ(comocap_tracker_create(rig, nullptr, &fresh), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_source_attach(replay, fresh), COMOCAP_SUCCESS);
    uint64_t replayed = 0;
    for (;;) {
      uint32_t n = 0;
      const comocap_result r = comocap_source_drain(replay, 0, &n);
      replayed += n;
      if (r == COMOCAP_END_OF_STREAM) break;
      ASSERT_EQ(r, COMOCAP_SUCCESS);
    }
    EXPECT_EQ(replayed, totals.all.applied);
    comocap_source_destroy(replay);
    comocap_tracker_destroy(fresh);
    comocap_rig_destroy(rig);
  }));
}

}  // namespace
