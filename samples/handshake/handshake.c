/* handshake.c - the SDK end to end, through the public C API only:
 *   the CMU handshake pair (subjects 18 and 19) -> simulated UWB transceivers (comocap_sim.h)
 *   -> the cooperative tracker (comocap.h) -> retargeting onto two avatars (comocap_avatar.h)
 *   -> rendering (comocap_render.h): PNG frames, a contact sheet and summary.txt in --out.
 *
 *   handshake [--frames A:B] [--every N] [--method comocap|ms-comocap|env-only] [--side-by-side]
 *             [--window] [--out DIR] [--size WxH]
 *
 * --side-by-side tracks with comocap and env-only at once and draws each frame as two halves.
 * --window plays the scene in a GLFW window: space pause, right arrow step, c camera, m method.
 * Exit codes: 0 ok, 1 failure, 2 bad input. */
#include <comocap/comocap.h>
#include <comocap/comocap_avatar.h>
#include <comocap/comocap_render.h>
#include <comocap/comocap_sim.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#ifndef SAMPLE_DATA_DIR
#define SAMPLE_DATA_DIR "samples/data"
#endif
#define USERS 2
#define RIGHT_WRIST 8 /* the built-in placement's site order: head, chest, pelvis, shoulders, elbows, wrists... */
#define MAX_RANGES 4096
#define MAX_BODY 64
#define HANDSHAKE_M 0.20 /* true right wrists closer than this: the hands are shaking */
#define SHEET_CELLS 16

static const char* const kAvatarFiles[USERS] = {SAMPLE_DATA_DIR "/avatars/human-male.glb",
                                                SAMPLE_DATA_DIR "/avatars/cryptovoxels_vrm0.vrm"};

/* One tracking pipeline: a tracker, its retargeting and the two avatars it poses. */
typedef struct pipeline {
  comocap_method method;
  comocap_tracker tracker;
  comocap_retarget retarget;
  comocap_avatar avatars[USERS];
  uint32_t render_index[USERS];
  double err_sum, err_n;         /* filter position error, all body transceivers */
  double rel_sum, rel_n;         /* relative right-wrist error during the handshake */
  double hand_sum, hand_n;       /* avatar right-hand distance minus the true one, during the handshake */
} pipeline;

