/* scene.h - a synthetic two-person scene: 13 transceivers on each person, 4 anchors in the room,
 * every range between them at 120 Hz with 2 mm noise. The two walk towards each other and meet.
 *
 * It is written so that another language reproduces it bit for bit (plugin/unity/tests does, in
 * C#): an integer generator (splitmix64) and Irwin-Hall noise (twelve uniforms minus six), no
 * library random numbers; operations in a fixed order; the file that includes it is compiled with
 * -ffp-contract=off so that no multiply-add is fused. */
#ifndef COMOCAP_SAMPLE_SCENE_H_
#define COMOCAP_SAMPLE_SCENE_H_

#include <comocap/comocap.h>
#include <math.h>
#include <stdint.h>

#define SCENE_USERS 2
#define SCENE_PER_USER 13
#define SCENE_ANCHORS 4
#define SCENE_RATE 120.0
#define SCENE_SIGMA 0.002
#define SCENE_SEED 7u
#define SCENE_PI 3.14159265358979323846
/* Ranges per frame: each body transceiver to each anchor, plus every pair of body transceivers. */
#define SCENE_BODY (SCENE_USERS * SCENE_PER_USER)
#define SCENE_RANGES_PER_FRAME (SCENE_BODY * SCENE_ANCHORS + SCENE_BODY * (SCENE_BODY - 1) / 2)

static const double scene_anchors[SCENE_ANCHORS][3] = {
    {-3, 0.2, -3}, {3, 2.5, -3}, {3, 0.2, 3}, {-3, 2.5, 3}};

static uint32_t scene_body_id(int user, int k) { return (uint32_t)((user + 1) * 100 + k); }
static uint32_t scene_anchor_id(int e) { return (uint32_t)(1000 + e); }
static double scene_frame_time(int frame) { return frame / SCENE_RATE; }

static uint64_t scene_next_u64(uint64_t* s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/* Zero-mean noise with standard deviation sigma (Irwin-Hall: bounded at 6 sigma, near normal). */
static double scene_noise(uint64_t* s, double sigma) {
  double sum = 0.0;
  int i;
  for (i = 0; i < 12; ++i) sum += (double)(scene_next_u64(s) >> 11) * (1.0 / 9007199254740992.0);
  return sigma * (sum - 6.0);
}

/* A body of 13 points around a walking centre; user 0 walks +z, user 1 walks -z; they meet. */
static void scene_body_points(int user, double t, double out[SCENE_PER_USER][3]) {
  const double dir = user == 0 ? 1.0 : -1.0;
  const double z0 = -1.0 * dir, speed = 0.35 * dir;
  const double cz = z0 + speed * (t < 2.0 ? t : 2.0);
  int k;
  for (k = 0; k < SCENE_PER_USER; ++k) {
    const double a = 2.0 * SCENE_PI * k / SCENE_PER_USER;
    out[k][0] = 0.2 * cos(a) + (user == 0 ? 0.0 : 0.05);
    out[k][1] = 0.1 + 1.6 * k / (SCENE_PER_USER - 1);
    out[k][2] = cz + 0.12 * sin(a) + 0.05 * sin(3.0 * t + k);
  }
}

static double scene_distance(const double* a, const double* b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return sqrt(dx * dx + dy * dy + dz * dz);
}

/* Fills out[SCENE_RANGES_PER_FRAME] with the ranges of one frame and truth with the positions. */
static void scene_frame(int frame, uint64_t* rng, double truth[SCENE_USERS][SCENE_PER_USER][3],
                        comocap_range_measurement* out) {
  const double t = scene_frame_time(frame);
  int u, k, v, j, e, n = 0;
  for (u = 0; u < SCENE_USERS; ++u) scene_body_points(u, t, truth[u]);
  for (u = 0; u < SCENE_USERS; ++u) {
    for (k = 0; k < SCENE_PER_USER; ++k) {
      for (e = 0; e < SCENE_ANCHORS; ++e) {
        comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
        m.time = t;
        m.from_id = scene_body_id(u, k);
        m.to_id = scene_anchor_id(e);
        m.range = scene_distance(truth[u][k], scene_anchors[e]) + scene_noise(rng, SCENE_SIGMA);
        m.sigma = SCENE_SIGMA;
        out[n++] = m;
      }
      for (v = u; v < SCENE_USERS; ++v) {
        for (j = (v == u ? k + 1 : 0); j < SCENE_PER_USER; ++j) {
          comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
          m.time = t;
          m.from_id = scene_body_id(u, k);
          m.to_id = scene_body_id(v, j);
          m.range = scene_distance(truth[u][k], truth[v][j]) + scene_noise(rng, SCENE_SIGMA);
          m.sigma = SCENE_SIGMA;
          out[n++] = m;
        }
      }
    }
  }
}

#endif /* COMOCAP_SAMPLE_SCENE_H_ */
