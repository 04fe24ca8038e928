// Handles that are safe to misuse: every public function that takes a handle is called with a
// destroyed handle, forged values (a pointer to a stack object, a heap block, random bits), a live
// handle of every other type, and NULL, and must give COMOCAP_ERROR_HANDLE_INVALID (or the
// documented behaviour: destroy is a no-op, last_error a message, ...) without touching the memory
// the value points at. Under AddressSanitizer (make sanitize) a read of freed memory fails the run;
// a dereferenced forged value crashes it everywhere.
//
// The list of calls is checked against the public headers: a function that takes a handle and is
// not covered here (one entry per handle parameter) fails HeadersHaveNoUncoveredHandleFunction.
#include <comocap/comocap.h>
#include <comocap/comocap_avatar.h>
#include <comocap/comocap_io.h>
#include <comocap/comocap_schedule.h>
#include <comocap/comocap_sim.h>
#ifdef COMOCAP_TEST_RENDER
#include <comocap/comocap_render.h>
#endif
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/counting_new.hpp"

namespace {

// The handle types, by their public typedef names.
enum Type { kRig, kTracker, kScheduler, kSource, kRecorder, kAvatar, kRetarget, kScenario, kRenderer, kTypeCount };
const char* const kTypeNames[kTypeCount] = {"comocap_rig",    "comocap_tracker", "comocap_scheduler",
                                            "comocap_source", "comocap_recorder", "comocap_avatar",
                                            "comocap_retarget", "comocap_sim_scenario", "comocap_renderer"};

template <typename H>
H as(uintptr_t v) {
  return reinterpret_cast<H>(v);
}
template <typename H>
uintptr_t bits(H h) {
  return reinterpret_cast<uintptr_t>(h);
}

// What a call gave back.
struct Got {
  enum What { kResult, kVoid, kString, kDouble, kInt } what = kVoid;
  comocap_result result = COMOCAP_SUCCESS;
  const char* text = nullptr;
  double number = 0;
  int32_t integer = 0;
};
Got got(comocap_result r) { Got g; g.what = Got::kResult; g.result = r; return g; }
Got got(const char* s) { Got g; g.what = Got::kString; g.text = s; return g; }
Got got(double d) { Got g; g.what = Got::kDouble; g.number = d; return g; }
Got got(int32_t i) { Got g; g.what = Got::kInt; g.integer = i; return g; }
Got got_void() { return Got{}; }

// What an invalid handle must give.
enum class Expect {
  kHandleInvalid,  // COMOCAP_ERROR_HANDLE_INVALID
  kNoOp,           // destroy: nothing happens (checked: every live handle stays live)
  kMessage,        // *_last_error: a non-empty static message saying the handle is invalid
  kNullString,     // comocap_sim_scenario_joint_name: NULL
  kNaN,            // comocap_tracker_time: NaN
  kZero,           // comocap_renderer_should_close: 0
};

// One live handle of every type, one destroyed handle of every type, and what the calls need.
struct Env {
  uintptr_t live[kTypeCount] = {};
  uintptr_t dead[kTypeCount] = {};
  std::string dir;

  static void make_rig(comocap_rig* rig) {
    ASSERT_EQ(comocap_rig_create(rig), COMOCAP_SUCCESS);
    comocap_user_info u = COMOCAP_USER_INFO_INIT;
    u.user_id = 1;
    ASSERT_EQ(comocap_rig_add_user(*rig, &u), COMOCAP_SUCCESS);
    const double corners[4][3] = {{-3, 0.2, -3}, {3, 2.5, -3}, {3, 0.2, 3}, {-3, 2.5, 3}};
    for (uint32_t k = 0; k < 4; ++k) {
      comocap_transceiver_info t = COMOCAP_TRANSCEIVER_INFO_INIT;
      t.transceiver_id = 100 + k;
      t.user_id = 1;
      ASSERT_EQ(comocap_rig_add_transceiver(*rig, &t), COMOCAP_SUCCESS);
      comocap_transceiver_info e = COMOCAP_TRANSCEIVER_INFO_INIT;
      e.transceiver_id = 1000 + k;
      e.user_id = COMOCAP_ENVIRONMENT_USER;
      std::memcpy(e.position, corners[k], sizeof e.position);
      ASSERT_EQ(comocap_rig_add_transceiver(*rig, &e), COMOCAP_SUCCESS);
    }
  }

  // Creates one of each type into out[]; the renderer only where GL is available.
  void make_all(uintptr_t out[kTypeCount], const std::string& tag) {
    comocap_rig rig = nullptr;
    make_rig(&rig);
    out[kRig] = bits(rig);
    comocap_tracker tracker = nullptr;
    ASSERT_EQ(comocap_tracker_create(rig, nullptr, &tracker), COMOCAP_SUCCESS) << comocap_rig_last_error(rig);
    out[kTracker] = bits(tracker);
    comocap_scheduler scheduler = nullptr;
    ASSERT_EQ(comocap_scheduler_create(tracker, &scheduler), COMOCAP_SUCCESS);
    out[kScheduler] = bits(scheduler);
    comocap_source source = nullptr;
    ASSERT_EQ(comocap_source_create("push:", nullptr, &source), COMOCAP_SUCCESS) << comocap_thread_last_error();
    out[kSource] = bits(source);
    comocap_recorder recorder = nullptr;
    const std::string rec = dir + "/" + tag + ".rec";
    ASSERT_EQ(comocap_recorder_create(rec.c_str(), rig, nullptr, &recorder), COMOCAP_SUCCESS)
        << comocap_thread_last_error();
    out[kRecorder] = bits(recorder);
    comocap_avatar avatar = nullptr;
    ASSERT_EQ(comocap_avatar_create(&avatar), COMOCAP_SUCCESS);
    out[kAvatar] = bits(avatar);
    comocap_retarget retarget = nullptr;
    ASSERT_EQ(comocap_retarget_create(tracker, nullptr, &retarget), COMOCAP_SUCCESS);
    out[kRetarget] = bits(retarget);
    const std::string csv = dir + "/" + tag + ".csv";
    std::ofstream(csv) << "time_s,user,transceiver,x,y,z\n"
                          "0.0,alice,head,0,1.7,0\n0.0,alice,hand,0.3,1.0,0\n"
                          "0.5,alice,head,0,1.7,0.1\n0.5,alice,hand,0.3,1.0,0.1\n"
                          "1.0,alice,head,0,1.7,0.2\n1.0,alice,hand,0.3,1.0,0.2\n";
    comocap_sim_scenario scenario = nullptr;
    ASSERT_EQ(comocap_sim_scenario_create_csv(csv.c_str(), nullptr, &scenario), COMOCAP_SUCCESS) << comocap_thread_last_error();
    out[kScenario] = bits(scenario);
#ifdef COMOCAP_TEST_RENDER
    comocap_renderer renderer = nullptr;
    comocap_renderer_config ci = COMOCAP_RENDERER_CONFIG_INIT;
    ci.width = 16, ci.height = 16;
    if (comocap_renderer_create(&ci, &renderer) == COMOCAP_SUCCESS) out[kRenderer] = bits(renderer);
#endif
  }

