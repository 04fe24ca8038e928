// The C API of comocap_schedule.h, through the shared library only: the plan, the two-call
// idiom, and misuse (NULL handles, wrong type tag, small capacity, bad requests).
#include <comocap/comocap_schedule.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

namespace {

// Two users of two transceivers (ids 100, 101, 200, 201) and two anchors (1000, 1001), with
// transceiver 200 much less certain than the others.
struct Fixture {
  comocap_rig rig = nullptr;
  comocap_tracker tracker = nullptr;
  Fixture() {
    EXPECT_EQ(comocap_rig_create(&rig), COMOCAP_SUCCESS);
    for (uint32_t u = 1; u <= 2; ++u) {
      comocap_user_info ui = COMOCAP_USER_INFO_INIT;
      ui.user_id = u;
      EXPECT_EQ(comocap_rig_add_user(rig, &ui), COMOCAP_SUCCESS);
      for (uint32_t k = 0; k < 2; ++k) {
        comocap_transceiver_info ti = COMOCAP_TRANSCEIVER_INFO_INIT;
        ti.transceiver_id = u * 100 + k;
        ti.user_id = u;
        EXPECT_EQ(comocap_rig_add_transceiver(rig, &ti), COMOCAP_SUCCESS);
      }
    }
    const double corners[2][3] = {{-3, 0.2, -3}, {3, 2.5, 3}};
    for (uint32_t e = 0; e < 2; ++e) {
      comocap_transceiver_info ti = COMOCAP_TRANSCEIVER_INFO_INIT;
      ti.transceiver_id = 1000 + e;
      ti.user_id = COMOCAP_ENVIRONMENT_USER;
      std::memcpy(ti.position, corners[e], sizeof ti.position);
      EXPECT_EQ(comocap_rig_add_transceiver(rig, &ti), COMOCAP_SUCCESS);
    }
    EXPECT_EQ(comocap_tracker_create(rig, nullptr, &tracker), COMOCAP_SUCCESS);
    const uint32_t ids[4] = {100, 101, 200, 201};
    for (int i = 0; i < 4; ++i) {
      const double p[3] = {-1.0 + 0.5 * i, 1.0 + 0.1 * i, 0.2 * i}, v[3] = {0, 0, 0};
      EXPECT_EQ(comocap_tracker_set_initial_state(tracker, ids[i], p, v, ids[i] == 200 ? 0.3 : 0.01, 0.1),
                COMOCAP_SUCCESS);
    }
  }
  ~Fixture() {
    comocap_tracker_destroy(tracker);
    comocap_rig_destroy(rig);
  }
};

TEST(ScheduleApi, PlansTheMostUncertainFirstWithTheTwoCallIdiom) {
  Fixture f;
  comocap_scheduler s = nullptr;
  ASSERT_EQ(comocap_scheduler_create(f.tracker, &s), COMOCAP_SUCCESS);
  comocap_schedule_info r = COMOCAP_SCHEDULE_INFO_INIT;
  r.slots = 3;
  uint32_t count = 0;
  ASSERT_EQ(comocap_scheduler_choose(s, &r, 0, &count, nullptr, nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(count, 3u);
  std::vector<uint32_t> ids(count, 0);
  std::vector<double> gains(count, 0.0);
  ASSERT_EQ(comocap_scheduler_choose(s, &r, count, &count, ids.data(), gains.data()), COMOCAP_SUCCESS);
  EXPECT_STREQ(comocap_scheduler_last_error(s), "");
  EXPECT_EQ(ids[0], 200u);
  EXPECT_NE(ids[1], 200u);
  EXPECT_GT(gains[0], gains[1]);
  EXPECT_GE(gains[1], gains[2]);
  EXPECT_GT(gains[2], 0.0);
  // Gains are optional; the ids are the same without them. NULL request = the defaults (1 slot).
  std::vector<uint32_t> again(3, 0);
  ASSERT_EQ(comocap_scheduler_choose(s, &r, 3, &count, again.data(), nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(again, ids);
  ASSERT_EQ(comocap_scheduler_choose(s, nullptr, 3, &count, again.data(), nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(count, 1u);
  EXPECT_EQ(again[0], 200u);
  // The plain-sum model also fires the most uncertain first.
  r.gain_model = COMOCAP_SCHEDULE_GAIN_SUM;
  ASSERT_EQ(comocap_scheduler_choose(s, &r, 3, &count, again.data(), nullptr), COMOCAP_SUCCESS);
  EXPECT_EQ(again[0], 200u);
  // Candidates restrict the choice.
  const uint32_t anchors[2] = {1000, 1001};
  r.candidate_ids = anchors;
  r.candidate_count = 2;
  ASSERT_EQ(comocap_scheduler_choose(s, &r, 3, &count, again.data(), nullptr), COMOCAP_SUCCESS);
  for (uint32_t id : again) EXPECT_TRUE(id == 1000u || id == 1001u) << id;
  comocap_scheduler_destroy(s);
}

TEST(ScheduleApi, Misuse) {
  Fixture f;
  comocap_scheduler s = nullptr;
  EXPECT_EQ(comocap_scheduler_create(f.tracker, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
  s = reinterpret_cast<comocap_scheduler>(1);  // overwritten with NULL on failure
  EXPECT_EQ(comocap_scheduler_create(nullptr, &s), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(s, nullptr);
  comocap_scheduler_destroy(nullptr);  // a no-op
  EXPECT_STREQ(comocap_scheduler_last_error(nullptr), "invalid comocap_scheduler handle (NULL)");
  uint32_t count = 0, ids[4] = {7, 7, 7, 7};
  double gains[4] = {-1, -1, -1, -1};
  comocap_schedule_info r = COMOCAP_SCHEDULE_INFO_INIT;
  EXPECT_EQ(comocap_scheduler_choose(nullptr, &r, 4, &count, ids, gains), COMOCAP_ERROR_HANDLE_INVALID);

  ASSERT_EQ(comocap_scheduler_create(f.tracker, &s), COMOCAP_SUCCESS);
  auto untouched = [&] {
    for (int i = 0; i < 4; ++i)
      if (ids[i] != 7u || gains[i] != -1.0) return false;
    return true;
  };
  auto expect = [&](comocap_result want, const char* needle) {
    count = 99;
    EXPECT_EQ(comocap_scheduler_choose(s, &r, 4, &count, ids, gains), want) << needle;
    EXPECT_NE(std::string(comocap_scheduler_last_error(s)).find(needle), std::string::npos)
        << comocap_scheduler_last_error(s);
    EXPECT_EQ(count, 99u);
    EXPECT_TRUE(untouched());
  };
  r.type = COMOCAP_TYPE_TRACKER_CONFIG;
  expect(COMOCAP_ERROR_STRUCTURE_TYPE, "type tag");
  r.type = COMOCAP_TYPE_SCHEDULE_INFO;
  r.slots = 0;
  expect(COMOCAP_ERROR_INVALID_ARGUMENT, "slots");
  r.slots = 2;
  const uint32_t unknown[2] = {100, 555};
  r.candidate_ids = unknown;
  r.candidate_count = 2;
  expect(COMOCAP_ERROR_UNKNOWN_ID, "555");
  const uint32_t dup[2] = {101, 101};
  r.candidate_ids = dup;
  expect(COMOCAP_ERROR_DUPLICATE_ID, "candidates[1]");
  r.candidate_ids = nullptr;
  expect(COMOCAP_ERROR_INVALID_ARGUMENT, "null");
  r.candidate_count = 0;
  r.range_sigma = std::nan("");
  expect(COMOCAP_ERROR_NOT_FINITE, "sigma");
  r.range_sigma = -1.0;
  expect(COMOCAP_ERROR_SIGMA_INVALID, "sigma");
  r.range_sigma = 0.0;
  r.gain_model = static_cast<comocap_schedule_gain_model>(7);
  expect(COMOCAP_ERROR_INVALID_ARGUMENT, "gain_model");
  r.gain_model = COMOCAP_SCHEDULE_GAIN_CHAIN;
  EXPECT_EQ(comocap_scheduler_choose(s, &r, 4, nullptr, ids, gains), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(comocap_scheduler_choose(s, &r, 4, &count, nullptr, gains), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(untouched());

  // Capacity too small: SIZE_INSUFFICIENT with the required count, and no id written.
  r.slots = 4;
  count = 0;
  EXPECT_EQ(comocap_scheduler_choose(s, &r, 3, &count, ids, gains), COMOCAP_ERROR_SIZE_INSUFFICIENT);
  EXPECT_EQ(count, 4u);
  EXPECT_TRUE(untouched());

  // A success clears the message.
  EXPECT_EQ(comocap_scheduler_choose(s, &r, 4, &count, ids, gains), COMOCAP_SUCCESS);
  EXPECT_STREQ(comocap_scheduler_last_error(s), "");

  comocap_scheduler_destroy(s);
  comocap_scheduler_destroy(nullptr);  // still a no-op
}

}  // namespace