static int fail(const char* what, const char* detail) {
  fprintf(stderr, "handshake: %s: %s\n", what, detail);
  return 1;
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static double dist3(const double* a, const double* b) {
  return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

/* The room position of an avatar's right hand (the translation of its world matrix). */
static int right_hand(comocap_avatar avatar, double out[3], float* scratch, uint32_t capacity) {
  int32_t node = -1;
  uint32_t n = 0;
  if (comocap_avatar_get_bone_node(avatar, COMOCAP_BONE_RIGHT_HAND, &node) != COMOCAP_SUCCESS || node < 0) return 0;
  if (comocap_avatar_get_world_matrices(avatar, capacity, &n, scratch) != COMOCAP_SUCCESS) return 0;
  out[0] = scratch[node * 16 + 12], out[1] = scratch[node * 16 + 13], out[2] = scratch[node * 16 + 14];
  return 1;
}

static int pipeline_create(pipeline* p, comocap_method method, comocap_sim_scenario scenario) {
  comocap_rig rig = NULL;
  comocap_tracker_config tc = COMOCAP_TRACKER_CONFIG_INIT;
  int u;
  memset(p, 0, sizeof(*p));
  p->method = method;
  tc.method = method;
  if (comocap_sim_scenario_create_rig(scenario, &rig) != COMOCAP_SUCCESS) return fail("rig", comocap_sim_scenario_last_error(scenario));
  if (comocap_tracker_create(rig, &tc, &p->tracker) != COMOCAP_SUCCESS) return fail("tracker", comocap_rig_last_error(rig));
  comocap_rig_destroy(rig); /* the tracker keeps its own copy */
  if (comocap_retarget_create(p->tracker, NULL, &p->retarget) != COMOCAP_SUCCESS)
    return fail("retarget", comocap_tracker_last_error(p->tracker));
  for (u = 0; u < USERS; ++u) {
    comocap_avatar_load_info li = COMOCAP_AVATAR_LOAD_INFO_INIT;
    li.path = kAvatarFiles[u];
    if (comocap_avatar_create(&p->avatars[u]) != COMOCAP_SUCCESS) return fail("avatar", "out of memory");
    if (comocap_avatar_load(p->avatars[u], &li) != COMOCAP_SUCCESS) return fail("avatar", comocap_avatar_last_error(p->avatars[u]));
    /* The simulator's users are 1 (A, subject 18) and 2 (B, subject 19). */
    if (comocap_retarget_bind(p->retarget, p->avatars[u], (uint32_t)(u + 1)) != COMOCAP_SUCCESS)
      return fail("bind", comocap_retarget_last_error(p->retarget));
  }
  return 0;
}

static void pipeline_destroy(pipeline* p) {
  int u;
  comocap_retarget_destroy(p->retarget);
  for (u = 0; u < USERS; ++u) comocap_avatar_destroy(p->avatars[u]);
  comocap_tracker_destroy(p->tracker);
}

/* One cycle: push the ranges, advance, pose the avatars, and score against the truth. */
static int pipeline_step(pipeline* p, double t, const comocap_range_measurement* ranges, uint32_t n_ranges,
                         const comocap_sim_truth* truth, uint32_t n_truth, int wrist_a, int wrist_b, float* scratch,
                         uint32_t scratch_capacity) {
  comocap_transceiver_state s = COMOCAP_TRANSCEIVER_STATE_INIT;
  comocap_result r;
  double ea[3] = {0}, eb[3] = {0};
  uint32_t k;
  int have_a = 0, have_b = 0;
  (void)comocap_tracker_push_ranges(p->tracker, ranges, n_ranges); /* gated ranges are the filter's business */
  if (comocap_tracker_advance(p->tracker, t) != COMOCAP_SUCCESS) return fail("advance", comocap_tracker_last_error(p->tracker));
  r = comocap_retarget_update(p->retarget);
  if (r != COMOCAP_SUCCESS && r != COMOCAP_NOT_READY) return fail("retarget", comocap_retarget_last_error(p->retarget));
  for (k = 0; k < n_truth; ++k) {
    if (comocap_tracker_get_state(p->tracker, truth[k].transceiver_id, &s) != COMOCAP_SUCCESS || !s.initialised) continue;
    p->err_sum += dist3(s.position, truth[k].position), p->err_n += 1;
    if ((int)k == wrist_a) memcpy(ea, s.position, sizeof(ea)), have_a = 1;
    if ((int)k == wrist_b) memcpy(eb, s.position, sizeof(eb)), have_b = 1;
  }
  if (dist3(truth[wrist_a].position, truth[wrist_b].position) < HANDSHAKE_M) {
    double ha[3], hb[3], d[3];
    const double* ta = truth[wrist_a].position;
    const double* tb = truth[wrist_b].position;
    if (have_a && have_b) {
      for (k = 0; k < 3; ++k) d[k] = (eb[k] - ea[k]) - (tb[k] - ta[k]);
      p->rel_sum += sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), p->rel_n += 1;
    }
    if (r == COMOCAP_SUCCESS && right_hand(p->avatars[0], ha, scratch, scratch_capacity) &&
        right_hand(p->avatars[1], hb, scratch, scratch_capacity)) {
      p->hand_sum += fabs(dist3(ha, hb) - dist3(ta, tb)), p->hand_n += 1;
    }
  }
  return 0;
}

/* Camera views ('c' cycles them): the pair from the side of their approach, the hands close up,
 * from the front, from above. */
#define VIEWS 4
static void set_view(int view, const double* wrists_mid, const double* approach, comocap_render_frame_info* fi) {
  /* Looking across the approach axis, neither body hides the handshake. */
  const double ax = approach[0], az = approach[2], an = sqrt(ax * ax + az * az) > 1e-9 ? sqrt(ax * ax + az * az) : 1.0;
  fi->camera = view == 2 ? COMOCAP_RENDER_CAMERA_FRONT : view == 3 ? COMOCAP_RENDER_CAMERA_TOP : COMOCAP_RENDER_CAMERA_CONTACT;
  fi->across[0] = (float)(-az / an), fi->across[1] = 0.0f, fi->across[2] = (float)(ax / an);
  fi->focus[0] = (float)wrists_mid[0], fi->focus[1] = view == 1 ? (float)wrists_mid[1] : 0.9f, fi->focus[2] = (float)wrists_mid[2];
  fi->extent = view == 1 ? 0.6f : 2.2f;
}

/* Draws one pipeline's avatars and copies the frame into dst (stride: its row length in pixels). */
static int draw_into(comocap_renderer renderer, const pipeline* p, uint32_t avatar_total, int view, const double* focus,
                     const double* approach, uint8_t* frame, uint32_t frame_bytes, uint8_t* dst, int w, int h, int stride) {
  comocap_bool32 visible[8] = {0};
  comocap_render_frame_info fi = COMOCAP_RENDER_FRAME_INFO_INIT;
  uint32_t n = 0;
  int u, y;
  for (u = 0; u < USERS; ++u) visible[p->render_index[u]] = 1;
  fi.visible = visible, fi.visible_count = avatar_total;
  set_view(view, focus, approach, &fi);
  if (comocap_renderer_draw(renderer, &fi) != COMOCAP_SUCCESS) return fail("draw", comocap_renderer_last_error(renderer));
  if (comocap_renderer_read_pixels(renderer, frame_bytes, &n, frame) != COMOCAP_SUCCESS)
    return fail("read", comocap_renderer_last_error(renderer));
  for (y = 0; y < h; ++y) memcpy(dst + (size_t)y * stride * 4, frame + (size_t)y * w * 4, (size_t)w * 4);
  return 0;
}

static int parse_options(int argc, char** argv, int* first, int* last, int* every, comocap_method* method, int* side,
                         int* window, const char** out, int* w, int* h) {
  int i;
  for (i = 1; i < argc; ++i) {
    const char* a = argv[i];
    const char* v = i + 1 < argc ? argv[i + 1] : NULL;
    if (!strcmp(a, "--side-by-side")) { *side = 1; continue; }
    if (!strcmp(a, "--window")) { *window = 1; continue; }
    if (v == NULL) return fprintf(stderr, "handshake: %s wants a value (see the top of handshake.c)\n", a), 2;
    else if (!strcmp(a, "--frames") && (sscanf(v, "%d:%d", first, last) != 2 || *first < 0 || *last < *first))
      return fprintf(stderr, "handshake: --frames wants A:B with 0 <= A <= B, not '%s'\n", v), 2;
    else if (!strcmp(a, "--every") && (sscanf(v, "%d", every) != 1 || *every < 1))
      return fprintf(stderr, "handshake: --every wants a positive integer, not '%s'\n", v), 2;
    else if (!strcmp(a, "--method") && (comocap_method_from_name(v, method) != COMOCAP_SUCCESS || *method == COMOCAP_METHOD_JOINT))
      return fprintf(stderr, "handshake: --method wants comocap, ms-comocap or env-only, not '%s'\n", v), 2;
    else if (!strcmp(a, "--size") && (sscanf(v, "%dx%d", w, h) != 2 || *w < 16 || *h < 16 || *w > 4096 || *h > 4096))
      return fprintf(stderr, "handshake: --size wants WxH within 16..4096, not '%s'\n", v), 2;
    else if (!strcmp(a, "--out")) *out = v;
    else if (strcmp(a, "--frames") && strcmp(a, "--every") && strcmp(a, "--method") && strcmp(a, "--size"))
      return fprintf(stderr, "handshake: unknown option %s\n", a), 2;
    ++i;
  }
  return 0;
}

int main(int argc, char** argv) {
  int first = 0, last = -1, every = 1, side = 0, window = 0, w = 480, h = 360, rc, u, f, paused = 0;
  comocap_method method = COMOCAP_METHOD_COMOCAP;
  int view = 0;
  const char* out = "out/handshake";
  char path[4096];
  comocap_sim_config so = COMOCAP_SIM_CONFIG_INIT;
  comocap_sim_scenario scenario = NULL;
  comocap_sim_info info = COMOCAP_SIM_INFO_INIT;
  comocap_renderer renderer = NULL;
  comocap_renderer_config ci = COMOCAP_RENDERER_CONFIG_INIT;
  pipeline pipes[3];
  int n_pipes, n_draw, shown = 0, wrist_a, wrist_b, drawn = 0, per_user;
  static comocap_range_measurement ranges[MAX_RANGES];
  static comocap_sim_truth truth[MAX_BODY];
  static float scratch[16 * 1024];
  uint8_t *frame = NULL, *composed = NULL, *sheet = NULL;
  uint32_t frame_bytes, n_truth = 0, n_ranges = 0, avatar_total = 0;
  double t = 0.0, track_s = 0.0, render_s = 0.0, t0, focus[3] = {0, 0.9, 0};
  FILE* summary;

  if ((rc = parse_options(argc, argv, &first, &last, &every, &method, &side, &window, &out, &w, &h)) != 0) return rc;

  /* 1. The simulated room: the CMU pair, right wrists aligned to 0.12 m, room4 anchors, 2 mm noise, 120 Hz. */
  so.layout = "room4", so.rate_hz = 120.0, so.noise_sigma = 0.002, so.contact_distance = 0.12;
  if (comocap_sim_scenario_create_bvh(SAMPLE_DATA_DIR "/mocap/cmu/18_01.bvh", SAMPLE_DATA_DIR "/mocap/cmu/19_01.bvh", &so,
                                      &scenario) != COMOCAP_SUCCESS)
    return fail("scenario", comocap_thread_last_error());
  comocap_sim_scenario_get_info(scenario, &info);
  if (last < 0 || last >= (int)info.cycles) last = (int)info.cycles - 1;
  if (first > last) return fprintf(stderr, "handshake: --frames starts after the last cycle %u\n", info.cycles - 1), 2;
  per_user = (int)(info.body_transceivers / USERS);
  wrist_a = RIGHT_WRIST, wrist_b = per_user + RIGHT_WRIST;

  /* 2. One pipeline per method shown: tracker -> retarget -> two avatars. */
  /* A window tracks all three methods at once so that 'm' can switch between them live. */
  n_pipes = window ? 3 : side ? 2 : 1;
  n_draw = side ? 2 : 1;
  if (window) {
    if (pipeline_create(&pipes[0], method, scenario)) return 1;
    if (pipeline_create(&pipes[1], method == COMOCAP_METHOD_ENV_ONLY ? COMOCAP_METHOD_COMOCAP : COMOCAP_METHOD_ENV_ONLY, scenario)) return 1;
    if (pipeline_create(&pipes[2], method == COMOCAP_METHOD_MS_COMOCAP ? COMOCAP_METHOD_COMOCAP : COMOCAP_METHOD_MS_COMOCAP, scenario)) return 1;
    if (side) n_pipes = 2; /* side by side in a window: comocap | env-only, no switching */
    if (side) pipeline_destroy(&pipes[2]);
  } else {
    if (pipeline_create(&pipes[0], side ? COMOCAP_METHOD_COMOCAP : method, scenario)) return 1;
    if (side && pipeline_create(&pipes[1], COMOCAP_METHOD_ENV_ONLY, scenario)) return 1;
  }

  /* 3. The renderer, off-screen (or a window), with every pipeline's avatars. */
  ci.target = window ? COMOCAP_RENDER_WINDOW : COMOCAP_RENDER_OFFSCREEN;
  ci.width = w, ci.height = h, ci.title = "comocap handshake";
  if (comocap_renderer_create(&ci, &renderer) != COMOCAP_SUCCESS) return fail("renderer", comocap_thread_last_error());
  for (f = 0; f < n_pipes; ++f)
    for (u = 0; u < USERS; ++u) {
      comocap_render_avatar_info ai = COMOCAP_RENDER_AVATAR_INFO_INIT;
      ai.avatar = pipes[f].avatars[u];
      if (comocap_renderer_add_avatar(renderer, &ai, &pipes[f].render_index[u]) != COMOCAP_SUCCESS)
        return fail("renderer", comocap_renderer_last_error(renderer));
      ++avatar_total;
    }
  frame_bytes = (uint32_t)w * h * 4;
  frame = malloc(frame_bytes);
  composed = malloc((size_t)frame_bytes * n_draw);
  sheet = calloc((size_t)frame_bytes * n_draw, 1);
  if (!frame || !composed || !sheet) return fail("memory", "out of memory");
  mkdir(out, 0777); /* the parent must exist; "out" is made by the first call in a fresh tree */

  /* Output arrays carry their element type tag (the API checks it). */
  for (n_ranges = 0; n_ranges < MAX_RANGES; ++n_ranges) ranges[n_ranges].type = COMOCAP_TYPE_RANGE_MEASUREMENT;
  for (u = 0; u < MAX_BODY; ++u) truth[u].type = COMOCAP_TYPE_SIM_TRUTH;

  /* 4. Every cycle is tracked (the filter is sequential); frames in A:B are drawn. */
  for (f = 0; f <= last;) {
    int p, show = f >= first && (f - first) % every == 0;
    if (window) {
      int32_t keys[256]; /* the renderer queues at most 256 keys: one call takes them all */
      uint32_t nk = 0, k;
      if (comocap_renderer_poll_keys(renderer, 256, &nk, keys) != COMOCAP_SUCCESS) nk = 0;
      for (k = 0; k < nk; ++k) {
        if (keys[k] == 32) paused = !paused;
        if (keys[k] == 'C') view = (view + 1) % VIEWS;
        if (keys[k] == 'M') shown = (shown + 1) % n_pipes; /* every method is tracked: switch which is drawn */
        if (keys[k] == 262) paused = 1, show = 1; /* step one cycle */
        else if (paused) show = 0;
      }
      if (comocap_renderer_should_close(renderer)) break;
      if (paused && !show) { comocap_renderer_present(renderer); continue; }
    }
    t0 = now_s();
    if (comocap_sim_scenario_step(scenario, &t) != COMOCAP_SUCCESS) break;
    if (comocap_sim_scenario_get_ranges(scenario, MAX_RANGES, &n_ranges, ranges) != COMOCAP_SUCCESS)
      return fail("ranges", comocap_sim_scenario_last_error(scenario));
    if (comocap_sim_scenario_get_truth(scenario, MAX_BODY, &n_truth, truth) != COMOCAP_SUCCESS)
      return fail("truth", comocap_sim_scenario_last_error(scenario));
    for (p = 0; p < n_pipes; ++p)
      if (pipeline_step(&pipes[p], t, ranges, n_ranges, truth, n_truth, wrist_a, wrist_b, scratch, 1024)) return 1;
    track_s += now_s() - t0;
    if (show || window) {
      /* The camera looks at the midpoint of the true right wrists (where the hands meet). */
      for (u = 0; u < 3; ++u) focus[u] = 0.5 * (truth[wrist_a].position[u] + truth[wrist_b].position[u]);
      t0 = now_s();
      for (p = 0; p < n_draw; ++p)
        if (draw_into(renderer, &pipes[side ? p : shown], avatar_total, view, focus, info.approach_axis, frame, frame_bytes,
                      composed + (size_t)p * w * 4, w, h, w * n_draw))
          return 1;
      render_s += now_s() - t0, ++drawn;
      if (window) {
        comocap_renderer_present(renderer); /* shows the last frame drawn (the right half side by side) */
      } else {
        snprintf(path, sizeof(path), "%s/frame_%05d.png", out, f);
        if (comocap_render_write_png(path, w * n_draw, h, composed) != COMOCAP_SUCCESS) return fail("png", comocap_thread_last_error());
        /* Contact sheet: a 4x4 grid of frames shrunk 4x, spread evenly over A:B (each cell keeps
         * the last frame of its sixteenth of the range). */
        {
          const int cw = w / 4, chh = h / 4, cell = (int)((long)(f - first) * SHEET_CELLS / (last - first + 1));
          const int ox = (cell % 4) * cw * n_draw, oy = (cell / 4) * chh;
          int x, y;
          for (y = 0; y < chh; ++y)
            for (x = 0; x < cw * n_draw; ++x)
              memcpy(sheet + (((size_t)(oy + y) * w * n_draw) + ox + x) * 4,
                     composed + (((size_t)y * 4) * w * n_draw + (size_t)x * 4) * 4, 4);
        }
      }
    }
    ++f;
  }

  /* 5. The contact sheet and the summary. */
  if (!window) {
    snprintf(path, sizeof(path), "%s/contact_sheet.png", out);
    if (comocap_render_write_png(path, w * n_draw, h, sheet) != COMOCAP_SUCCESS) return fail("png", comocap_thread_last_error());
  }
  snprintf(path, sizeof(path), "%s/summary.txt", out);
  summary = fopen(path, "w");
  if (summary == NULL) return fail(path, "cannot be written");
  for (f = 0; f < n_pipes; ++f) {
    FILE* streams[2] = {stdout, summary};
    int s;
    for (s = 0; s < 2; ++s) {
      fprintf(streams[s], "method %-10s  filter error %.1f mm  relative right-wrist error at the handshake %.1f mm (%d cycles)"
              "  avatar hand contact error %.1f mm (%d cycles)\n",
              comocap_method_name(pipes[f].method), pipes[f].err_n > 0 ? 1e3 * pipes[f].err_sum / pipes[f].err_n : NAN,
              pipes[f].rel_n > 0 ? 1e3 * pipes[f].rel_sum / pipes[f].rel_n : NAN, (int)pipes[f].rel_n,
              pipes[f].hand_n > 0 ? 1e3 * pipes[f].hand_sum / pipes[f].hand_n : NAN, (int)pipes[f].hand_n);
    }
  }
  fprintf(summary, "cycles tracked %d  frames drawn %d  %dx%d  tracking %.2f ms/cycle  rendering %.1f ms/frame\n", f > 0 ? last + 1 : 0,
          drawn, w * n_draw, h, 1e3 * track_s / (last + 1), drawn ? 1e3 * render_s / drawn : 0.0);
  printf("cycles tracked %d  frames drawn %d  %dx%d  tracking %.2f ms/cycle  rendering %.1f ms/frame\n", last + 1, drawn,
         w * n_draw, h, 1e3 * track_s / (last + 1), drawn ? 1e3 * render_s / drawn : 0.0);
  fclose(summary);
  printf("frames, contact_sheet.png and summary.txt are in %s/\n", out);

  for (f = 0; f < n_pipes; ++f) pipeline_destroy(&pipes[f]);
  comocap_renderer_destroy(renderer);
  comocap_sim_scenario_destroy(scenario);
  free(frame), free(composed), free(sheet);
  return 0;
}
