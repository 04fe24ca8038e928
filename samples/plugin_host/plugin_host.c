/* plugin_host - what an engine does with the comocap plugin, in C99:
 *   1. dlopen() libcomocap_plugin.so and look up its one entry point;
 *   2. negotiate the table version (refusals are reported and end the program);
 *   3. build a two-person rig and a tracker, and track a scene through the table only:
 *      --scene synthetic (default): two walkers with noise made here (scene.h);
 *      --scene handshake: the CMU handshake pair (two BVH files) run through the simulator of
 *      the table's comocap_sim.h group, which gives the rig, each cycle's ranges and the ground truth;
 *   4. with --feed inbox (synthetic scene), a "network" thread pushes each frame's ranges into the
 *      tracker's inbox while the main thread polls once a frame: drain, advance, read.
 * It prints the tracking errors and can write the final estimates to a file (--out) that the C#
 * binding's test compares with its own run of the same scene.
 *
 *   plugin_host [--plugin PATH] [--scene synthetic|handshake] [--frames N] [--method NAME]
 *               [--feed direct|inbox] [--out FILE] [--max-rms-mm X] [--api-version MAJOR.MINOR]
 *               [--bvh-a FILE] [--bvh-b FILE] [--layout NAME]   (handshake scene)
 * (--api-version asks for another table version than the one compiled in, to see a refusal.)
 * Exit codes: 0 ok, 1 failure (including an error bound exceeded), 2 bad input. */
#define _POSIX_C_SOURCE 200809L
#include <comocap/comocap_plugin.h>
#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "scene.h"

enum { kExitOk = 0, kExitFailure = 1, kExitBadInput = 2 };

static const comocap_plugin_api* api; /* the negotiated table */

/* Prints a failed call with the object's message; returns nonzero when r is an error. */
static int failed(comocap_result r, const char* what, const char* message) {
  if (COMOCAP_SUCCEEDED(r)) return 0;
  fprintf(stderr, "plugin_host: %s failed: %s%s%s\n", what, api->result_to_string(r),
          message && *message ? ": " : "", message ? message : "");
  return 1;
}

/* ---- 1 and 2: load and negotiate --------------------------------------------------------- */

static void* load_plugin(const char* path, uint32_t requested_version) {
  comocap_plugin_get_api_fn get_api;
  comocap_result r;
  void* library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
  if (library == NULL) {
    fprintf(stderr, "plugin_host: cannot load %s: %s\n", path, dlerror());
    return NULL;
  }
  /* POSIX allows this conversion of dlsym's object pointer to a function pointer. */
  *(void**)(&get_api) = dlsym(library, COMOCAP_PLUGIN_ENTRY_POINT_NAME);
  if (get_api == NULL) {
    fprintf(stderr, "plugin_host: %s has no %s\n", path, COMOCAP_PLUGIN_ENTRY_POINT_NAME);
    dlclose(library);
    return NULL;
  }
  r = get_api(requested_version, &api);
  if (COMOCAP_FAILED(r)) {
    /* api is NULL here: comocap_result_to_string is behind the table, so print the code. */
    fprintf(stderr, "plugin_host: %s refused table version %u.%u (result %d%s)\n", path,
            COMOCAP_VERSION_MAJOR(requested_version), COMOCAP_VERSION_MINOR(requested_version), (int)r,
            r == COMOCAP_ERROR_VERSION_UNSUPPORTED ? ", COMOCAP_ERROR_VERSION_UNSUPPORTED" : "");
    dlclose(library);
    return NULL;
  }
  if (api->struct_size < COMOCAP_PLUGIN_API_SIZE_2_0) {
    fprintf(stderr, "plugin_host: %s returned a %u-byte table, smaller than 2.0's\n", path,
            api->struct_size);
    dlclose(library);
    return NULL;
  }
  printf("plugin_host: %s: comocap %s, table %u.%u (%u bytes)\n", path, api->get_version_string(),
         COMOCAP_VERSION_MAJOR(api->version), COMOCAP_VERSION_MINOR(api->version), api->struct_size);
  return library;
}