  static void destroy(Type t, uintptr_t h) {
    switch (t) {
      case kRig: comocap_rig_destroy(as<comocap_rig>(h)); break;
      case kTracker: comocap_tracker_destroy(as<comocap_tracker>(h)); break;
      case kScheduler: comocap_scheduler_destroy(as<comocap_scheduler>(h)); break;
      case kSource: comocap_source_destroy(as<comocap_source>(h)); break;
      case kRecorder: comocap_recorder_destroy(as<comocap_recorder>(h)); break;
      case kAvatar: comocap_avatar_destroy(as<comocap_avatar>(h)); break;
      case kRetarget: comocap_retarget_destroy(as<comocap_retarget>(h)); break;
      case kScenario: comocap_sim_scenario_destroy(as<comocap_sim_scenario>(h)); break;
      case kRenderer:
#ifdef COMOCAP_TEST_RENDER
        comocap_renderer_destroy(as<comocap_renderer>(h));
#endif
        break;
      case kTypeCount: break;
    }
  }

  // Whether a handle of type t is live: a harmless call that gives HANDLE_INVALID only then.
  static bool is_live(Type t, uintptr_t h) {
    uint32_t n = 0;
    switch (t) {
      case kRig: return comocap_rig_get_counts(as<comocap_rig>(h), &n, nullptr, nullptr) != COMOCAP_ERROR_HANDLE_INVALID;
      case kTracker: {
        comocap_step_diagnostics d = COMOCAP_STEP_DIAGNOSTICS_INIT;
        return comocap_tracker_get_diagnostics(as<comocap_tracker>(h), &d) != COMOCAP_ERROR_HANDLE_INVALID;
      }
      case kScheduler:
        return comocap_scheduler_choose(as<comocap_scheduler>(h), nullptr, 0, &n, nullptr, nullptr) != COMOCAP_ERROR_HANDLE_INVALID;
      case kSource: {
        uint16_t port = 0;
        return comocap_source_get_local_port(as<comocap_source>(h), &port) != COMOCAP_ERROR_HANDLE_INVALID;
      }
      case kRecorder: return comocap_recorder_get_counts(as<comocap_recorder>(h), nullptr, nullptr) != COMOCAP_ERROR_HANDLE_INVALID;
      case kAvatar: return comocap_avatar_get_skin_count(as<comocap_avatar>(h), &n) != COMOCAP_ERROR_HANDLE_INVALID;
      case kRetarget: {
        double xyz[COMOCAP_BONE_COUNT * 3];
        return comocap_retarget_get_joint_positions(as<comocap_retarget>(h), 1, COMOCAP_BONE_COUNT, &n, xyz) != COMOCAP_ERROR_HANDLE_INVALID;
      }
      case kScenario: {
        comocap_sim_info info = COMOCAP_SIM_INFO_INIT;
        return comocap_sim_scenario_get_info(as<comocap_sim_scenario>(h), &info) != COMOCAP_ERROR_HANDLE_INVALID;
      }
      case kRenderer:
#ifdef COMOCAP_TEST_RENDER
        return comocap_renderer_read_pixels(as<comocap_renderer>(h), 0, &n, nullptr) != COMOCAP_ERROR_HANDLE_INVALID;
#else
        return false;
#endif
      case kTypeCount: break;
    }
    return false;
  }

