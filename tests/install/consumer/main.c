/* A C99 program built against the installed comocap package: one user with four transceivers in
 * a room with four anchors, ranges from a known pose, and the estimate read back. */
#include <comocap/comocap.h>
#include <math.h>
#include <stdio.h>

#define CHECK(call)                                                                \
  do {                                                                             \
    comocap_result r_ = (call);                                                    \
    if (COMOCAP_FAILED(r_)) {                                                      \
      fprintf(stderr, "%s failed: %s\n", #call, comocap_result_to_string(r_));    \
      return 1;                                                                    \
    }                                                                              \
  } while (0)

int main(void) {
  const double anchors[4][3] = {{0, 0, 0}, {4, 0, 0}, {0, 3, 0}, {0, 0, 4}};
  const double body[4][3] = {{1.0, 1.7, 1.0}, {1.2, 1.2, 1.0}, {0.8, 1.2, 1.0}, {1.0, 0.1, 1.1}};
  comocap_rig rig = NULL;
  comocap_tracker tracker = NULL;
  comocap_user_info user = COMOCAP_USER_INFO_INIT;
  comocap_tracker_config config = COMOCAP_TRACKER_CONFIG_INIT;
  comocap_transceiver_state state = COMOCAP_TRANSCEIVER_STATE_INIT;
  int i, j, step;

  if (COMOCAP_VERSION_MAJOR(comocap_get_version()) != COMOCAP_VERSION_MAJOR(COMOCAP_HEADER_VERSION)) {
    fprintf(stderr, "library %s does not match the headers\n", comocap_get_version_string());
    return 1;
  }
  CHECK(comocap_rig_create(&rig));
  user.user_id = 1;
  user.name = "alice";
  CHECK(comocap_rig_add_user(rig, &user));
  for (i = 0; i < 4; ++i) {
    comocap_transceiver_info info = COMOCAP_TRANSCEIVER_INFO_INIT;
    info.transceiver_id = 100u + (uint32_t)i;
    info.user_id = COMOCAP_ENVIRONMENT_USER;
    info.position[0] = anchors[i][0];
    info.position[1] = anchors[i][1];
    info.position[2] = anchors[i][2];
    CHECK(comocap_rig_add_transceiver(rig, &info));
    info.transceiver_id = (uint32_t)i;
    info.user_id = 1;
    CHECK(comocap_rig_add_transceiver(rig, &info));
  }
  CHECK(comocap_tracker_create(rig, &config, &tracker));
  comocap_rig_destroy(rig);

  for (step = 1; step <= 50; ++step) {
    double t = step * 0.01;
    for (i = 0; i < 4; ++i) {
      for (j = 0; j < 4; ++j) {
        comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
        double dx = body[i][0] - anchors[j][0], dy = body[i][1] - anchors[j][1],
               dz = body[i][2] - anchors[j][2];
        m.time = t;
        m.from_id = (uint32_t)i;
        m.to_id = 100u + (uint32_t)j;
        m.range = sqrt(dx * dx + dy * dy + dz * dz);
        m.sigma = 0.002;
        CHECK(comocap_tracker_push_ranges(tracker, &m, 1));
      }
    }
    CHECK(comocap_tracker_advance(tracker, t));
  }
  CHECK(comocap_tracker_get_state(tracker, 0, &state));
  printf("consumer: comocap %s, head at (%.4f %.4f %.4f)\n", comocap_get_version_string(),
         state.position[0], state.position[1], state.position[2]);
  comocap_tracker_destroy(tracker);
  comocap_tracker_destroy(NULL);
  return (fabs(state.position[1] - 1.7) < 0.01) ? 0 : 1;
}