/* ---- 3: rig and tracker -------------------------------------------------------------------- */

static int make_tracker(comocap_method method, comocap_tracker* out_tracker) {
  comocap_rig rig = NULL;
  comocap_tracker_config config = COMOCAP_TRACKER_CONFIG_INIT;
  comocap_result r;
  int u, k, e;
  if (failed(api->rig_create(&rig), "rig_create", NULL)) return 1;
  for (u = 0; u < SCENE_USERS; ++u) {
    comocap_user_info user = COMOCAP_USER_INFO_INIT;
    user.user_id = (uint32_t)(u + 1);
    user.name = u == 0 ? "walker +z" : "walker -z";
    r = api->rig_add_user(rig, &user);
    if (failed(r, "rig_add_user", api->rig_last_error(rig))) goto fail;
    for (k = 0; k < SCENE_PER_USER; ++k) {
      comocap_transceiver_info info = COMOCAP_TRANSCEIVER_INFO_INIT;
      info.transceiver_id = scene_body_id(u, k);
      info.user_id = user.user_id;
      r = api->rig_add_transceiver(rig, &info);
      if (failed(r, "rig_add_transceiver", api->rig_last_error(rig))) goto fail;
    }
  }
  for (e = 0; e < SCENE_ANCHORS; ++e) {
    comocap_transceiver_info info = COMOCAP_TRANSCEIVER_INFO_INIT;
    info.transceiver_id = scene_anchor_id(e);
    info.user_id = COMOCAP_ENVIRONMENT_USER;
    memcpy(info.position, scene_anchors[e], sizeof info.position);
    r = api->rig_add_transceiver(rig, &info);
    if (failed(r, "rig_add_transceiver", api->rig_last_error(rig))) goto fail;
  }
  config.method = method;
  r = api->tracker_create(rig, &config, out_tracker);
  if (failed(r, "tracker_create", api->rig_last_error(rig))) goto fail;
  api->rig_destroy(rig); /* the tracker keeps a copy */
  return 0;
fail:
  api->rig_destroy(rig);
  return 1;
}

/* Errors accumulated over the frames after the tracker has settled. */
typedef struct errors {
  double sum_sq, rel_sum_sq;
  long count, rel_count;
} errors;

static int accumulate(comocap_tracker tracker, int frame, errors* acc) {
  double truth[SCENE_USERS][SCENE_PER_USER][3];
  const double t = scene_frame_time(frame);
  comocap_relative_position rel = COMOCAP_RELATIVE_POSITION_INIT;
  comocap_result r;
  int u, k, a;
  if (t < 0.5) return 0; /* settling after multilateration */
  for (u = 0; u < SCENE_USERS; ++u) scene_body_points(u, t, truth[u]);
  for (u = 0; u < SCENE_USERS; ++u) {
    for (k = 0; k < SCENE_PER_USER; ++k) {
      comocap_transceiver_state s = COMOCAP_TRANSCEIVER_STATE_INIT;
      r = api->tracker_get_state(tracker, scene_body_id(u, k), &s);
      if (failed(r, "tracker_get_state", api->tracker_last_error(tracker))) return 1;
      if (r != COMOCAP_SUCCESS) continue; /* NOT_READY: no estimate yet */
      for (a = 0; a < 3; ++a) acc->sum_sq += (s.position[a] - truth[u][k][a]) * (s.position[a] - truth[u][k][a]);
      ++acc->count;
    }
  }
  /* The vector between the two users' top transceivers: what a handshake needs to be right. */
  r = api->tracker_get_relative(tracker, scene_body_id(0, 12), scene_body_id(1, 12), &rel);
  if (failed(r, "tracker_get_relative", api->tracker_last_error(tracker))) return 1;
  if (r == COMOCAP_SUCCESS) {
    for (a = 0; a < 3; ++a) {
      const double d = rel.offset[a] - (truth[1][12][a] - truth[0][12][a]);
      acc->rel_sum_sq += d * d;
    }
    ++acc->rel_count;
  }
  return 0;
}