  Env() {
    static int serial = 0;  // unique per Env and per process (ctest runs the tests in parallel)
    dir = ::testing::TempDir() + "comocap_handle_test_" + std::to_string(::getpid()) + "_" + std::to_string(serial++);
    std::filesystem::create_directories(dir);
    make_all(dead, "dead");
    // Children before their parents, as the headers ask.
    for (Type t : {kRenderer, kScenario, kRetarget, kAvatar, kRecorder, kSource, kScheduler, kTracker, kRig})
      if (dead[t]) destroy(t, dead[t]);
    make_all(live, "live");
  }
  ~Env() {
    for (Type t : {kRenderer, kScenario, kRetarget, kAvatar, kRecorder, kSource, kScheduler, kTracker, kRig})
      if (live[t]) destroy(t, live[t]);
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  template <typename H>
  H get(Type t) const {
    return as<H>(live[t]);
  }
};

// One handle parameter of one public function.
struct Call {
  const char* function;
  unsigned param;  // index of the handle parameter
  Type type;       // its type
  Expect expect;
  bool null_ok;  // NULL is documented as valid here (detach, stop recording): it must succeed
  std::function<Got(const Env&, uintptr_t)> run;
  // For a second handle parameter: where the first handle's object reports the refusal.
  std::function<const char*(const Env&)> message = nullptr;
};

std::vector<Call> calls() {
  std::vector<Call> c;
  const auto R = [&](const char* f, unsigned p, Type t, std::function<Got(const Env&, uintptr_t)> run) {
    c.push_back({f, p, t, Expect::kHandleInvalid, false, std::move(run)});
  };
  const auto D = [&](const char* f, Type t, std::function<void(uintptr_t)> run) {
    c.push_back({f, 0, t, Expect::kNoOp, true, [run](const Env&, uintptr_t h) { run(h); return got_void(); }});
  };
  const auto M = [&](const char* f, Type t, std::function<const char*(uintptr_t)> run) {
    c.push_back({f, 0, t, Expect::kMessage, false, [run](const Env&, uintptr_t h) { return got(run(h)); }});
  };
  using E = const Env&;
  static const comocap_range_measurement kRange = COMOCAP_RANGE_MEASUREMENT_INIT;

  // ---- comocap.h
  D("comocap_rig_destroy", kRig, [](uintptr_t h) { comocap_rig_destroy(as<comocap_rig>(h)); });
  R("comocap_rig_add_user", 0, kRig, [](E, uintptr_t h) {
    comocap_user_info u = COMOCAP_USER_INFO_INIT;
    u.user_id = 7;
    return got(comocap_rig_add_user(as<comocap_rig>(h), &u));
  });
  R("comocap_rig_add_transceiver", 0, kRig, [](E, uintptr_t h) {
    comocap_transceiver_info t = COMOCAP_TRANSCEIVER_INFO_INIT;
    t.transceiver_id = 5000;
    t.user_id = COMOCAP_ENVIRONMENT_USER;
    return got(comocap_rig_add_transceiver(as<comocap_rig>(h), &t));
  });
  R("comocap_rig_load_json", 0, kRig, [](E, uintptr_t h) { return got(comocap_rig_load_json(as<comocap_rig>(h), "/no/such.json")); });
  R("comocap_rig_get_counts", 0, kRig, [](E, uintptr_t h) {
    uint32_t a = 0, b = 0, e = 0;
    return got(comocap_rig_get_counts(as<comocap_rig>(h), &a, &b, &e));
  });
  M("comocap_rig_last_error", kRig, [](uintptr_t h) { return comocap_rig_last_error(as<comocap_rig>(h)); });
  R("comocap_tracker_create", 0, kRig, [](E, uintptr_t h) {
    comocap_tracker t = as<comocap_tracker>(1);
    const comocap_result r = comocap_tracker_create(as<comocap_rig>(h), nullptr, &t);
    EXPECT_EQ(t, nullptr);
    comocap_tracker_destroy(t);
    return got(r);
  });
  D("comocap_tracker_destroy", kTracker, [](uintptr_t h) { comocap_tracker_destroy(as<comocap_tracker>(h)); });
  M("comocap_tracker_last_error", kTracker, [](uintptr_t h) { return comocap_tracker_last_error(as<comocap_tracker>(h)); });
  R("comocap_tracker_push_ranges", 0, kTracker, [](E, uintptr_t h) { return got(comocap_tracker_push_ranges(as<comocap_tracker>(h), &kRange, 1)); });
  R("comocap_tracker_push_fix", 0, kTracker, [](E, uintptr_t h) {
    comocap_position_fix f = COMOCAP_POSITION_FIX_INIT;
    return got(comocap_tracker_push_fix(as<comocap_tracker>(h), &f));
  });
  R("comocap_tracker_set_initial_state", 0, kTracker, [](E, uintptr_t h) {
    const double p[3] = {0, 1, 0};
    return got(comocap_tracker_set_initial_state(as<comocap_tracker>(h), 100, p, nullptr, 0, 0));
  });
  R("comocap_tracker_advance", 0, kTracker, [](E, uintptr_t h) { return got(comocap_tracker_advance(as<comocap_tracker>(h), 1.0)); });
  c.push_back({"comocap_tracker_time", 0, kTracker, Expect::kNaN, false,
               [](E, uintptr_t h) { return got(comocap_tracker_time(as<comocap_tracker>(h))); }});
  R("comocap_tracker_get_state", 0, kTracker, [](E, uintptr_t h) {
    comocap_transceiver_state s = COMOCAP_TRANSCEIVER_STATE_INIT;
    return got(comocap_tracker_get_state(as<comocap_tracker>(h), 100, &s));
  });
  R("comocap_tracker_get_states", 0, kTracker, [](E, uintptr_t h) {
    comocap_transceiver_state s[8];
    for (auto& x : s) x = COMOCAP_TRANSCEIVER_STATE_INIT;
    uint32_t n = 0;
    return got(comocap_tracker_get_states(as<comocap_tracker>(h), 8, &n, s));
  });
  R("comocap_tracker_get_relative", 0, kTracker, [](E, uintptr_t h) {
    comocap_relative_position r = COMOCAP_RELATIVE_POSITION_INIT;
    return got(comocap_tracker_get_relative(as<comocap_tracker>(h), 100, 101, &r));
  });
  R("comocap_tracker_locate", 0, kTracker, [](E, uintptr_t h) {
    comocap_transceiver_state s = COMOCAP_TRANSCEIVER_STATE_INIT;
    return got(comocap_tracker_locate(as<comocap_tracker>(h), 100, 1.0, &s));
  });
  R("comocap_tracker_locate_relative", 0, kTracker, [](E, uintptr_t h) {
    comocap_relative_position r = COMOCAP_RELATIVE_POSITION_INIT;
    return got(comocap_tracker_locate_relative(as<comocap_tracker>(h), 100, 101, 1.0, &r));
  });
  R("comocap_tracker_get_diagnostics", 0, kTracker, [](E, uintptr_t h) {
    comocap_step_diagnostics d = COMOCAP_STEP_DIAGNOSTICS_INIT;
    return got(comocap_tracker_get_diagnostics(as<comocap_tracker>(h), &d));
  });
  R("comocap_tracker_get_user_status", 0, kTracker, [](E, uintptr_t h) {
    comocap_user_status s = COMOCAP_USER_STATUS_INIT;
    return got(comocap_tracker_get_user_status(as<comocap_tracker>(h), 1, &s));
  });

  // ---- comocap_avatar.h
  D("comocap_avatar_destroy", kAvatar, [](uintptr_t h) { comocap_avatar_destroy(as<comocap_avatar>(h)); });
  M("comocap_avatar_last_error", kAvatar, [](uintptr_t h) { return comocap_avatar_last_error(as<comocap_avatar>(h)); });
  R("comocap_avatar_load", 0, kAvatar, [](E, uintptr_t h) {
    comocap_avatar_load_info info = COMOCAP_AVATAR_LOAD_INFO_INIT;
    info.path = "/no/such.glb";
    return got(comocap_avatar_load(as<comocap_avatar>(h), &info));
  });
  R("comocap_avatar_get_nodes", 0, kAvatar, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_avatar_get_nodes(as<comocap_avatar>(h), 0, &n, nullptr));
  });
  R("comocap_avatar_get_bone_node", 0, kAvatar, [](E, uintptr_t h) {
    int32_t node = 0;
    return got(comocap_avatar_get_bone_node(as<comocap_avatar>(h), COMOCAP_BONE_HIPS, &node));
  });
  R("comocap_avatar_get_skin_count", 0, kAvatar, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_avatar_get_skin_count(as<comocap_avatar>(h), &n));
  });
  R("comocap_avatar_get_skin_joints", 0, kAvatar, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_avatar_get_skin_joints(as<comocap_avatar>(h), 0, 0, &n, nullptr));
  });
  R("comocap_avatar_get_local_transforms", 0, kAvatar, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_avatar_get_local_transforms(as<comocap_avatar>(h), 0, &n, nullptr, nullptr));
  });
  R("comocap_avatar_get_world_matrices", 0, kAvatar, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_avatar_get_world_matrices(as<comocap_avatar>(h), 0, &n, nullptr));
  });
  R("comocap_avatar_get_skinning_matrices", 0, kAvatar, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_avatar_get_skinning_matrices(as<comocap_avatar>(h), 0, 0, &n, nullptr));
  });
  R("comocap_retarget_create", 0, kTracker, [](E, uintptr_t h) {
    comocap_retarget r = as<comocap_retarget>(1);
    const comocap_result res = comocap_retarget_create(as<comocap_tracker>(h), nullptr, &r);
    EXPECT_EQ(r, nullptr);
    comocap_retarget_destroy(r);
    return got(res);
  });
  D("comocap_retarget_destroy", kRetarget, [](uintptr_t h) { comocap_retarget_destroy(as<comocap_retarget>(h)); });
  M("comocap_retarget_last_error", kRetarget, [](uintptr_t h) { return comocap_retarget_last_error(as<comocap_retarget>(h)); });
  R("comocap_retarget_set_site", 0, kRetarget, [](E, uintptr_t h) {
    comocap_retarget_site s = COMOCAP_RETARGET_SITE_INIT;
    return got(comocap_retarget_set_site(as<comocap_retarget>(h), 100, &s));
  });
  R("comocap_retarget_bind", 0, kRetarget, [](E e, uintptr_t h) {
    return got(comocap_retarget_bind(as<comocap_retarget>(h), e.get<comocap_avatar>(kAvatar), 1));
  });
  c.push_back({"comocap_retarget_bind", 1, kAvatar, Expect::kHandleInvalid, false,
               [](E e, uintptr_t h) { return got(comocap_retarget_bind(e.get<comocap_retarget>(kRetarget), as<comocap_avatar>(h), 1)); },
               [](E e) { return comocap_retarget_last_error(e.get<comocap_retarget>(kRetarget)); }});
  R("comocap_retarget_update", 0, kRetarget, [](E, uintptr_t h) { return got(comocap_retarget_update(as<comocap_retarget>(h))); });
  R("comocap_retarget_get_joint_positions", 0, kRetarget, [](E, uintptr_t h) {
    double xyz[COMOCAP_BONE_COUNT * 3];
    uint32_t n = 0;
    return got(comocap_retarget_get_joint_positions(as<comocap_retarget>(h), 1, COMOCAP_BONE_COUNT, &n, xyz));
  });

  // ---- comocap_io.h
  D("comocap_source_destroy", kSource, [](uintptr_t h) { comocap_source_destroy(as<comocap_source>(h)); });
  M("comocap_source_last_error", kSource, [](uintptr_t h) { return comocap_source_last_error(as<comocap_source>(h)); });
  R("comocap_source_get_local_port", 0, kSource, [](E, uintptr_t h) {
    uint16_t port = 0;
    return got(comocap_source_get_local_port(as<comocap_source>(h), &port));
  });
  R("comocap_source_attach", 0, kSource, [](E e, uintptr_t h) {
    return got(comocap_source_attach(as<comocap_source>(h), e.get<comocap_tracker>(kTracker)));
  });
  c.push_back({"comocap_source_attach", 1, kTracker, Expect::kHandleInvalid, true,
               [](E e, uintptr_t h) { return got(comocap_source_attach(e.get<comocap_source>(kSource), as<comocap_tracker>(h))); },
               [](E e) { return comocap_source_last_error(e.get<comocap_source>(kSource)); }});
  R("comocap_source_drain", 0, kSource, [](E, uintptr_t h) {
    uint32_t n = 7;
    const comocap_result r = comocap_source_drain(as<comocap_source>(h), 0, &n);
    EXPECT_EQ(n, 0u);
    return got(r);
  });
  R("comocap_source_finish", 0, kSource, [](E, uintptr_t h) {
    uint32_t n = 7;
    return got(comocap_source_finish(as<comocap_source>(h), &n));
  });
  R("comocap_source_wait", 0, kSource, [](E, uintptr_t h) {
    comocap_bool32 ready = COMOCAP_TRUE;
    return got(comocap_source_wait(as<comocap_source>(h), 0.0, &ready));
  });
  R("comocap_source_push_datagram", 0, kSource, [](E, uintptr_t h) {
    const unsigned char d[8] = {0};
    return got(comocap_source_push_datagram(as<comocap_source>(h), d, sizeof d));
  });
  R("comocap_source_push_ranges", 0, kSource, [](E, uintptr_t h) {
    return got(comocap_source_push_ranges(as<comocap_source>(h), 1, 1, &kRange, 1));
  });
  R("comocap_source_get_sender_stats", 0, kSource, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_source_get_sender_stats(as<comocap_source>(h), 0, &n, nullptr));
  });
  R("comocap_source_get_totals", 0, kSource, [](E, uintptr_t h) {
    comocap_source_totals t = COMOCAP_SOURCE_TOTALS_INIT;
    return got(comocap_source_get_totals(as<comocap_source>(h), &t));
  });
  R("comocap_source_get_rig", 0, kSource, [](E e, uintptr_t h) {
    return got(comocap_source_get_rig(as<comocap_source>(h), e.get<comocap_rig>(kRig)));
  });
  c.push_back({"comocap_source_get_rig", 1, kRig, Expect::kHandleInvalid, false,
               [](E e, uintptr_t h) { return got(comocap_source_get_rig(e.get<comocap_source>(kSource), as<comocap_rig>(h))); },
               [](E e) { return comocap_source_last_error(e.get<comocap_source>(kSource)); }});
  c.push_back({"comocap_recorder_create", 1, kRig, Expect::kHandleInvalid, false,
               [](E e, uintptr_t h) {
                 comocap_recorder r = as<comocap_recorder>(1);
                 const std::string path = e.dir + "/refused.rec";
                 const comocap_result res = comocap_recorder_create(path.c_str(), as<comocap_rig>(h), nullptr, &r);
                 EXPECT_EQ(r, nullptr);
                 comocap_recorder_destroy(r);
                 return got(res);
               },
               [](E) { return comocap_thread_last_error(); }});
  D("comocap_recorder_destroy", kRecorder, [](uintptr_t h) { comocap_recorder_destroy(as<comocap_recorder>(h)); });
  M("comocap_recorder_last_error", kRecorder, [](uintptr_t h) { return comocap_recorder_last_error(as<comocap_recorder>(h)); });
  R("comocap_recorder_write_ranges", 0, kRecorder, [](E, uintptr_t h) {
    return got(comocap_recorder_write_ranges(as<comocap_recorder>(h), &kRange, 1));
  });
  R("comocap_recorder_flush", 0, kRecorder, [](E, uintptr_t h) { return got(comocap_recorder_flush(as<comocap_recorder>(h))); });
  R("comocap_recorder_get_counts", 0, kRecorder, [](E, uintptr_t h) {
    uint64_t chunks = 0, records = 0;
    return got(comocap_recorder_get_counts(as<comocap_recorder>(h), &chunks, &records));
  });
  R("comocap_source_set_recorder", 0, kSource, [](E e, uintptr_t h) {
    return got(comocap_source_set_recorder(as<comocap_source>(h), e.get<comocap_recorder>(kRecorder)));
  });
  c.push_back({"comocap_source_set_recorder", 1, kRecorder, Expect::kHandleInvalid, true,
               [](E e, uintptr_t h) { return got(comocap_source_set_recorder(e.get<comocap_source>(kSource), as<comocap_recorder>(h))); },
               [](E e) { return comocap_source_last_error(e.get<comocap_source>(kSource)); }});

  // ---- comocap_schedule.h
  R("comocap_scheduler_create", 0, kTracker, [](E, uintptr_t h) {
    comocap_scheduler s = as<comocap_scheduler>(1);
    const comocap_result r = comocap_scheduler_create(as<comocap_tracker>(h), &s);
    EXPECT_EQ(s, nullptr);
    comocap_scheduler_destroy(s);
    return got(r);
  });
  D("comocap_scheduler_destroy", kScheduler, [](uintptr_t h) { comocap_scheduler_destroy(as<comocap_scheduler>(h)); });
  M("comocap_scheduler_last_error", kScheduler, [](uintptr_t h) { return comocap_scheduler_last_error(as<comocap_scheduler>(h)); });
  R("comocap_scheduler_choose", 0, kScheduler, [](E, uintptr_t h) {
    uint32_t n = 0, ids[4];
    double gains[4];
    return got(comocap_scheduler_choose(as<comocap_scheduler>(h), nullptr, 4, &n, ids, gains));
  });

  // ---- comocap_sim.h
  D("comocap_sim_scenario_destroy", kScenario, [](uintptr_t h) { comocap_sim_scenario_destroy(as<comocap_sim_scenario>(h)); });
  M("comocap_sim_scenario_last_error", kScenario,
    [](uintptr_t h) { return comocap_sim_scenario_last_error(as<comocap_sim_scenario>(h)); });
  R("comocap_sim_scenario_get_info", 0, kScenario, [](E, uintptr_t h) {
    comocap_sim_info i = COMOCAP_SIM_INFO_INIT;
    return got(comocap_sim_scenario_get_info(as<comocap_sim_scenario>(h), &i));
  });
  R("comocap_sim_scenario_create_rig", 0, kScenario, [](E, uintptr_t h) {
    comocap_rig rig = nullptr;
    const comocap_result r = comocap_sim_scenario_create_rig(as<comocap_sim_scenario>(h), &rig);
    EXPECT_EQ(rig, nullptr);
    comocap_rig_destroy(rig);
    return got(r);
  });
  R("comocap_sim_scenario_step", 0, kScenario, [](E, uintptr_t h) {
    double t = 0;
    return got(comocap_sim_scenario_step(as<comocap_sim_scenario>(h), &t));
  });
  R("comocap_sim_scenario_reset", 0, kScenario, [](E, uintptr_t h) { return got(comocap_sim_scenario_reset(as<comocap_sim_scenario>(h))); });
  R("comocap_sim_scenario_get_ranges", 0, kScenario, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_sim_scenario_get_ranges(as<comocap_sim_scenario>(h), 0, &n, nullptr));
  });
  R("comocap_sim_scenario_get_fixes", 0, kScenario, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_sim_scenario_get_fixes(as<comocap_sim_scenario>(h), 0, &n, nullptr));
  });
  R("comocap_sim_scenario_get_truth", 0, kScenario, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_sim_scenario_get_truth(as<comocap_sim_scenario>(h), 0, &n, nullptr));
  });
  R("comocap_sim_scenario_get_joints", 0, kScenario, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_sim_scenario_get_joints(as<comocap_sim_scenario>(h), 1, 0, &n, nullptr));
  });
  c.push_back({"comocap_sim_scenario_joint_name", 0, kScenario, Expect::kNullString, false,
               [](E, uintptr_t h) { return got(comocap_sim_scenario_joint_name(as<comocap_sim_scenario>(h), 1, 0)); }});

