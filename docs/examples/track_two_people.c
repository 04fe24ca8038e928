/* track_two_people.c - the C API guide's example (docs/c-api.md): two people, each wearing a head,
 * left-wrist and right-wrist transceiver, walk towards each other in a room with four fixed
 * transceivers. Every cycle all pairs are ranged (exact ranges, so the answer is known); the
 * tracker estimates every transceiver, and we read the gap between the two right wrists as they
 * meet for a handshake.
 *
 * Build: cc -std=c99 track_two_people.c $(pkg-config --cflags --libs comocap) -lm
 * Exit code 0 when the estimated wrist gap is within 1 cm of the truth and A is fully observed. */
#include <comocap/comocap.h>
#include <math.h>
#include <stdio.h>

#define CHECK(call)                                                                          \
  do {                                                                                       \
    comocap_result r_ = (call);                                                              \
    if (COMOCAP_FAILED(r_)) {                                                                \
      fprintf(stderr, "%s: %s\n", #call, comocap_result_to_string(r_));                      \
      return 1;                                                                              \
    }                                                                                        \
  } while (0)

enum { USERS = 2, WORN = 3, ANCHORS = 4, ALL = USERS * WORN + ANCHORS };

/* Ids: user u wears (u + 1) * 100 + k; anchor e is 1000 + e. */
static uint32_t id_of(int i) {
  return i < USERS * WORN ? (uint32_t)((i / WORN + 1) * 100 + i % WORN)
                          : (uint32_t)(1000 + i - USERS * WORN);
}

/* Where transceiver i is at time t (m). A walks +x from x = 0.5, B walks -x from x = 3.5 half a
 * metre to A's side, both at 0.35 m/s, each reaching out 0.4 m with the right hand, so after 3 s
 * the right wrists are 0.1 m apart. The anchors stand in the corners at alternate heights (four in
 * one plane could not fix a point). */
static void truth(int i, double t, const double anchors[ANCHORS][3], double p[3]) {
  static const double height[WORN] = {1.7, 1.0, 1.0}, side_z[WORN] = {0.0, -0.25, 0.25};
  if (i >= USERS * WORN) {
    const double* anchor = anchors[i - USERS * WORN];
    p[0] = anchor[0], p[1] = anchor[1], p[2] = anchor[2];
  } else {
    const int user = i / WORN, k = i % WORN;
    const double facing = user == 0 ? 1.0 : -1.0; /* +x or -x; a person's right is facing * +z */
    p[0] = (user == 0 ? 0.5 + 0.35 * t : 3.5 - 0.35 * t) + (k == 2 ? facing * 0.4 : 0.0);
    p[1] = height[k];
    p[2] = (user == 0 ? 0.0 : 0.5) + facing * side_z[k];
  }
}

int main(void) {
  const double anchors[ANCHORS][3] = {{-1, 0.2, -3}, {5, 2.5, -3}, {5, 0.2, 3}, {-1, 2.5, 3}};
  comocap_rig rig = NULL;
  comocap_tracker tracker = NULL;
  comocap_tracker_config config = COMOCAP_TRACKER_CONFIG_INIT;
  comocap_relative_position gap = COMOCAP_RELATIVE_POSITION_INIT;
  comocap_step_diagnostics diag = COMOCAP_STEP_DIAGNOSTICS_INIT;
  comocap_user_status status = COMOCAP_USER_STATUS_INIT;
  comocap_range_measurement batch[ALL * (ALL - 1) / 2];
  double a[3], b[3], true_gap, est_gap;
  int i, j, step;

  /* 1. The rig: two users, their worn transceivers, and the surveyed anchors. */
  CHECK(comocap_rig_create(&rig));
  for (i = 0; i < USERS; ++i) {
    comocap_user_info user = COMOCAP_USER_INFO_INIT;
    user.user_id = (uint32_t)(i + 1);
    user.name = i == 0 ? "A" : "B";
    CHECK(comocap_rig_add_user(rig, &user));
  }
  for (i = 0; i < ALL; ++i) {
    comocap_transceiver_info info = COMOCAP_TRANSCEIVER_INFO_INIT;
    info.transceiver_id = id_of(i);
    info.user_id = i < USERS * WORN ? (uint32_t)(i / WORN + 1) : COMOCAP_ENVIRONMENT_USER;
    truth(i, 0.0, anchors, info.position); /* only read for anchors */
    CHECK(comocap_rig_add_transceiver(rig, &info));
  }

  /* 2. The tracker: the cooperative method; the rig is copied, so it can go now. */
  config.method = COMOCAP_METHOD_COMOCAP;
  CHECK(comocap_tracker_create(rig, &config, &tracker));
  comocap_rig_destroy(rig);

  /* 3. Each 10 ms cycle: push the range of every pair but anchor-anchor, then advance. */
  for (step = 1; step <= 300; ++step) {
    double t = step * 0.01;
    uint32_t n = 0;
    for (i = 0; i < USERS * WORN; ++i) {
      for (j = i + 1; j < ALL; ++j) {
        comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
        truth(i, t, anchors, a);
        truth(j, t, anchors, b);
        m.time = t;
        m.from_id = id_of(i);
        m.to_id = id_of(j);
        m.range = sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                       (a[2] - b[2]) * (a[2] - b[2]));
        m.flags = COMOCAP_RANGE_FLAG_DEFAULT_SIGMA; /* sigma from config.default_range_sigma */
        batch[n++] = m;
      }
    }
    if (COMOCAP_FAILED(comocap_tracker_push_ranges(tracker, batch, n))) {
      fprintf(stderr, "push: %s\n", comocap_tracker_last_error(tracker));
      return 1;
    }
    CHECK(comocap_tracker_advance(tracker, t));
  }

  /* 4. Read back: the right-wrist gap with its covariance, the step's diagnostics, user status. */
  CHECK(comocap_tracker_get_relative(tracker, 102, 202, &gap));
  CHECK(comocap_tracker_get_diagnostics(tracker, &diag));
  CHECK(comocap_tracker_get_user_status(tracker, 1, &status));
  truth(2, 3.0, anchors, a);
  truth(5, 3.0, anchors, b);
  true_gap = sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                  (b[2] - a[2]) * (b[2] - a[2]));
  est_gap = sqrt(gap.offset[0] * gap.offset[0] + gap.offset[1] * gap.offset[1] +
                 gap.offset[2] * gap.offset[2]);
  printf("right wrists %.4f m apart (true %.4f m), sigma_x %.4f m\n", est_gap, true_gap,
         sqrt(gap.covariance[0]));
  printf("last step: %llu offered, %llu used, %llu gated, NIS %.2f; user A flags 0x%x\n",
         (unsigned long long)diag.offered, (unsigned long long)diag.used,
         (unsigned long long)diag.gated, diag.nis_mean, (unsigned)status.flags);
  comocap_tracker_destroy(tracker);
  return fabs(est_gap - true_gap) < 0.01 && status.flags == COMOCAP_STATUS_OK ? 0 : 1;
}
