/* The engine's threading pattern through the plugin's table: one producer ("network") thread
 * pushes each frame's ranges into a tracker's inbox while the main thread polls once a frame -
 * drain, advance, read. Built and run under ThreadSanitizer by scripts/tsan-test.sh.
 *   1. lossless: the producer retries when the inbox is full; the final estimates must equal,
 *      bit for bit, those of the same scene pushed directly from one thread;
 *   2. lossy: a small inbox, a producer that never retries and a slow consumer; every range must
 *      be accounted for (pushed + dropped = produced, delivered + refused = pushed) and the drops
 *      must match what the producer was told.
 *   inbox_threads_test PATH_TO_PLUGIN */
#define _POSIX_C_SOURCE 200809L
#include <comocap/comocap_plugin.h>
#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "../../samples/plugin_host/scene.h"

static const comocap_plugin_api* api;
static int failures;

#define EXPECT(cond)                                                       \
  do {                                                                     \
    if (!(cond)) {                                                         \
      fprintf(stderr, "%s:%d: expected %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                          \
    }                                                                      \
  } while (0)

#define CHECK_OK(call)                                                                         \
  do {                                                                                         \
    comocap_result r_ = (call);                                                                \
    if (COMOCAP_FAILED(r_)) {                                                                  \
      fprintf(stderr, "%s:%d: %s: %s\n", __FILE__, __LINE__, #call, api->result_to_string(r_)); \
      return 1;                                                                                \
    }                                                                                          \
  } while (0)

static void sleep_us(long us) {
  struct timespec ts;
  ts.tv_sec = 0;
  ts.tv_nsec = us * 1000L;
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

static int make_tracker(comocap_tracker* out) {
  comocap_rig rig = NULL;
  int u, k, e;
  CHECK_OK(api->rig_create(&rig));
  for (u = 0; u < SCENE_USERS; ++u) {
    comocap_user_info user = COMOCAP_USER_INFO_INIT;
    user.user_id = (uint32_t)(u + 1);
    CHECK_OK(api->rig_add_user(rig, &user));
    for (k = 0; k < SCENE_PER_USER; ++k) {
      comocap_transceiver_info info = COMOCAP_TRANSCEIVER_INFO_INIT;
      info.transceiver_id = scene_body_id(u, k);
      info.user_id = user.user_id;
      CHECK_OK(api->rig_add_transceiver(rig, &info));
    }
  }
  for (e = 0; e < SCENE_ANCHORS; ++e) {
    comocap_transceiver_info info = COMOCAP_TRANSCEIVER_INFO_INIT;
    info.transceiver_id = scene_anchor_id(e);
    info.user_id = COMOCAP_ENVIRONMENT_USER;
    memcpy(info.position, scene_anchors[e], sizeof info.position);
    CHECK_OK(api->rig_add_transceiver(rig, &info));
  }
  CHECK_OK(api->tracker_create(rig, NULL, out));
  api->rig_destroy(rig);
  return 0;
}

typedef struct shared {
  comocap_plugin_inbox inbox;
  int frames, retry;
  long pace_us;          /* the producer's pause between frames */
  uint64_t retries;      /* producer only until joined */
  pthread_mutex_t mutex; /* guards the fields below */
  int published;         /* the newest frame whose push returned (accepted or dropped) */
  uint64_t accepted, dropped, dropped_batches;
  comocap_result error;
} shared;

static void* produce(void* arg) {
  static comocap_range_measurement batch[SCENE_RANGES_PER_FRAME];
  shared* s = (shared*)arg;
  double truth[SCENE_USERS][SCENE_PER_USER][3];
  uint64_t rng = SCENE_SEED;
  int f;
  for (f = 1; f <= s->frames; ++f) {
    comocap_result r;
    comocap_plugin_inbox_stats stats = COMOCAP_PLUGIN_INBOX_STATS_INIT;
    scene_frame(f, &rng, truth, batch);
    while ((r = api->inbox_push_ranges(s->inbox, batch, SCENE_RANGES_PER_FRAME)) == COMOCAP_ERROR_QUEUE_FULL &&
           s->retry) {
      ++s->retries;
      sleep_us(100);
    }
    /* Stats are readable from any thread. */
    if (COMOCAP_FAILED(api->inbox_get_stats(s->inbox, &stats))) r = COMOCAP_ERROR_RUNTIME_FAILURE;
    pthread_mutex_lock(&s->mutex);
    if (r == COMOCAP_SUCCESS) {
      s->accepted += SCENE_RANGES_PER_FRAME;
    } else if (r == COMOCAP_ERROR_QUEUE_FULL) {
      s->dropped += SCENE_RANGES_PER_FRAME;
      s->dropped_batches += 1;
    } else {
      s->error = r;
    }
    s->published = f;
    pthread_mutex_unlock(&s->mutex);
    if (s->error != COMOCAP_SUCCESS) break; /* only this thread writes error */
    if (s->pace_us > 0) sleep_us(s->pace_us);
  }
  return NULL;
}

/* Runs the scene through an inbox with a producer thread; the consumer polls every poll_us. */
static int run_threaded(comocap_tracker tracker, uint32_t capacity, int frames, int retry, long pace_us,
                        long poll_us, shared* s, comocap_plugin_inbox_stats* out_stats) {
  comocap_plugin_inbox_config config = COMOCAP_PLUGIN_INBOX_CONFIG_INIT;
  pthread_t thread;
  int advanced = 0, done = 0;
  config.capacity = capacity;
  memset(s, 0, sizeof *s);
  CHECK_OK(api->inbox_create(tracker, &config, &s->inbox));
  s->frames = frames;
  s->retry = retry;
  s->pace_us = pace_us;
  pthread_mutex_init(&s->mutex, NULL);
  if (pthread_create(&thread, NULL, produce, s) != 0) return 1;
  while (!done) {
    int published, f;
    pthread_mutex_lock(&s->mutex);
    published = s->published;
    done = published == frames || s->error != COMOCAP_SUCCESS;
    pthread_mutex_unlock(&s->mutex);
    CHECK_OK(api->inbox_drain(s->inbox, NULL, NULL));
    for (f = advanced + 1; f <= published; ++f) CHECK_OK(api->tracker_advance(tracker, scene_frame_time(f)));
    if (published > advanced) advanced = published;
    if (!done) sleep_us(poll_us);
  }
  pthread_join(thread, NULL);
  CHECK_OK(api->inbox_drain(s->inbox, NULL, NULL)); /* anything pushed after the last poll */
  CHECK_OK(api->inbox_get_stats(s->inbox, out_stats));
  api->inbox_destroy(s->inbox);
  pthread_mutex_destroy(&s->mutex);
  EXPECT(s->error == COMOCAP_SUCCESS);
  return 0;
}

static int states_of(comocap_tracker tracker, comocap_transceiver_state states[SCENE_BODY]) {
  uint32_t count = 0, i;
  for (i = 0; i < SCENE_BODY; ++i) {
    comocap_transceiver_state init = COMOCAP_TRANSCEIVER_STATE_INIT;
    states[i] = init;
  }
  CHECK_OK(api->tracker_get_states(tracker, SCENE_BODY, &count, states));
  EXPECT(count == SCENE_BODY);
  return 0;
}

static int lossless(void) {
  static comocap_range_measurement batch[SCENE_RANGES_PER_FRAME];
  const int frames = 90;
  comocap_tracker direct = NULL, threaded = NULL;
  comocap_transceiver_state a[SCENE_BODY], b[SCENE_BODY];
  comocap_plugin_inbox_stats stats = COMOCAP_PLUGIN_INBOX_STATS_INIT;
  double truth[SCENE_USERS][SCENE_PER_USER][3];
  uint64_t rng = SCENE_SEED;
  shared s;
  int f, i;
  if (make_tracker(&direct) || make_tracker(&threaded)) return 1;
  for (f = 1; f <= frames; ++f) {
    scene_frame(f, &rng, truth, batch);
    CHECK_OK(api->tracker_push_ranges(direct, batch, SCENE_RANGES_PER_FRAME));
    CHECK_OK(api->tracker_advance(direct, scene_frame_time(f)));
  }
  if (run_threaded(threaded, 3 * SCENE_RANGES_PER_FRAME, frames, 1, 0, 500, &s, &stats)) return 1;
  EXPECT(stats.pushed == (uint64_t)frames * SCENE_RANGES_PER_FRAME);
  EXPECT(stats.delivered == stats.pushed);
  EXPECT(stats.refused == 0);
  /* Full-inbox refusals the producer retried are counted too: as many as it was told about. */
  EXPECT(stats.dropped == s.retries * SCENE_RANGES_PER_FRAME);
  EXPECT(stats.high_water <= stats.capacity);
  if (states_of(direct, a) || states_of(threaded, b)) return 1;
  for (i = 0; i < SCENE_BODY; ++i) {
    EXPECT(a[i].initialised == 1 && b[i].initialised == 1);
    EXPECT(memcmp(a[i].position, b[i].position, sizeof a[i].position) == 0);
    EXPECT(memcmp(a[i].position_covariance, b[i].position_covariance, sizeof a[i].position_covariance) == 0);
  }
  printf("lossless: %llu ranges through the inbox, high water %u of %u, %llu full-inbox retries, "
         "estimates equal to direct\n",
         (unsigned long long)stats.delivered, stats.high_water, stats.capacity, (unsigned long long)s.retries);
  api->tracker_destroy(threaded);
  api->tracker_destroy(direct);
  return 0;
}

static int lossy(void) {
  const int frames = 120;
  comocap_tracker tracker = NULL;
  comocap_plugin_inbox_stats stats = COMOCAP_PLUGIN_INBOX_STATS_INIT;
  shared s;
  if (make_tracker(&tracker)) return 1;
  /* Room for two frames, a frame every 0.5 ms, a consumer that wakes every 3 ms: it falls behind. */
  if (run_threaded(tracker, 2 * SCENE_RANGES_PER_FRAME, frames, 0, 500, 3000, &s, &stats)) return 1;
  EXPECT(s.dropped > 0);
  EXPECT(s.accepted + s.dropped == (uint64_t)frames * SCENE_RANGES_PER_FRAME);
  EXPECT(stats.pushed == s.accepted);
  EXPECT(stats.dropped == s.dropped);
  EXPECT(stats.dropped_batches == s.dropped_batches);
  EXPECT(stats.delivered + stats.refused == stats.pushed);
  EXPECT(stats.queued == 0);
  EXPECT(stats.high_water <= stats.capacity);
  printf("lossy: %d frames, %llu ranges pushed, %llu dropped in %llu batches, %llu delivered, "
         "%llu refused by the tracker\n",
         frames, (unsigned long long)stats.pushed, (unsigned long long)stats.dropped,
         (unsigned long long)stats.dropped_batches, (unsigned long long)stats.delivered,
         (unsigned long long)stats.refused);
  api->tracker_destroy(tracker);
  return 0;
}

int main(int argc, char** argv) {
  comocap_plugin_get_api_fn get_api;
  void* library;
  if (argc != 2) {
    fprintf(stderr, "usage: inbox_threads_test PATH_TO_PLUGIN\n");
    return 2;
  }
  library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (library == NULL) {
    fprintf(stderr, "cannot load %s: %s\n", argv[1], dlerror());
    return 1;
  }
  *(void**)(&get_api) = dlsym(library, COMOCAP_PLUGIN_ENTRY_POINT_NAME);
  if (get_api == NULL || COMOCAP_FAILED(get_api(COMOCAP_PLUGIN_API_VERSION, &api))) {
    fprintf(stderr, "%s: no usable entry point\n", argv[1]);
    return 1;
  }
  if (lossless() || lossy()) ++failures;
  dlclose(library);
  if (failures) fprintf(stderr, "inbox_threads_test: %d failures\n", failures);
  return failures ? 1 : 0;
}