#ifdef COMOCAP_TEST_RENDER
  // ---- comocap_render.h
  D("comocap_renderer_destroy", kRenderer, [](uintptr_t h) { comocap_renderer_destroy(as<comocap_renderer>(h)); });
  M("comocap_renderer_last_error", kRenderer, [](uintptr_t h) { return comocap_renderer_last_error(as<comocap_renderer>(h)); });
  R("comocap_renderer_add_avatar", 0, kRenderer, [](E e, uintptr_t h) {
    comocap_render_avatar_info ai = COMOCAP_RENDER_AVATAR_INFO_INIT;
    ai.avatar = e.get<comocap_avatar>(kAvatar);
    uint32_t index = 0;
    return got(comocap_renderer_add_avatar(as<comocap_renderer>(h), &ai, &index));
  });
  R("comocap_renderer_draw", 0, kRenderer, [](E, uintptr_t h) {
    comocap_render_frame_info f = COMOCAP_RENDER_FRAME_INFO_INIT;
    return got(comocap_renderer_draw(as<comocap_renderer>(h), &f));
  });
  R("comocap_renderer_read_pixels", 0, kRenderer, [](E, uintptr_t h) {
    uint32_t n = 0;
    return got(comocap_renderer_read_pixels(as<comocap_renderer>(h), 0, &n, nullptr));
  });
  R("comocap_renderer_get_shader_dir", 0, kRenderer, [](E, uintptr_t h) {
    const char* dir = nullptr;
    return got(comocap_renderer_get_shader_dir(as<comocap_renderer>(h), &dir));
  });
  R("comocap_renderer_present", 0, kRenderer, [](E, uintptr_t h) { return got(comocap_renderer_present(as<comocap_renderer>(h))); });
  c.push_back({"comocap_renderer_should_close", 0, kRenderer, Expect::kZero, false,
               [](E, uintptr_t h) { return got(comocap_renderer_should_close(as<comocap_renderer>(h))); }});
  R("comocap_renderer_poll_keys", 0, kRenderer, [](E, uintptr_t h) {
    uint32_t n = 0;
    int32_t keys[4];
    return got(comocap_renderer_poll_keys(as<comocap_renderer>(h), 4, &n, keys));
  });
