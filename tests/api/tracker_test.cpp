// The C API of comocap.h, through the shared library only: versions, results, misuse, bad input
// and the two-call idiom.
#include <comocap/comocap.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace {

struct RigBuilder {
  comocap_rig rig = nullptr;
  RigBuilder(int users, int per_user, int anchors) {
    EXPECT_EQ(comocap_rig_create(&rig), COMOCAP_SUCCESS);
    const double corners[4][3] = {{-3, 0.2, -3}, {3, 2.5, -3}, {3, 0.2, 3}, {-3, 2.5, 3}};
    for (int u = 0; u < users; ++u) {
      comocap_user_info ui = COMOCAP_USER_INFO_INIT;
      ui.user_id = static_cast<uint32_t>(u + 1);
      ui.name = "user";
      EXPECT_EQ(comocap_rig_add_user(rig, &ui), COMOCAP_SUCCESS);
      for (int k = 0; k < per_user; ++k) {
        comocap_transceiver_info ti = COMOCAP_TRANSCEIVER_INFO_INIT;
        ti.transceiver_id = static_cast<uint32_t>((u + 1) * 100 + k);
        ti.user_id = ui.user_id;
        EXPECT_EQ(comocap_rig_add_transceiver(rig, &ti), COMOCAP_SUCCESS);
      }
    }
    for (int e = 0; e < anchors; ++e) {
      comocap_transceiver_info ti = COMOCAP_TRANSCEIVER_INFO_INIT;
      ti.transceiver_id = static_cast<uint32_t>(1000 + e);
      ti.user_id = COMOCAP_ENVIRONMENT_USER;
      std::memcpy(ti.position, corners[e], sizeof ti.position);
      EXPECT_EQ(comocap_rig_add_transceiver(rig, &ti), COMOCAP_SUCCESS);
    }
  }
  ~RigBuilder() { comocap_rig_destroy(rig); }
};

// Body points of a fixed pose: user u, transceiver k.
void truth(int u, int k, double out[3]) {
  out[0] = -0.5 + u + 0.1 * k;
  out[1] = 0.3 + 0.4 * k;
  out[2] = 0.2 * u - 0.05 * k;
}

std::vector<comocap_range_measurement> ranges_at(double t, int users, int per_user, int anchors) {
  const double corners[4][3] = {{-3, 0.2, -3}, {3, 2.5, -3}, {3, 0.2, 3}, {-3, 2.5, 3}};
  std::vector<comocap_range_measurement> out;
  auto dist = [](const double* a, const double* b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
  };
  for (int u = 0; u < users; ++u) {
    for (int k = 0; k < per_user; ++k) {
      double p[3];
      truth(u, k, p);
      for (int e = 0; e < anchors; ++e) {
        comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
        m.time = t;
        m.from_id = static_cast<uint32_t>((u + 1) * 100 + k);
        m.to_id = static_cast<uint32_t>(1000 + e);
        m.range = dist(p, corners[e]);
        m.sigma = 0.002;
        out.push_back(m);
      }
      for (int v = 0; v < users; ++v) {
        for (int j = 0; j < per_user; ++j) {
          if (v * per_user + j <= u * per_user + k) continue;
          double q[3];
          truth(v, j, q);
          comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
          m.time = t;
          m.from_id = static_cast<uint32_t>((u + 1) * 100 + k);
          m.to_id = static_cast<uint32_t>((v + 1) * 100 + j);
          m.range = dist(p, q);
          m.flags = COMOCAP_RANGE_FLAG_DEFAULT_SIGMA;
          out.push_back(m);
        }
      }
    }
  }
  return out;
}

TEST(CApi, VersionsMatch) {
  EXPECT_EQ(COMOCAP_VERSION_MAJOR(comocap_get_version()), COMOCAP_VERSION_MAJOR(COMOCAP_HEADER_VERSION));
  EXPECT_STREQ(comocap_get_version_string(), COMOCAP_PROJECT_VERSION);  // CMake's, read from comocap.h
  EXPECT_EQ(COMOCAP_MAKE_VERSION(1, 2, 3) >> 22, 1u);
}

