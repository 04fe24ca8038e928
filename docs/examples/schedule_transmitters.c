/* Which transmitter to fire in the next slots: two people of three transceivers and four room
 * anchors; transceiver 202 has no estimate yet, so it should be heard first. Quoted by
 * docs/scheduling.md; compiled and run by `make docs`. */
#include <comocap/comocap_schedule.h>
#include <stdio.h>

#define CHECK(call)                                                        \
  do {                                                                     \
    comocap_result r_ = (call);                                            \
    if (COMOCAP_FAILED(r_)) {                                              \
      fprintf(stderr, "%s: %s\n", #call, comocap_result_to_string(r_));    \
      return 1;                                                            \
    }                                                                      \
  } while (0)

int main(void) {
  static const double anchors[4][3] = {{-3, 0.2, -3}, {3, 2.5, -3}, {3, 0.2, 3}, {-3, 2.5, 3}};
  comocap_rig rig = NULL;
  comocap_tracker tracker = NULL;
  comocap_scheduler scheduler = NULL;
  comocap_schedule_info request = COMOCAP_SCHEDULE_INFO_INIT;
  uint32_t ids[4], count = 0, u, k, i;
  double gains[4];

  CHECK(comocap_rig_create(&rig));
  for (u = 1; u <= 2; ++u) {
    comocap_user_info user = COMOCAP_USER_INFO_INIT;
    user.user_id = u;
    CHECK(comocap_rig_add_user(rig, &user));
    for (k = 0; k < 3; ++k) {
      comocap_transceiver_info t = COMOCAP_TRANSCEIVER_INFO_INIT;
      t.transceiver_id = 100 * u + k;
      t.user_id = u;
      CHECK(comocap_rig_add_transceiver(rig, &t));
    }
  }
  for (i = 0; i < 4; ++i) {
    comocap_transceiver_info t = COMOCAP_TRANSCEIVER_INFO_INIT;
    t.transceiver_id = 1000 + i;
    t.user_id = COMOCAP_ENVIRONMENT_USER;
    t.position[0] = anchors[i][0];
    t.position[1] = anchors[i][1];
    t.position[2] = anchors[i][2];
    CHECK(comocap_rig_add_transceiver(rig, &t));
  }
  CHECK(comocap_tracker_create(rig, NULL, &tracker));
  comocap_rig_destroy(rig); /* the tracker keeps what it needs */
  for (u = 1; u <= 2; ++u) {
    for (k = 0; k < 3; ++k) {
      const double p[3] = {u == 1 ? -0.8 : 0.8, 0.5 + 0.5 * k, 0.1 * k}, v[3] = {0, 0, 0};
      if (u == 2 && k == 2) continue; /* 202 stays uninitialised */
      CHECK(comocap_tracker_set_initial_state(tracker, 100 * u + k, p, v, 0.02, 0.1));
    }
  }

  CHECK(comocap_scheduler_create(tracker, &scheduler));
  request.slots = 4; /* plan the next four slots */
  CHECK(comocap_scheduler_choose(scheduler, &request, 4, &count, ids, gains));
  for (i = 0; i < count; ++i) printf("slot %u: fire %u (expected gain %.2f nats)\n", i, ids[i], gains[i]);

  comocap_scheduler_destroy(scheduler); /* before its tracker */
  comocap_tracker_destroy(tracker);
  return ids[0] == 202u ? 0 : 1;
}