#endif
  return c;
}

// The ways a handle can be bad, each with the values it stands for.
struct Bad {
  std::string what;
  uintptr_t value;
};

std::vector<Bad> bad_values(const Env& env, Type type, unsigned char* stack_object, const void* heap_object) {
  std::vector<Bad> out;
  if (env.dead[type]) out.push_back({"a destroyed handle", env.dead[type]});
  out.push_back({"a pointer to a stack object", reinterpret_cast<uintptr_t>(stack_object)});
  out.push_back({"a pointer into a heap block", reinterpret_cast<uintptr_t>(heap_object)});
  out.push_back({"the bits 0x1", uintptr_t(1)});
  out.push_back({"the bits 0xdeadbeef", uintptr_t(0xdeadbeefu)});
  out.push_back({"all bits set", ~uintptr_t(0)});
  std::mt19937_64 rng(20240607u + type);
  for (int i = 0; i < 16; ++i) out.push_back({"random bits", static_cast<uintptr_t>(rng())});
  for (unsigned t = 0; t < kTypeCount; ++t) {
    if (t == type) continue;
    if (env.live[t]) out.push_back({std::string("a live ") + kTypeNames[t], env.live[t]});
    if (env.dead[t]) out.push_back({std::string("a destroyed ") + kTypeNames[t], env.dead[t]});
  }
  return out;
}