TEST(CApi, EveryResultHasAName) {
  const comocap_result codes[] = {
      COMOCAP_SUCCESS, COMOCAP_NOT_READY, COMOCAP_END_OF_STREAM, COMOCAP_EXTRAPOLATED,
      COMOCAP_ERROR_INVALID_ARGUMENT,
      COMOCAP_ERROR_HANDLE_INVALID, COMOCAP_ERROR_STRUCTURE_TYPE, COMOCAP_ERROR_SIZE_INSUFFICIENT,
      COMOCAP_ERROR_OUT_OF_MEMORY, COMOCAP_ERROR_RUNTIME_FAILURE, COMOCAP_ERROR_VERSION_UNSUPPORTED,
      COMOCAP_ERROR_CALL_ORDER, COMOCAP_ERROR_NOT_FINITE, COMOCAP_ERROR_RANGE_INVALID,
      COMOCAP_ERROR_SIGMA_INVALID, COMOCAP_ERROR_UNKNOWN_ID, COMOCAP_ERROR_SELF_PAIR,
      COMOCAP_ERROR_TIME_BACKWARDS, COMOCAP_ERROR_DUPLICATE_ID, COMOCAP_ERROR_NO_ENVIRONMENT,
      COMOCAP_ERROR_ENVIRONMENT_PAIR, COMOCAP_ERROR_QUEUE_FULL, COMOCAP_ERROR_COVARIANCE_INVALID,
      COMOCAP_ERROR_RIG_INVALID, COMOCAP_ERROR_CONFIG_INVALID, COMOCAP_ERROR_NOT_BODY_TRANSCEIVER,
      COMOCAP_ERROR_FILE_IO, COMOCAP_ERROR_PARSE, COMOCAP_ERROR_FORMAT_MAGIC,
      COMOCAP_ERROR_FORMAT_VERSION, COMOCAP_ERROR_CHECKSUM, COMOCAP_ERROR_TRUNCATED,
      COMOCAP_ERROR_NETWORK, COMOCAP_ERROR_ADDRESS, COMOCAP_ERROR_AVATAR_LOAD,
      COMOCAP_ERROR_AVATAR_NO_SKIN, COMOCAP_ERROR_BONE_UNMAPPED, COMOCAP_ERROR_BONE_MAP,
      COMOCAP_ERROR_NOT_CALIBRATED, COMOCAP_ERROR_GL_CONTEXT, COMOCAP_ERROR_SHADER, COMOCAP_ERROR_IMAGE};
  for (comocap_result r : codes) {
    const std::string name = comocap_result_to_string(r);
    EXPECT_EQ(name.rfind("COMOCAP_", 0), 0u);
    EXPECT_NE(name, "COMOCAP_RESULT_UNKNOWN") << r;
    EXPECT_EQ(COMOCAP_SUCCEEDED(r), r >= 0);
  }
  EXPECT_STREQ(comocap_result_to_string(static_cast<comocap_result>(-9999)), "COMOCAP_RESULT_UNKNOWN");
  EXPECT_EQ(sizeof(comocap_result), 4u);
}