/* ---- feeding: straight from the main thread ------------------------------------------------ */

static int track_direct(comocap_tracker tracker, int frames, errors* acc) {
  static comocap_range_measurement batch[SCENE_RANGES_PER_FRAME];
  double truth[SCENE_USERS][SCENE_PER_USER][3];
  uint64_t rng = SCENE_SEED;
  int f;
  for (f = 1; f <= frames; ++f) {
    scene_frame(f, &rng, truth, batch);
    if (failed(api->tracker_push_ranges(tracker, batch, SCENE_RANGES_PER_FRAME), "tracker_push_ranges",
               api->tracker_last_error(tracker)) ||
        failed(api->tracker_advance(tracker, scene_frame_time(f)), "tracker_advance",
               api->tracker_last_error(tracker)) ||
        accumulate(tracker, f, acc)) {
      return 1;
    }
  }
  return 0;
}

/* ---- feeding: a network thread and the inbox ----------------------------------------------- */

typedef struct producer {
  comocap_plugin_inbox inbox;
  int frames;
  pthread_mutex_t mutex; /* guards published, error and stop */
  int published;         /* frames whose ranges are all in the inbox */
  comocap_result error;
  int stop;              /* set by the main thread when it gives up */
  uint64_t full_retries; /* QUEUE_FULL answers retried (the main thread was behind) */
} producer;