void check(const Call& call, const Env& env, const Bad& bad, bool is_null) {
  SCOPED_TRACE(std::string(call.function) + " parameter " + std::to_string(call.param) + " (" +
               kTypeNames[call.type] + ") given " + bad.what);
  const Got g = call.run(env, bad.value);
  switch (call.expect) {
    case Expect::kHandleInvalid:
      ASSERT_EQ(g.what, Got::kResult);
      if (is_null && call.null_ok) {
        EXPECT_EQ(g.result, COMOCAP_SUCCESS) << comocap_result_to_string(g.result);
        return;
      }
      EXPECT_EQ(g.result, COMOCAP_ERROR_HANDLE_INVALID) << comocap_result_to_string(g.result);
      if (call.message) {
        const char* m = call.message(env);
        ASSERT_NE(m, nullptr);
        EXPECT_NE(std::string(m).find(std::string("invalid ") + kTypeNames[call.type] + " handle"), std::string::npos) << m;
      }
      break;
    case Expect::kNoOp:
      EXPECT_EQ(g.what, Got::kVoid);
      break;
    case Expect::kMessage:
      ASSERT_EQ(g.what, Got::kString);
      ASSERT_NE(g.text, nullptr);
      EXPECT_NE(std::string(g.text).find(std::string("invalid ") + kTypeNames[call.type] + " handle"), std::string::npos) << g.text;
      break;
    case Expect::kNullString:
      ASSERT_EQ(g.what, Got::kString);
      EXPECT_EQ(g.text, nullptr);
      break;
    case Expect::kNaN:
      ASSERT_EQ(g.what, Got::kDouble);
      EXPECT_TRUE(std::isnan(g.number)) << g.number;
      break;
    case Expect::kZero:
      ASSERT_EQ(g.what, Got::kInt);
      EXPECT_EQ(g.integer, 0);
      break;
  }
  // Nothing live was destroyed or damaged by the call (destroy of another type's handle above all).
  for (unsigned t = 0; t < kTypeCount; ++t) {
    if (env.live[t]) {
      EXPECT_TRUE(Env::is_live(static_cast<Type>(t), env.live[t])) << kTypeNames[t] << " no longer live";
    }
  }
}

TEST(Handles, EveryHandleFunctionRefusesDestroyedForgedWrongTypeAndNullHandles) {
  Env env;
  for (unsigned t = 0; t < kTypeCount; ++t) {
#ifndef COMOCAP_TEST_RENDER
    if (t == kRenderer) continue;
#endif
    if (t == kRenderer && !env.live[t]) {  // no GL here: only the forged values are tried
      std::printf("no off-screen GL context: comocap_renderer calls get forged values only\n");
      continue;
    }
    ASSERT_NE(env.live[t], 0u) << kTypeNames[t];
    ASSERT_NE(env.dead[t], 0u) << kTypeNames[t];
    ASSERT_NE(env.live[t], env.dead[t]) << kTypeNames[t];
    EXPECT_TRUE(Env::is_live(static_cast<Type>(t), env.live[t])) << kTypeNames[t];
    EXPECT_FALSE(Env::is_live(static_cast<Type>(t), env.dead[t])) << kTypeNames[t];
  }
  // A stack object and a heap block whose bytes look like anything a handle might hold.
  unsigned char stack_object[4096];
  std::memset(stack_object, 0xC5, sizeof stack_object);
  std::vector<unsigned char> heap_object(4096, 0xC5);
  size_t tried = 0;
  for (const Call& call : calls()) {
    for (const Bad& bad : bad_values(env, call.type, stack_object, heap_object.data())) {
      check(call, env, bad, false);
      ++tried;
    }
    check(call, env, Bad{"NULL", 0}, true);
  }
  EXPECT_GT(tried, 80u * 20u);
  // The bytes behind the forged pointers were not written either.
  for (unsigned char b : stack_object) ASSERT_EQ(b, 0xC5);
  for (unsigned char b : heap_object) ASSERT_EQ(b, 0xC5);
}

// The headers' functions that take a handle: name -> number of handle parameters.
std::map<std::string, unsigned> header_handle_functions() {
  const std::filesystem::path dir = std::filesystem::path(COMOCAP_SOURCE_DIR) / "sdk" / "include" / "comocap";
  std::string text;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".h") continue;
#ifndef COMOCAP_TEST_RENDER
    if (entry.path().filename() == "comocap_render.h") continue;  // its library is not built here
#endif
    std::ifstream in(entry.path());
    std::stringstream ss;
    ss << in.rdbuf();
    text += ss.str() + "\n";
  }
  text = std::regex_replace(text, std::regex(R"(/\*[\s\S]*?\*/)"), " ");
  text = std::regex_replace(text, std::regex(R"(//[^\n]*)"), " ");
  text = std::regex_replace(text, std::regex(R"(\s+)"), " ");
  std::set<std::string> handle_types;
  const std::regex typedef_re(R"(typedef struct (\w+)_T ?\* ?(\w+) ?;)");
  for (std::sregex_iterator it(text.begin(), text.end(), typedef_re), end; it != end; ++it) {
    EXPECT_EQ((*it)[1].str(), (*it)[2].str()) << "handle typedefs are named <type>_T";
    handle_types.insert((*it)[2].str());
  }
  std::map<std::string, unsigned> out;
  const std::regex function_re(R"(COMOCAP_API [^;()]*?\b(comocap_\w+) ?\(([^)]*)\) ?;)");
  for (std::sregex_iterator it(text.begin(), text.end(), function_re), end; it != end; ++it) {
    const std::string name = (*it)[1].str();
    std::stringstream params((*it)[2].str());
    std::string p;
    unsigned handles = 0;
    while (std::getline(params, p, ',')) {
      std::smatch m;
      // "comocap_tracker tracker" is a handle parameter, "comocap_tracker* out" an out pointer.
      if (std::regex_match(p, m, std::regex(R"( ?(?:const )?(\w+) \w+(\[[^\]]*\])? ?)")) && handle_types.count(m[1].str()))
        ++handles;
    }
    if (handles > 0) out[name] = handles;
  }
  return out;
}