TEST(CApi, MethodNames) {
  comocap_method m;
  for (const char* name : {"comocap", "ms-comocap", "env-only", "joint"}) {
    ASSERT_EQ(comocap_method_from_name(name, &m), COMOCAP_SUCCESS);
    EXPECT_STREQ(comocap_method_name(m), name);
  }
  EXPECT_EQ(comocap_method_from_name("kalman", &m), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(comocap_method_from_name(nullptr, &m), COMOCAP_ERROR_INVALID_ARGUMENT);
}

TEST(CApi, NullAndDestroyedHandlesNeverCrash) {
  comocap_rig_destroy(nullptr);
  comocap_tracker_destroy(nullptr);
  EXPECT_EQ(comocap_rig_create(nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(comocap_rig_add_user(nullptr, nullptr), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(comocap_tracker_advance(nullptr, 1.0), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(comocap_tracker_push_ranges(nullptr, nullptr, 1), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_TRUE(std::isnan(comocap_tracker_time(nullptr)));
  EXPECT_STRNE(comocap_tracker_last_error(nullptr), "");
  comocap_tracker t = reinterpret_cast<comocap_tracker>(1);
  EXPECT_EQ(comocap_tracker_create(nullptr, nullptr, &t), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(t, nullptr);
}

TEST(CApi, WrongStructureTypesAndNullPointers) {
  RigBuilder b(1, 2, 4);
  comocap_user_info ui = COMOCAP_USER_INFO_INIT;
  ui.type = COMOCAP_TYPE_TRACKER_CONFIG;
  EXPECT_EQ(comocap_rig_add_user(b.rig, &ui), COMOCAP_ERROR_STRUCTURE_TYPE);
  EXPECT_NE(std::string(comocap_rig_last_error(b.rig)).find("structure type"), std::string::npos);
  EXPECT_EQ(comocap_rig_add_user(b.rig, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
  comocap_tracker_config cfg = COMOCAP_TRACKER_CONFIG_INIT;
  cfg.type = COMOCAP_TYPE_USER_STATUS;
  comocap_tracker t = nullptr;
  EXPECT_EQ(comocap_tracker_create(b.rig, &cfg, &t), COMOCAP_ERROR_STRUCTURE_TYPE);
  EXPECT_EQ(t, nullptr);
  ASSERT_EQ(comocap_tracker_create(b.rig, nullptr, &t), COMOCAP_SUCCESS);
  comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
  m.type = COMOCAP_TYPE_POSITION_FIX;
  EXPECT_EQ(comocap_tracker_push_ranges(t, &m, 1), COMOCAP_ERROR_STRUCTURE_TYPE);
  EXPECT_EQ(comocap_tracker_push_ranges(t, nullptr, 3), COMOCAP_ERROR_INVALID_ARGUMENT);
  comocap_transceiver_state s = COMOCAP_TRANSCEIVER_STATE_INIT;
  s.type = COMOCAP_TYPE_RELATIVE_POSITION;
  EXPECT_EQ(comocap_tracker_get_state(t, 100, &s), COMOCAP_ERROR_STRUCTURE_TYPE);
  EXPECT_EQ(comocap_tracker_get_state(t, 100, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
  comocap_step_diagnostics d = COMOCAP_STEP_DIAGNOSTICS_INIT;
  d.type = COMOCAP_TYPE_UNKNOWN;
  EXPECT_EQ(comocap_tracker_get_diagnostics(t, &d), COMOCAP_ERROR_STRUCTURE_TYPE);
  comocap_tracker_destroy(t);
}

TEST(CApi, TwoCallIdiomForStates) {
  RigBuilder b(2, 3, 4);
  comocap_tracker t = nullptr;
  ASSERT_EQ(comocap_tracker_create(b.rig, nullptr, &t), COMOCAP_SUCCESS);
  uint32_t count = 0;
  ASSERT_EQ(comocap_tracker_get_states(t, 0, &count, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(count, 6u);
  std::vector<comocap_transceiver_state> states(count, comocap_transceiver_state COMOCAP_TRANSCEIVER_STATE_INIT);
  uint32_t small = 0;
  EXPECT_EQ(comocap_tracker_get_states(t, 2, &small, states.data()), COMOCAP_ERROR_SIZE_INSUFFICIENT);
  EXPECT_EQ(small, 6u);
  ASSERT_EQ(comocap_tracker_get_states(t, count, &count, states.data()), COMOCAP_SUCCESS);
  EXPECT_EQ(states[0].initialised, 0);
  EXPECT_EQ(states[3].transceiver_id, 200u);
  comocap_tracker_destroy(t);
}

TEST(CApi, TracksAndReportsRelativePositions) {
  RigBuilder b(2, 3, 4);
  comocap_tracker t = nullptr;
  ASSERT_EQ(comocap_tracker_create(b.rig, nullptr, &t), COMOCAP_SUCCESS);
  for (int f = 1; f <= 60; ++f) {
    const auto ms = ranges_at(f * 0.01, 2, 3, 4);
    ASSERT_EQ(comocap_tracker_push_ranges(t, ms.data(), static_cast<uint32_t>(ms.size())), COMOCAP_SUCCESS)
        << comocap_tracker_last_error(t);
    ASSERT_EQ(comocap_tracker_advance(t, f * 0.01), COMOCAP_SUCCESS);
  }
  // Noise-free ranges of a static pose: the multilateration start is exact and every update
  // agrees with it (zero innovation at the truth), so what is left is the double rounding of
  // ranges of up to 5 m, about 1e-15 m, which the exact updates do not accumulate (measured 3e-16 m at
  // every transceiver). One single-precision step anywhere (a range, the state, a gain) would leave
  // about 1e-7 m. The bound, 1e-9 m, is between, with room for other compilers (FMA contraction).
  constexpr double kRounding = 1e-9;
  for (int u = 0; u < 2; ++u) {
    for (int k = 0; k < 3; ++k) {
      comocap_transceiver_state st = COMOCAP_TRANSCEIVER_STATE_INIT;
      ASSERT_EQ(comocap_tracker_get_state(t, static_cast<uint32_t>((u + 1) * 100 + k), &st), COMOCAP_SUCCESS);
      double x[3];
      truth(u, k, x);
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(st.position[a], x[a], kRounding) << u << " " << k << " " << a;
    }
  }
  double p[3];
  truth(1, 1, p);
  comocap_relative_position r = COMOCAP_RELATIVE_POSITION_INIT;
  ASSERT_EQ(comocap_tracker_get_relative(t, 100, 201, &r), COMOCAP_SUCCESS);
  double q[3];
  truth(0, 0, q);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(r.offset[a], p[a] - q[a], kRounding);
  EXPECT_GT(r.covariance[0], 0.0);
  EXPECT_EQ(r.covariance[1], r.covariance[3]);
  comocap_user_status us = COMOCAP_USER_STATUS_INIT;
  ASSERT_EQ(comocap_tracker_get_user_status(t, 1, &us), COMOCAP_SUCCESS);
  EXPECT_EQ(us.flags, COMOCAP_STATUS_OK);
  EXPECT_EQ(comocap_tracker_get_user_status(t, 9, &us), COMOCAP_ERROR_UNKNOWN_ID);
  comocap_step_diagnostics d = COMOCAP_STEP_DIAGNOSTICS_INIT;
  ASSERT_EQ(comocap_tracker_get_diagnostics(t, &d), COMOCAP_SUCCESS);
  EXPECT_GT(d.total_used, 0u);
  comocap_tracker_destroy(t);
}

// comocap_tracker_locate: at the tracker's time the state itself; ahead, the position moved by
// the velocity and the covariance grown; past COMOCAP_LOCATE_HORIZON a success that says it is
// extrapolated; before the tracker's time, too far ahead, not finite or before any advance: its
// error, and the tracker unchanged.
TEST(CApi, LocatesAtADisplayTime) {
  RigBuilder b(2, 3, 4);
  comocap_tracker t = nullptr;
  ASSERT_EQ(comocap_tracker_create(b.rig, nullptr, &t), COMOCAP_SUCCESS);
  comocap_transceiver_state st = COMOCAP_TRANSCEIVER_STATE_INIT;
  EXPECT_EQ(comocap_tracker_locate(t, 100, 0.0, &st), COMOCAP_ERROR_CALL_ORDER);
  for (int f = 1; f <= 60; ++f) {
    const auto ms = ranges_at(f * 0.01, 2, 3, 4);
    ASSERT_EQ(comocap_tracker_push_ranges(t, ms.data(), static_cast<uint32_t>(ms.size())), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_tracker_advance(t, f * 0.01), COMOCAP_SUCCESS);
  }
  const double now = comocap_tracker_time(t);
  comocap_transceiver_state here = COMOCAP_TRANSCEIVER_STATE_INIT;
  ASSERT_EQ(comocap_tracker_get_state(t, 100, &here), COMOCAP_SUCCESS);
  ASSERT_EQ(comocap_tracker_locate(t, 100, now, &st), COMOCAP_SUCCESS);
  EXPECT_EQ(std::memcmp(st.position, here.position, sizeof st.position), 0);
  EXPECT_EQ(std::memcmp(st.position_covariance, here.position_covariance, sizeof st.position_covariance), 0);
  const double dt = 0.02;  // a display time 20 ms ahead
  ASSERT_EQ(comocap_tracker_locate(t, 100, now + dt, &st), COMOCAP_SUCCESS);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(st.position[a], here.position[a] + dt * here.velocity[a], 1e-15);
  // The position variance grows by at least the process noise q dt^3 / 3 (default q = 10).
  for (int a = 0; a < 3; ++a) EXPECT_GE(st.position_covariance[4 * a], here.position_covariance[4 * a] + 10.0 * dt * dt * dt / 3.0 - 1e-18);
  EXPECT_EQ(st.position_covariance[1], st.position_covariance[3]);
  EXPECT_EQ(comocap_tracker_locate(t, 100, now + COMOCAP_LOCATE_HORIZON + 0.01, &st), COMOCAP_EXTRAPOLATED);
  comocap_relative_position r = COMOCAP_RELATIVE_POSITION_INIT, r_now = COMOCAP_RELATIVE_POSITION_INIT;
  ASSERT_EQ(comocap_tracker_get_relative(t, 100, 201, &r_now), COMOCAP_SUCCESS);
  ASSERT_EQ(comocap_tracker_locate_relative(t, 100, 201, now, &r), COMOCAP_SUCCESS);
  for (int a = 0; a < 3; ++a) EXPECT_EQ(r.offset[a], r_now.offset[a]);
  EXPECT_EQ(comocap_tracker_locate_relative(t, 100, 201, now + 0.5, &r), COMOCAP_EXTRAPOLATED);
  EXPECT_GT(r.covariance[0], r_now.covariance[0]);
  // Refusals: nothing written, the tracker's time unchanged, a message.
  EXPECT_EQ(comocap_tracker_locate(t, 100, now - 0.001, &st), COMOCAP_ERROR_TIME_BACKWARDS);
  EXPECT_NE(std::string(comocap_tracker_last_error(t)).find("before the tracker's time"), std::string::npos);
  EXPECT_EQ(comocap_tracker_locate(t, 100, now + COMOCAP_LOCATE_MAX_AHEAD + 1.0, &st), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(comocap_tracker_locate(t, 100, std::nan(""), &st), COMOCAP_ERROR_NOT_FINITE);
  EXPECT_EQ(comocap_tracker_locate(t, 4242, now, &st), COMOCAP_ERROR_UNKNOWN_ID);
  EXPECT_EQ(comocap_tracker_locate_relative(t, 100, 4242, now, &r), COMOCAP_ERROR_UNKNOWN_ID);
  comocap_transceiver_state wrong = COMOCAP_TRANSCEIVER_STATE_INIT;
  wrong.type = COMOCAP_TYPE_USER_STATUS;
  EXPECT_EQ(comocap_tracker_locate(t, 100, now, &wrong), COMOCAP_ERROR_STRUCTURE_TYPE);
  EXPECT_EQ(comocap_tracker_time(t), now);
  comocap_tracker_destroy(t);
}

TEST(CApi, ABadElementQueuesNoneOfTheBatchAndChangesNothing) {
  RigBuilder b(2, 3, 4);
  comocap_tracker clean = nullptr, dirty = nullptr;
  ASSERT_EQ(comocap_tracker_create(b.rig, nullptr, &clean), COMOCAP_SUCCESS);
  ASSERT_EQ(comocap_tracker_create(b.rig, nullptr, &dirty), COMOCAP_SUCCESS);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int f = 1; f <= 20; ++f) {
    auto ms = ranges_at(f * 0.01, 2, 3, 4);
    ASSERT_EQ(comocap_tracker_push_ranges(clean, ms.data(), static_cast<uint32_t>(ms.size())), COMOCAP_SUCCESS);
    struct Bad {
      void (*spoil)(comocap_range_measurement*);
      comocap_result code;
    };
    const Bad bads[] = {
        {[](comocap_range_measurement* m) { m->range = std::numeric_limits<double>::quiet_NaN(); }, COMOCAP_ERROR_NOT_FINITE},
        {[](comocap_range_measurement* m) { m->range = -1.0; }, COMOCAP_ERROR_RANGE_INVALID},
        {[](comocap_range_measurement* m) { m->sigma = 0.0; m->flags = 0; }, COMOCAP_ERROR_SIGMA_INVALID},
        {[](comocap_range_measurement* m) { m->to_id = 4242; }, COMOCAP_ERROR_UNKNOWN_ID},
        {[](comocap_range_measurement* m) { m->to_id = m->from_id; }, COMOCAP_ERROR_SELF_PAIR},
        {[](comocap_range_measurement* m) { m->from_id = 1000; m->to_id = 1001; }, COMOCAP_ERROR_ENVIRONMENT_PAIR},
    };
    for (const Bad& bad : bads) {
      auto spoilt = ms;
      bad.spoil(&spoilt[spoilt.size() / 2]);
      EXPECT_EQ(comocap_tracker_push_ranges(dirty, spoilt.data(), static_cast<uint32_t>(spoilt.size())), bad.code);
      EXPECT_NE(std::string(comocap_tracker_last_error(dirty)).find("ranges["), std::string::npos);
    }
    comocap_position_fix fix = COMOCAP_POSITION_FIX_INIT;
    fix.transceiver_id = 100;
    fix.time = f * 0.01;
    fix.covariance[0] = fix.covariance[4] = fix.covariance[8] = 1e-6;
    fix.position[1] = nan;
    EXPECT_EQ(comocap_tracker_push_fix(dirty, &fix), COMOCAP_ERROR_NOT_FINITE);
    fix.position[1] = 1.0;
    fix.covariance[4] = -1.0;
    EXPECT_EQ(comocap_tracker_push_fix(dirty, &fix), COMOCAP_ERROR_COVARIANCE_INVALID);
    ASSERT_EQ(comocap_tracker_push_ranges(dirty, ms.data(), static_cast<uint32_t>(ms.size())), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_tracker_advance(clean, f * 0.01), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_tracker_advance(dirty, f * 0.01), COMOCAP_SUCCESS);
  }
  EXPECT_EQ(comocap_tracker_advance(dirty, 0.05), COMOCAP_ERROR_TIME_BACKWARDS);
  auto late = ranges_at(0.01, 2, 3, 4);
  EXPECT_EQ(comocap_tracker_push_ranges(dirty, late.data(), 1), COMOCAP_ERROR_TIME_BACKWARDS);
  uint32_t n = 6;
  std::vector<comocap_transceiver_state> a(n, comocap_transceiver_state COMOCAP_TRANSCEIVER_STATE_INIT), c = a;
  ASSERT_EQ(comocap_tracker_get_states(clean, n, &n, a.data()), COMOCAP_SUCCESS);
  ASSERT_EQ(comocap_tracker_get_states(dirty, n, &n, c.data()), COMOCAP_SUCCESS);
  for (uint32_t i = 0; i < n; ++i) {
    EXPECT_EQ(std::memcmp(a[i].position, c[i].position, sizeof a[i].position), 0);
    EXPECT_EQ(std::memcmp(a[i].position_covariance, c[i].position_covariance, sizeof a[i].position_covariance), 0);
  }
  comocap_tracker_destroy(clean);
  comocap_tracker_destroy(dirty);
}

TEST(CApi, RigErrorsCarryMessages) {
  comocap_rig rig = nullptr;
  ASSERT_EQ(comocap_rig_create(&rig), COMOCAP_SUCCESS);
  comocap_user_info ui = COMOCAP_USER_INFO_INIT;
  ui.user_id = 1;
  ASSERT_EQ(comocap_rig_add_user(rig, &ui), COMOCAP_SUCCESS);
  EXPECT_EQ(comocap_rig_add_user(rig, &ui), COMOCAP_ERROR_DUPLICATE_ID);
  EXPECT_NE(std::string(comocap_rig_last_error(rig)).find("already exists"), std::string::npos);
  comocap_tracker t = nullptr;
  EXPECT_EQ(comocap_tracker_create(rig, nullptr, &t), COMOCAP_ERROR_NO_ENVIRONMENT);
  EXPECT_EQ(comocap_rig_load_json(rig, "/no/such/rig.json"), COMOCAP_ERROR_CALL_ORDER);
  comocap_rig fresh = nullptr;
  ASSERT_EQ(comocap_rig_create(&fresh), COMOCAP_SUCCESS);
  EXPECT_EQ(comocap_rig_load_json(fresh, "/no/such/rig.json"), COMOCAP_ERROR_FILE_IO);
  uint32_t users = 9;
  ASSERT_EQ(comocap_rig_get_counts(fresh, &users, nullptr, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(users, 0u);
  comocap_rig_destroy(fresh);
  comocap_rig_destroy(rig);
}


TEST(CApi, RigLimitsAndTrackerSizeAreRefusedWithMessages) {
  // Users, transceivers of a user (comocap_rig_add_*), refused with RIG_INVALID naming the limit.
  comocap_rig rig = nullptr;
  ASSERT_EQ(comocap_rig_create(&rig), COMOCAP_SUCCESS);
  comocap_user_info ui = COMOCAP_USER_INFO_INIT;
  for (uint32_t u = 1; u <= 4096; ++u) {
    ui.user_id = u;
    ASSERT_EQ(comocap_rig_add_user(rig, &ui), COMOCAP_SUCCESS);
  }
  ui.user_id = 4097;
  EXPECT_EQ(comocap_rig_add_user(rig, &ui), COMOCAP_ERROR_RIG_INVALID);
  EXPECT_NE(std::string(comocap_rig_last_error(rig)).find("at most 4096 (limits::kMaxUsers)"), std::string::npos)
      << comocap_rig_last_error(rig);
  comocap_transceiver_info ti = COMOCAP_TRANSCEIVER_INFO_INIT;
  ti.user_id = 1;
  for (uint32_t k = 0; k < 256; ++k) {
    ti.transceiver_id = 100000 + k;
    ASSERT_EQ(comocap_rig_add_transceiver(rig, &ti), COMOCAP_SUCCESS);
  }
  ti.transceiver_id = 200000;
  EXPECT_EQ(comocap_rig_add_transceiver(rig, &ti), COMOCAP_ERROR_RIG_INVALID);
  EXPECT_NE(std::string(comocap_rig_last_error(rig)).find("at most 256 per user"), std::string::npos)
      << comocap_rig_last_error(rig);
  comocap_rig_destroy(rig);

  // A tracker it could not hold: 1,000 users x 13 with the joint EKF, refused at once.
  RigBuilder big(0, 0, 4);
  for (uint32_t u = 1; u <= 1000; ++u) {
    ui.user_id = u;
    ASSERT_EQ(comocap_rig_add_user(big.rig, &ui), COMOCAP_SUCCESS);
    for (uint32_t k = 0; k < 13; ++k) {
      ti.transceiver_id = 1000000 + 100 * u + k;
      ti.user_id = u;
      ASSERT_EQ(comocap_rig_add_transceiver(big.rig, &ti), COMOCAP_SUCCESS);
    }
  }
  comocap_tracker_config c = COMOCAP_TRACKER_CONFIG_INIT;
  c.method = COMOCAP_METHOD_JOINT;
  comocap_tracker t = nullptr;
  EXPECT_EQ(comocap_tracker_create(big.rig, &c, &t), COMOCAP_ERROR_OUT_OF_MEMORY);
  EXPECT_EQ(t, nullptr);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("joint keeps a dense 78000 x 78000 covariance"),
            std::string::npos) << comocap_thread_last_error();
}

}  // namespace