static void pause_briefly(long microseconds) {
  struct timespec ts;
  ts.tv_sec = 0;
  ts.tv_nsec = microseconds * 1000L;
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

/* The network thread: it only ever calls inbox_push_ranges. When the inbox is full it waits and
 * retries, so this sample loses nothing; a live receiver might rather drop the batch. */
static int should_stop(producer* p) {
  int stop;
  pthread_mutex_lock(&p->mutex);
  stop = p->stop;
  pthread_mutex_unlock(&p->mutex);
  return stop;
}

static void* produce(void* arg) {
  static comocap_range_measurement batch[SCENE_RANGES_PER_FRAME];
  producer* p = (producer*)arg;
  double truth[SCENE_USERS][SCENE_PER_USER][3];
  uint64_t rng = SCENE_SEED, retries = 0;
  comocap_result r = COMOCAP_SUCCESS;
  int f;
  for (f = 1; f <= p->frames; ++f) {
    scene_frame(f, &rng, truth, batch);
    while ((r = api->inbox_push_ranges(p->inbox, batch, SCENE_RANGES_PER_FRAME)) == COMOCAP_ERROR_QUEUE_FULL) {
      if (should_stop(p)) return NULL;
      ++retries;
      pause_briefly(200);
    }
    pthread_mutex_lock(&p->mutex);
    if (COMOCAP_FAILED(r)) p->error = r;
    else p->published = f;
    p->full_retries = retries;
    pthread_mutex_unlock(&p->mutex);
    if (COMOCAP_FAILED(r)) break;
  }
  return NULL;
}

static int track_inbox(comocap_tracker tracker, int frames, errors* acc) {
  comocap_plugin_inbox_config config = COMOCAP_PLUGIN_INBOX_CONFIG_INIT;
  comocap_plugin_inbox_stats stats = COMOCAP_PLUGIN_INBOX_STATS_INIT;
  comocap_plugin_inbox inbox = NULL;
  producer p;
  pthread_t thread;
  int advanced = 0, polls = 0, status = 0;
  config.capacity = 4 * SCENE_RANGES_PER_FRAME; /* four frames of slack */
  if (failed(api->inbox_create(tracker, &config, &inbox), "inbox_create", NULL)) return 1;
  memset(&p, 0, sizeof p);
  p.inbox = inbox;
  p.frames = frames;
  pthread_mutex_init(&p.mutex, NULL);
  if (pthread_create(&thread, NULL, produce, &p) != 0) {
    fprintf(stderr, "plugin_host: cannot start the producer thread\n");
    api->inbox_destroy(inbox);
    return 1;
  }
  /* The main loop, once a "frame": drain, advance to the newest complete frame, read. */
  while (advanced < frames) {
    int published, f;
    comocap_result error;
    uint32_t delivered = 0, refused = 0;
    pthread_mutex_lock(&p.mutex);
    published = p.published; /* read before draining: every range up to this frame is queued */
    error = p.error;
    pthread_mutex_unlock(&p.mutex);
    if (failed(error, "inbox_push_ranges (network thread)", NULL)) {
      status = 1;
      break;
    }
    if (failed(api->inbox_drain(inbox, &delivered, &refused), "inbox_drain", NULL)) {
      status = 1;
      break;
    }
    if (refused > 0) {
      fprintf(stderr, "plugin_host: the tracker refused %u ranges: %s\n", refused, api->inbox_last_error(inbox));
      status = 1;
      break;
    }
    ++polls;
    /* Step frame by frame so the errors are sampled as in --feed direct. */
    for (f = advanced + 1; f <= published; ++f) {
      if (failed(api->tracker_advance(tracker, scene_frame_time(f)), "tracker_advance",
                 api->tracker_last_error(tracker)) ||
          accumulate(tracker, f, acc)) {
        status = 1;
        break;
      }
      advanced = f;
    }
    if (status) break;
    if (advanced < frames) pause_briefly(1000); /* the rest of the engine's frame */
  }
  pthread_mutex_lock(&p.mutex);
  p.stop = 1; /* a producer waiting for room would otherwise wait for ever */
  pthread_mutex_unlock(&p.mutex);
  pthread_join(thread, NULL);
  if (status == 0 && !failed(api->inbox_get_stats(inbox, &stats), "inbox_get_stats", NULL)) {
    printf("inbox: %d polls, %llu pushed, %llu delivered, %llu refused, high water %u of %u, "
           "%llu full-inbox retries by the network thread\n",
           polls, (unsigned long long)stats.pushed, (unsigned long long)stats.delivered,
           (unsigned long long)stats.refused, stats.high_water, stats.capacity,
           (unsigned long long)p.full_retries);
    /* stats.dropped counts the full-inbox refusals the network thread then retried. */
    if (stats.delivered != (uint64_t)frames * SCENE_RANGES_PER_FRAME || stats.refused != 0) {
      fprintf(stderr, "plugin_host: the inbox lost ranges\n");
      status = 1;
    }
  }
  api->inbox_destroy(inbox); /* after the producer has joined, before the tracker */
  pthread_mutex_destroy(&p.mutex);
  return status;
}


/* ---- the handshake scene: the simulator of the table ---------------------------------------- */

/* Ids of the simulator (comocap_sim.h): user u wears (u + 1) * 100 + k; the built-in placement
 * puts the right wrist at k = 8. */
enum { kRightWristA = 108, kRightWristB = 208 };

typedef struct handshake_options {
  const char* bvh_a;
  const char* bvh_b;
  const char* layout;
} handshake_options;

static int sim_failed(comocap_result r, const char* what, comocap_sim_scenario scenario) {
  return failed(r, what, api->sim_scenario_last_error(scenario));
}

/* Errors of one cycle against the simulator's truth, after 0.5 s of settling. */
static int accumulate_handshake(comocap_tracker tracker, double t, const comocap_sim_truth* truth,
                                uint32_t truth_count, errors* acc) {
  const double* wrist_a = NULL;
  const double* wrist_b = NULL;
  comocap_relative_position rel = COMOCAP_RELATIVE_POSITION_INIT;
  comocap_result r;
  uint32_t i;
  int a;
  if (t < 0.5) return 0;
  for (i = 0; i < truth_count; ++i) {
    comocap_transceiver_state s = COMOCAP_TRANSCEIVER_STATE_INIT;
    if (truth[i].transceiver_id == kRightWristA) wrist_a = truth[i].position;
    if (truth[i].transceiver_id == kRightWristB) wrist_b = truth[i].position;
    r = api->tracker_get_state(tracker, truth[i].transceiver_id, &s);
    if (failed(r, "tracker_get_state", api->tracker_last_error(tracker))) return 1;
    if (r != COMOCAP_SUCCESS) continue; /* NOT_READY */
    for (a = 0; a < 3; ++a) acc->sum_sq += (s.position[a] - truth[i].position[a]) * (s.position[a] - truth[i].position[a]);
    ++acc->count;
  }
  if (wrist_a == NULL || wrist_b == NULL) {
    fprintf(stderr, "plugin_host: the scenario has no right wrists %d and %d\n", kRightWristA, kRightWristB);
    return 1;
  }
  /* A's right wrist to B's: the vector a handshake needs to be right. */
  r = api->tracker_get_relative(tracker, kRightWristA, kRightWristB, &rel);
  if (failed(r, "tracker_get_relative", api->tracker_last_error(tracker))) return 1;
  if (r == COMOCAP_SUCCESS) {
    for (a = 0; a < 3; ++a) {
      const double d = rel.offset[a] - (wrist_b[a] - wrist_a[a]);
      acc->rel_sum_sq += d * d;
    }
    ++acc->rel_count;
  }
  return 0;
}

/* Grows buf (element size bytes) to hold at least count elements; only when a cycle has more
 * than any before, so the steady state does not allocate. */
static int reserve(void** buf, uint32_t* capacity, uint32_t count, size_t size) {
  void* grown;
  if (count <= *capacity) return 0;
  grown = realloc(*buf, (size_t)count * size);
  if (grown == NULL) {
    fprintf(stderr, "plugin_host: out of memory\n");
    return 1;
  }
  *buf = grown;
  *capacity = count;
  return 0;
}

/* Creates the scenario, the tracker on its rig, and tracks up to frames cycles. */
static int track_handshake(const handshake_options* options, comocap_method method, int* frames,
                           comocap_tracker* out_tracker, errors* acc) {
  comocap_sim_config sim = COMOCAP_SIM_CONFIG_INIT;
  comocap_sim_info info = COMOCAP_SIM_INFO_INIT;
  comocap_tracker_config config = COMOCAP_TRACKER_CONFIG_INIT;
  comocap_sim_scenario scenario = NULL;
  comocap_rig rig = NULL;
  comocap_range_measurement* ranges = NULL;
  comocap_position_fix* fixes = NULL;
  comocap_sim_truth* truth = NULL;
  uint32_t range_capacity = 0, fix_capacity = 0, truth_capacity = 0, count, i;
  comocap_result r;
  int f, status = 1;
  if (!COMOCAP_PLUGIN_API_HAS(api, sim_scenario_create_bvh)) {
    fprintf(stderr, "plugin_host: the handshake scene needs the simulator group of the table; the plugin gave %u.%u\n",
            COMOCAP_VERSION_MAJOR(api->version), COMOCAP_VERSION_MINOR(api->version));
    return 1;
  }
  sim.layout = options->layout;
  r = api->sim_scenario_create_bvh(options->bvh_a, options->bvh_b, &sim, &scenario);
  if (failed(r, "sim_scenario_create_bvh", api->thread_last_error())) return 1;
  if (sim_failed(api->sim_scenario_get_info(scenario, &info), "sim_scenario_get_info", scenario) ||
      sim_failed(api->sim_scenario_create_rig(scenario, &rig), "sim_scenario_create_rig", scenario)) {
    goto done;
  }
  config.method = method;
  r = api->tracker_create(rig, &config, out_tracker);
  if (failed(r, "tracker_create", api->rig_last_error(rig))) goto done;
  if (*frames > (int)info.cycles) *frames = (int)info.cycles;
  printf("plugin_host: handshake %s + %s, layout %s: %u users, %u body + %u environment transceivers, "
         "%d of %u cycles at %.0f Hz, %s, B moved %.3f m\n",
         options->bvh_a, options->bvh_b, options->layout, info.users, info.body_transceivers,
         info.environment_transceivers, *frames, info.cycles, info.rate_hz, api->method_name(method),
         info.alignment_shift);
  for (f = 1; f <= *frames; ++f) {
    double t = 0.0;
    if (sim_failed(api->sim_scenario_step(scenario, &t), "sim_scenario_step", scenario)) goto done;
    /* Two-call idiom: ask the count, then fill (the buffers grow only on a new maximum). */
    if (sim_failed(api->sim_scenario_get_ranges(scenario, 0, &count, NULL), "sim_scenario_get_ranges", scenario) ||
        reserve((void**)&ranges, &range_capacity, count, sizeof *ranges)) {
      goto done;
    }
    for (i = 0; i < count; ++i) {
      comocap_range_measurement init = COMOCAP_RANGE_MEASUREMENT_INIT;
      ranges[i] = init;
    }
    if (sim_failed(api->sim_scenario_get_ranges(scenario, count, &count, ranges), "sim_scenario_get_ranges", scenario) ||
        failed(api->tracker_push_ranges(*out_tracker, ranges, count), "tracker_push_ranges",
               api->tracker_last_error(*out_tracker))) {
      goto done;
    }
    if (sim_failed(api->sim_scenario_get_fixes(scenario, 0, &count, NULL), "sim_scenario_get_fixes", scenario) ||
        reserve((void**)&fixes, &fix_capacity, count, sizeof *fixes)) {
      goto done;
    }
    for (i = 0; i < count; ++i) {
      comocap_position_fix init = COMOCAP_POSITION_FIX_INIT;
      fixes[i] = init;
    }
    if (count > 0 &&
        sim_failed(api->sim_scenario_get_fixes(scenario, count, &count, fixes), "sim_scenario_get_fixes", scenario)) {
      goto done;
    }
    for (i = 0; i < count; ++i) {
      if (failed(api->tracker_push_fix(*out_tracker, &fixes[i]), "tracker_push_fix",
                 api->tracker_last_error(*out_tracker))) {
        goto done;
      }
    }
    if (failed(api->tracker_advance(*out_tracker, t), "tracker_advance", api->tracker_last_error(*out_tracker)) ||
        sim_failed(api->sim_scenario_get_truth(scenario, 0, &count, NULL), "sim_scenario_get_truth", scenario) ||
        reserve((void**)&truth, &truth_capacity, count, sizeof *truth)) {
      goto done;
    }
    for (i = 0; i < count; ++i) {
      comocap_sim_truth init = COMOCAP_SIM_TRUTH_INIT;
      truth[i] = init;
    }
    if (sim_failed(api->sim_scenario_get_truth(scenario, count, &count, truth), "sim_scenario_get_truth", scenario) ||
        accumulate_handshake(*out_tracker, t, truth, count, acc)) {
      goto done;
    }
  }
  status = 0;
done:
  free(ranges);
  free(fixes);
  free(truth);
  api->rig_destroy(rig); /* the tracker keeps a copy */
  api->sim_scenario_destroy(scenario);
  return status;
}

/* ---- output -------------------------------------------------------------------------------- */

/* One line per body transceiver in rig order: id initialised p[3] v[3] P[9], full precision. */
enum { kMaxBody = 256 };

static int write_estimates(comocap_tracker tracker, const char* path) {
  static comocap_transceiver_state states[kMaxBody];
  uint32_t count = 0, i;
  int a;
  FILE* file;
  comocap_result r;
  for (i = 0; i < kMaxBody; ++i) {
    comocap_transceiver_state init = COMOCAP_TRANSCEIVER_STATE_INIT;
    states[i] = init;
  }
  r = api->tracker_get_states(tracker, kMaxBody, &count, states);
  if (failed(r, "tracker_get_states", api->tracker_last_error(tracker))) return 1;
  file = fopen(path, "w");
  if (file == NULL) {
    fprintf(stderr, "plugin_host: cannot write %s: %s\n", path, strerror(errno));
    return 1;
  }
  fprintf(file, "# comocap plugin_host final estimates at t=%.17g: id initialised p[3] v[3] P[9]\n",
          api->tracker_time(tracker));
  for (i = 0; i < count; ++i) {
    fprintf(file, "%u %d", states[i].transceiver_id, states[i].initialised);
    for (a = 0; a < 3; ++a) fprintf(file, " %.17g", states[i].position[a]);
    for (a = 0; a < 3; ++a) fprintf(file, " %.17g", states[i].velocity[a]);
    for (a = 0; a < 9; ++a) fprintf(file, " %.17g", states[i].position_covariance[a]);
    fputc('\n', file);
  }
  if (fclose(file) != 0) {
    fprintf(stderr, "plugin_host: cannot write %s: %s\n", path, strerror(errno));
    return 1;
  }
  printf("plugin_host: wrote %u final estimates to %s\n", count, path);
  return 0;
}

/* ---- main ------------------------------------------------------------------------------------ */

static int usage(const char* problem) {
  fprintf(stderr,
          "plugin_host: %s\n"
          "usage: plugin_host [--plugin PATH] [--scene synthetic|handshake] [--frames N] [--method NAME]\n"
          "                   [--feed direct|inbox] [--out FILE] [--max-rms-mm X] [--api-version MAJOR.MINOR]\n"
          "                   [--bvh-a FILE] [--bvh-b FILE] [--layout paper2|room4|room8|FILE]  (handshake)\n",
          problem);
  return kExitBadInput;
}

int main(int argc, char** argv) {
  const char* plugin_path = "libcomocap_plugin.so"; /* found through LD_LIBRARY_PATH */
  const char* method_name = "comocap";
  const char* feed = "direct";
  const char* out_path = NULL;
  const char* scene = "synthetic";
  handshake_options handshake = {"samples/data/mocap/cmu/18_01.bvh", "samples/data/mocap/cmu/19_01.bvh", "room4"};
  int frames = 300, i, status;
  double max_rms_mm = 0.0, rms_mm, rel_mm;
  uint32_t requested_version = COMOCAP_PLUGIN_API_VERSION;
  void* library;
  comocap_method method;
  comocap_tracker tracker = NULL;
  comocap_step_diagnostics diag = COMOCAP_STEP_DIAGNOSTICS_INIT;
  errors acc = {0.0, 0.0, 0, 0};

  for (i = 1; i < argc; ++i) {
    const char* value = i + 1 < argc ? argv[i + 1] : NULL;
    char* end = NULL;
    if (strcmp(argv[i], "--help") == 0) {
      usage("the comocap plugin driven by a host");
      return kExitOk;
    }
    if (value == NULL) return usage("every option takes a value");
    if (strcmp(argv[i], "--plugin") == 0) {
      plugin_path = value;
    } else if (strcmp(argv[i], "--frames") == 0) {
      long n = strtol(value, &end, 10);
      if (*end != '\0' || n < 1 || n > 1000000) return usage("--frames wants an integer in [1, 1000000]");
      frames = (int)n;
    } else if (strcmp(argv[i], "--method") == 0) {
      method_name = value;
    } else if (strcmp(argv[i], "--feed") == 0) {
      if (strcmp(value, "direct") != 0 && strcmp(value, "inbox") != 0) return usage("--feed wants direct or inbox");
      feed = value;
    } else if (strcmp(argv[i], "--scene") == 0) {
      if (strcmp(value, "synthetic") != 0 && strcmp(value, "handshake") != 0) return usage("--scene wants synthetic or handshake");
      scene = value;
    } else if (strcmp(argv[i], "--bvh-a") == 0) {
      handshake.bvh_a = value;
    } else if (strcmp(argv[i], "--bvh-b") == 0) {
      handshake.bvh_b = value;
    } else if (strcmp(argv[i], "--layout") == 0) {
      handshake.layout = value;
    } else if (strcmp(argv[i], "--out") == 0) {
      out_path = value;
    } else if (strcmp(argv[i], "--api-version") == 0) {
      unsigned long major = strtoul(value, &end, 10), minor = 0;
      if (*end == '.') minor = strtoul(end + 1, &end, 10);
      if (*end != '\0' || major > 1023 || minor > 1023) return usage("--api-version wants MAJOR.MINOR");
      requested_version = COMOCAP_MAKE_VERSION(major, minor, 0);
    } else if (strcmp(argv[i], "--max-rms-mm") == 0) {
      max_rms_mm = strtod(value, &end);
      if (*end != '\0' || !(max_rms_mm > 0.0)) return usage("--max-rms-mm wants a positive number");
    } else {
      return usage("unknown option");
    }
    ++i;
  }
  if (strcmp(scene, "handshake") == 0 && strcmp(feed, "inbox") == 0) {
    return usage("--feed inbox is for the synthetic scene (the handshake is fed directly)");
  }

  library = load_plugin(plugin_path, requested_version);
  if (library == NULL) return kExitFailure;
  if (COMOCAP_FAILED(api->method_from_name(method_name, &method))) {
    dlclose(library);
    return usage("--method wants comocap, ms-comocap, env-only or joint");
  }
  if (strcmp(scene, "handshake") == 0) {
    status = track_handshake(&handshake, method, &frames, &tracker, &acc);
    if (status != 0 && tracker == NULL) {
      dlclose(library);
      return kExitFailure;
    }
  } else {
    if (make_tracker(method, &tracker)) {
      dlclose(library);
      return kExitFailure;
    }
    printf("plugin_host: %d users x %d transceivers, %d anchors, %d frames at %.0f Hz, %s, feed %s\n",
           SCENE_USERS, SCENE_PER_USER, SCENE_ANCHORS, frames, SCENE_RATE, api->method_name(method), feed);
    status = strcmp(feed, "inbox") == 0 ? track_inbox(tracker, frames, &acc) : track_direct(tracker, frames, &acc);
  }
  if (status == 0 && failed(api->tracker_get_diagnostics(tracker, &diag), "tracker_get_diagnostics",
                            api->tracker_last_error(tracker))) {
    status = 1;
  }
  if (status == 0) {
    rms_mm = acc.count ? 1000.0 * sqrt(acc.sum_sq / acc.count) : -1.0;
    rel_mm = acc.rel_count ? 1000.0 * sqrt(acc.rel_sum_sq / acc.rel_count) : -1.0;
    printf("rms_mm %.3f (3-D error of every body transceiver after 0.5 s, %ld samples)\n", rms_mm, acc.count);
    if (strcmp(scene, "handshake") == 0) {
      printf("rel_wrist_rms_mm %.3f (error of the vector from A's right wrist to B's, %ld samples)\n", rel_mm,
             acc.rel_count);
    } else {
      printf("rel_rms_mm %.3f (error of the vector between the users' top transceivers)\n", rel_mm);
    }
    printf("ranges used %llu, gated %llu\n", (unsigned long long)diag.total_used,
           (unsigned long long)diag.total_gated);
    if (acc.count == 0) {
      fprintf(stderr, "plugin_host: no estimate after 0.5 s (run more than 60 frames)\n");
      status = 1;
    } else if (max_rms_mm > 0.0 && rms_mm > max_rms_mm) {
      fprintf(stderr, "plugin_host: rms_mm %.3f exceeds --max-rms-mm %.3f\n", rms_mm, max_rms_mm);
      status = 1;
    }
  }
  if (status == 0 && out_path) status = write_estimates(tracker, out_path);
  api->tracker_destroy(tracker);
  dlclose(library); /* after every handle made through it is gone */
  return status ? kExitFailure : kExitOk;
}