TEST(Handles, HeadersHaveNoUncoveredHandleFunction) {
  const std::map<std::string, unsigned> declared = header_handle_functions();
  // Sanity of the parser: it sees the handle functions of every header.
  ASSERT_EQ(declared.count("comocap_tracker_advance"), 1u);
  ASSERT_EQ(declared.count("comocap_source_attach"), 1u);
  EXPECT_EQ(declared.at("comocap_source_attach"), 2u);
  ASSERT_EQ(declared.count("comocap_scheduler_choose"), 1u);
  ASSERT_EQ(declared.count("comocap_sim_scenario_joint_name"), 1u);
  ASSERT_EQ(declared.count("comocap_retarget_bind"), 1u);
  EXPECT_EQ(declared.count("comocap_rig_create"), 0u) << "an out pointer is not a handle parameter";
  EXPECT_GE(declared.size(), 70u);
  std::map<std::string, std::set<unsigned>> covered;
  for (const Call& c : calls()) {
    EXPECT_TRUE(covered[c.function].insert(c.param).second) << c.function << " parameter " << c.param << " twice";
  }
  for (const auto& [name, count] : declared) {
    const auto it = covered.find(name);
    ASSERT_NE(it, covered.end()) << name << " takes a handle but tests/api/handle_test.cpp does not call it";
    EXPECT_EQ(it->second.size(), count) << name << ": " << count << " handle parameters, " << it->second.size() << " covered";
  }
  for (const auto& [name, params] : covered)
    EXPECT_EQ(declared.count(name), 1u) << name << " is covered but no header declares it with a handle";
}

// A destroyed handle stays refused after its slot is reused, and new handles never repeat it.
TEST(Handles, StaleHandleStaysInvalidAfterReuse) {
  comocap_rig first = nullptr;
  ASSERT_EQ(comocap_rig_create(&first), COMOCAP_SUCCESS);
  comocap_rig_destroy(first);
  std::set<uintptr_t> seen{bits(first)};
  // Enough create/destroy cycles that freed slots are handed out again (after 1024 others).
  for (int i = 0; i < 3000; ++i) {
    comocap_rig r = nullptr;
    ASSERT_EQ(comocap_rig_create(&r), COMOCAP_SUCCESS);
    EXPECT_TRUE(seen.insert(bits(r)).second) << "a handle value was handed out twice";
    comocap_rig_destroy(r);
  }
  std::vector<comocap_rig> rigs(2000, nullptr);
  for (auto& r : rigs) {
    ASSERT_EQ(comocap_rig_create(&r), COMOCAP_SUCCESS);
    EXPECT_TRUE(seen.insert(bits(r)).second) << "a handle value was handed out twice";
  }
  uint32_t users = 0;
  EXPECT_EQ(comocap_rig_get_counts(first, &users, nullptr, nullptr), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_STREQ(comocap_rig_last_error(first), "invalid comocap_rig handle (destroyed)");
  comocap_rig_destroy(first);  // again: harmless
  for (auto r : rigs) EXPECT_EQ(comocap_rig_get_counts(r, &users, nullptr, nullptr), COMOCAP_SUCCESS);
  for (auto r : rigs) comocap_rig_destroy(r);
  for (auto r : rigs) EXPECT_EQ(comocap_rig_get_counts(r, &users, nullptr, nullptr), COMOCAP_ERROR_HANDLE_INVALID);
}

TEST(Handles, MessagesSayWhy) {
  comocap_tracker tracker = nullptr;
  EXPECT_STREQ(comocap_tracker_last_error(nullptr), "invalid comocap_tracker handle (NULL)");
  unsigned char stack_object[64] = {0};
  EXPECT_STREQ(comocap_tracker_last_error(as<comocap_tracker>(reinterpret_cast<uintptr_t>(stack_object))),
               "invalid comocap_tracker handle (not a handle: a forged, corrupted or foreign value)");
  comocap_rig rig = nullptr;
  Env::make_rig(&rig);
  EXPECT_STREQ(comocap_tracker_last_error(as<comocap_tracker>(bits(rig))),
               "invalid comocap_tracker handle (a handle of another type)");
  ASSERT_EQ(comocap_tracker_create(rig, nullptr, &tracker), COMOCAP_SUCCESS);
  EXPECT_STREQ(comocap_tracker_last_error(tracker), "");
  comocap_tracker_destroy(tracker);
  EXPECT_STREQ(comocap_tracker_last_error(tracker), "invalid comocap_tracker handle (destroyed)");
  comocap_rig_destroy(rig);
}

// A retarget, scheduler and source whose tracker was destroyed refuse it instead of reading it.
TEST(Handles, DependentsOfADestroyedTrackerRefuseIt) {
  comocap_rig rig = nullptr;
  Env::make_rig(&rig);
  comocap_tracker tracker = nullptr;
  ASSERT_EQ(comocap_tracker_create(rig, nullptr, &tracker), COMOCAP_SUCCESS);
  comocap_retarget retarget = nullptr;
  ASSERT_EQ(comocap_retarget_create(tracker, nullptr, &retarget), COMOCAP_SUCCESS);
  comocap_scheduler scheduler = nullptr;
  ASSERT_EQ(comocap_scheduler_create(tracker, &scheduler), COMOCAP_SUCCESS);
  comocap_source source = nullptr;
  ASSERT_EQ(comocap_source_create("push:", nullptr, &source), COMOCAP_SUCCESS);
  ASSERT_EQ(comocap_source_attach(source, tracker), COMOCAP_SUCCESS);
  comocap_avatar avatar = nullptr;
  ASSERT_EQ(comocap_avatar_create(&avatar), COMOCAP_SUCCESS);
  comocap_tracker_destroy(tracker);
  // A new tracker (perhaps at the freed tracker's address) must not be taken for the old one.
  comocap_tracker other = nullptr;
  ASSERT_EQ(comocap_tracker_create(rig, nullptr, &other), COMOCAP_SUCCESS);
  EXPECT_EQ(comocap_retarget_update(retarget), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_NE(std::string(comocap_retarget_last_error(retarget)).find("tracker was destroyed"), std::string::npos);
  comocap_retarget_site site = COMOCAP_RETARGET_SITE_INIT;
  EXPECT_EQ(comocap_retarget_set_site(retarget, 100, &site), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(comocap_retarget_bind(retarget, avatar, 1), COMOCAP_ERROR_HANDLE_INVALID);
  uint32_t n = 0, ids[2];
  EXPECT_EQ(comocap_scheduler_choose(scheduler, nullptr, 2, &n, ids, nullptr), COMOCAP_ERROR_HANDLE_INVALID);
  EXPECT_EQ(comocap_source_drain(source, 0, nullptr), COMOCAP_ERROR_CALL_ORDER);  // documented: no live tracker
  comocap_avatar_destroy(avatar);
  comocap_source_destroy(source);
  comocap_scheduler_destroy(scheduler);
  comocap_retarget_destroy(retarget);
  comocap_tracker_destroy(other);
  comocap_rig_destroy(rig);
}

// The table holds kMaxLiveHandles (65,536) live handles; a create past it fails cleanly and a
// destroy makes room again.
TEST(Handles, TableFullGivesOutOfMemory) {
  std::vector<comocap_rig> rigs;
  rigs.reserve(70000);
  comocap_result r = COMOCAP_SUCCESS;
  for (int i = 0; i < 70000; ++i) {
    comocap_rig rig = as<comocap_rig>(1);
    r = comocap_rig_create(&rig);
    if (r != COMOCAP_SUCCESS) {
      EXPECT_EQ(rig, nullptr);
      break;
    }
    rigs.push_back(rig);
  }
  EXPECT_EQ(r, COMOCAP_ERROR_OUT_OF_MEMORY);
  EXPECT_GE(rigs.size(), 65536u - 64u);  // less whatever else the process holds
  EXPECT_LE(rigs.size(), 65536u);
  uint32_t users = 1;
  EXPECT_EQ(comocap_rig_get_counts(rigs[0], &users, nullptr, nullptr), COMOCAP_SUCCESS);  // the rigs still work
  EXPECT_EQ(users, 0u);
  comocap_rig_destroy(rigs.back());
  rigs.pop_back();
  comocap_rig again = nullptr;
  EXPECT_EQ(comocap_rig_create(&again), COMOCAP_SUCCESS);
  rigs.push_back(again);
  for (auto rig : rigs) comocap_rig_destroy(rig);
  comocap_rig fresh = nullptr;
  EXPECT_EQ(comocap_rig_create(&fresh), COMOCAP_SUCCESS);
  comocap_rig_destroy(fresh);
}

// Validation costs no allocation, on the per-frame path and on refused handles alike.
TEST(Handles, ValidationDoesNotAllocate) {
  Env env;
  const auto tracker = env.get<comocap_tracker>(kTracker);
  const auto dead = as<comocap_tracker>(env.dead[kTracker]);
  comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
  m.from_id = 100, m.to_id = 1000, m.range = 3.0, m.sigma = 0.01;
  const double p[3] = {0, 1, 0};
  for (uint32_t k = 0; k < 4; ++k) ASSERT_EQ(comocap_tracker_set_initial_state(tracker, 100 + k, p, nullptr, 0, 0), COMOCAP_SUCCESS);
  comocap_transceiver_state s = COMOCAP_TRANSCEIVER_STATE_INIT;
  for (int f = 1; f <= 5; ++f) {  // warm-up
    m.time = f * 0.01;
    ASSERT_EQ(comocap_tracker_push_ranges(tracker, &m, 1), COMOCAP_SUCCESS) << comocap_tracker_last_error(tracker);
    ASSERT_EQ(comocap_tracker_advance(tracker, m.time), COMOCAP_SUCCESS) << comocap_tracker_last_error(tracker);
  }
  const long before = g_allocations.load();
  for (int f = 6; f <= 105; ++f) {
    m.time = f * 0.01;
    ASSERT_EQ(comocap_tracker_push_ranges(tracker, &m, 1), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_tracker_advance(tracker, m.time), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_tracker_get_state(tracker, 100, &s), COMOCAP_SUCCESS);
    ASSERT_EQ(comocap_tracker_push_ranges(dead, &m, 1), COMOCAP_ERROR_HANDLE_INVALID);
    ASSERT_EQ(comocap_tracker_advance(dead, m.time), COMOCAP_ERROR_HANDLE_INVALID);
    ASSERT_EQ(comocap_tracker_get_state(as<comocap_tracker>(env.live[kRig]), 100, &s), COMOCAP_ERROR_HANDLE_INVALID);
    ASSERT_NE(comocap_tracker_last_error(dead), nullptr);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

// Lookups run lock-free beside creates and destroys on other threads.
TEST(Handles, LookupsBesideCreatesAndDestroysOnOtherThreads) {
  comocap_rig live = nullptr, dead = nullptr;
  Env::make_rig(&live);
  ASSERT_EQ(comocap_rig_create(&dead), COMOCAP_SUCCESS);
  comocap_rig_destroy(dead);
  std::atomic<bool> stop{false};
  std::atomic<int> failures{0};
  std::vector<std::thread> churn;
  for (int k = 0; k < 2; ++k)
    churn.emplace_back([&] {
      while (!stop.load()) {
        comocap_rig r = nullptr;
        if (comocap_rig_create(&r) != COMOCAP_SUCCESS) failures.fetch_add(1);
        uint32_t n = 1;
        if (comocap_rig_get_counts(r, &n, nullptr, nullptr) != COMOCAP_SUCCESS || n != 0) failures.fetch_add(1);
        comocap_rig_destroy(r);
      }
    });
  for (int i = 0; i < 20000; ++i) {
    uint32_t users = 0;
    ASSERT_EQ(comocap_rig_get_counts(live, &users, nullptr, nullptr), COMOCAP_SUCCESS);
    ASSERT_EQ(users, 1u);
    ASSERT_EQ(comocap_rig_get_counts(dead, &users, nullptr, nullptr), COMOCAP_ERROR_HANDLE_INVALID);
  }
  stop = true;
  for (auto& t : churn) t.join();
  EXPECT_EQ(failures.load(), 0);
  comocap_rig_destroy(live);
}

}  // namespace
