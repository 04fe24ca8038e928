// The C entry points of comocap.h: versions, results, rigs and trackers.
#include <cmath>
#include <limits>
#include <string>

#include "api/api_internal.hpp"

using comocap::Status;
using comocap::api::guard;
using comocap::api::invalid_message;
using comocap::api::publish;
using comocap::api::resolve;
using comocap::api::retire;
using comocap::api::thread_call;
using comocap::api::RigObject;
using comocap::api::TrackerObject;
namespace filter = comocap::filter;

namespace {


#include "api/names.inc"

comocap_result bad_type(comocap::api::HandleBase* h, const char* what) {
  return h->fail(COMOCAP_ERROR_STRUCTURE_TYPE, std::string(what) + ": wrong structure type tag");
}

filter::TrackerConfig config_from(const comocap_tracker_config& c) {
  filter::TrackerConfig f;
  f.method = static_cast<filter::Method>(c.method);
  f.process_noise_q = c.process_noise_q;
  f.default_range_sigma = c.default_range_sigma;
  f.gate_chi2 = c.gate_chi2;
  f.selection_fraction = c.selection_fraction;
  f.max_range = c.max_range;
  f.time_tolerance = c.time_tolerance;
  f.group_window = c.group_window;
  f.max_pending = c.max_pending;
  f.initial_position_sigma = c.initial_position_sigma;
  f.initial_velocity_sigma = c.initial_velocity_sigma;
  f.structure = static_cast<filter::Structure>(c.structure);
  f.threads = c.threads;
  f.max_reference_users = c.max_reference_users;
  return f;
}

}  // namespace

extern "C" {

COMOCAP_API uint32_t comocap_get_version(void) { return COMOCAP_HEADER_VERSION; }
COMOCAP_API const char* comocap_get_version_string(void) {
  // Spelled from COMOCAP_HEADER_VERSION, the one source of the version (thread-safe static init).
  static const std::string text = std::to_string(COMOCAP_VERSION_MAJOR(COMOCAP_HEADER_VERSION)) + "." +
                                  std::to_string(COMOCAP_VERSION_MINOR(COMOCAP_HEADER_VERSION)) + "." +
                                  std::to_string(COMOCAP_VERSION_PATCH(COMOCAP_HEADER_VERSION));
  return text.c_str();
}
COMOCAP_API const char* comocap_result_to_string(comocap_result result) { return result_name(result); }
COMOCAP_API const char* comocap_structure_type_to_string(comocap_structure_type type) {
  return structure_type_name(type);
}

namespace {
// The calling thread's slot (comocap_thread_last_error). Allocates only for a message longer
// than the string's small buffer, i.e. on failures.
thread_local std::string g_thread_error;
}  // namespace

COMOCAP_API const char* comocap_thread_last_error(void) { return g_thread_error.c_str(); }
COMOCAP_API void comocap_internal_set_thread_error(const char* message) {
  try {
    g_thread_error.assign(message ? message : "");
  } catch (...) {
    g_thread_error.clear();  // out of memory for the message: the code still says what failed
  }
}

COMOCAP_API const char* comocap_method_name(comocap_method method) {
  if (method < COMOCAP_METHOD_COMOCAP || method > COMOCAP_METHOD_JOINT) return "unknown";
  return filter::method_name(static_cast<filter::Method>(method));
}

COMOCAP_API comocap_result comocap_method_from_name(const char* name, comocap_method* out_method) {
  return thread_call([&](comocap::api::HandleBase& slot) {
    if (name == nullptr || out_method == nullptr) {
      return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "name or out_method is NULL");
    }
    filter::Method m;
    if (!filter::method_from_name(name, &m)) {
      return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, std::string("unknown method \"") + name +
                                                          "\" (comocap, ms-comocap, env-only, joint)");
    }
    *out_method = static_cast<comocap_method>(m);
    return slot.ok();
  });
}

/* ---- rigs ---------------------------------------------------------------------------------- */

COMOCAP_API comocap_result comocap_rig_create(comocap_rig* out_rig) {
  return thread_call([&](comocap::api::HandleBase& slot) {
    if (out_rig == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_rig is NULL");
    *out_rig = nullptr;
    *out_rig = publish(std::make_unique<RigObject>());
    return *out_rig ? slot.ok() : slot.fail(COMOCAP_ERROR_OUT_OF_MEMORY, comocap::api::kHandleTableFull);
  });
}

COMOCAP_API void comocap_rig_destroy(comocap_rig rig) { retire<RigObject>(rig); }

COMOCAP_API comocap_result comocap_rig_add_user(comocap_rig rig_h, const comocap_user_info* info) {
  RigObject* rig = resolve<RigObject>(rig_h);
  if (rig == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(rig, [&] {
    if (info == nullptr) return rig->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "info is NULL");
    if (info->type != COMOCAP_TYPE_RIG_USER_INFO) return bad_type(rig, "comocap_user_info");
    comocap::UserDesc u;
    u.id = info->user_id;
    if (info->name) u.name = info->name;
    Status s = rig->rig.add_user(std::move(u));
    return s ? rig->ok() : rig->fail(s);
  });
}

COMOCAP_API comocap_result comocap_rig_add_transceiver(comocap_rig rig_h,
                                                       const comocap_transceiver_info* info) {
  RigObject* rig = resolve<RigObject>(rig_h);
  if (rig == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(rig, [&] {
    if (info == nullptr) return rig->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "info is NULL");
    if (info->type != COMOCAP_TYPE_RIG_TRANSCEIVER_INFO) return bad_type(rig, "comocap_transceiver_info");
    comocap::TransceiverDesc t;
    t.id = info->transceiver_id;
    t.user = info->user_id;
    if (info->name) t.name = info->name;
    t.position = comocap::api::vec_from(info->position);
    t.position_sigma = info->position_sigma;
    Status s = rig->rig.add_transceiver(std::move(t));
    return s ? rig->ok() : rig->fail(s);
  });
}

COMOCAP_API comocap_result comocap_rig_load_json(comocap_rig rig_h, const char* path) {
  RigObject* rig = resolve<RigObject>(rig_h);
  if (rig == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(rig, [&] {
    if (path == nullptr) return rig->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "path is NULL");
    if (!rig->rig.transceivers().empty() || !rig->rig.users().empty()) {
      return rig->fail(COMOCAP_ERROR_CALL_ORDER, "comocap_rig_load_json needs an empty rig");
    }
    comocap::Rig loaded;
    Status s = comocap::load_rig_json(path, &loaded);
    if (!s) return rig->fail(s);
    rig->rig = std::move(loaded);
    return rig->ok();
  });
}

COMOCAP_API comocap_result comocap_rig_get_counts(comocap_rig rig_h, uint32_t* out_users,
                                                  uint32_t* out_body, uint32_t* out_env) {
  RigObject* rig = resolve<RigObject>(rig_h);
  if (rig == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (out_users) *out_users = static_cast<uint32_t>(rig->rig.users().size());
  if (out_body) *out_body = static_cast<uint32_t>(rig->rig.body_count());
  if (out_env) *out_env = static_cast<uint32_t>(rig->rig.environment_count());
  return COMOCAP_SUCCESS;
}

COMOCAP_API const char* comocap_rig_last_error(comocap_rig rig_h) {
  const RigObject* rig = resolve<RigObject>(rig_h);
  return rig ? rig->last_error.c_str() : invalid_message<RigObject>(rig_h);
}

/* ---- trackers ------------------------------------------------------------------------------ */

COMOCAP_API comocap_result comocap_tracker_create(comocap_rig rig_h, const comocap_tracker_config* config,
                                                  comocap_tracker* out_tracker) {
  return thread_call([&](comocap::api::HandleBase& slot) {
    if (out_tracker == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_tracker is NULL");
    *out_tracker = nullptr;
    RigObject* rig = resolve<RigObject>(rig_h);
    if (rig == nullptr) return slot.fail(COMOCAP_ERROR_HANDLE_INVALID, invalid_message<RigObject>(rig_h));
    const comocap_tracker_config defaults = COMOCAP_TRACKER_CONFIG_INIT;
    const comocap_tracker_config& c = config ? *config : defaults;
    if (c.type != COMOCAP_TYPE_TRACKER_CONFIG) return bad_type(&slot, "comocap_tracker_config");
    auto object = std::make_unique<TrackerObject>();
    Status s = filter::Tracker::create(rig->rig, config_from(c), &object->tracker);
    if (!s) return slot.fail(s);
    *out_tracker = publish(std::move(object));
    if (*out_tracker == nullptr) return slot.fail(COMOCAP_ERROR_OUT_OF_MEMORY, comocap::api::kHandleTableFull);
    return slot.ok();
  });
}

COMOCAP_API void comocap_tracker_destroy(comocap_tracker tracker) { retire<TrackerObject>(tracker); }

COMOCAP_API const char* comocap_tracker_last_error(comocap_tracker tracker_h) {
  const TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  return tracker ? tracker->last_error.c_str() : invalid_message<TrackerObject>(tracker_h);
}

COMOCAP_API comocap_result comocap_tracker_push_ranges(comocap_tracker tracker_h,
                                                       const comocap_range_measurement* ranges,
                                                       uint32_t count) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (count == 0) return tracker->ok();
    if (ranges == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "ranges is NULL");
    filter::Tracker& t = *tracker->tracker;
    // Validate the whole batch first, so that a bad element queues nothing.
    for (uint32_t i = 0; i < count; ++i) {
      if (ranges[i].type != COMOCAP_TYPE_RANGE_MEASUREMENT) return bad_type(tracker, "comocap_range_measurement");
      comocap::RangeMeasurement m{ranges[i].time, ranges[i].from_id, ranges[i].to_id,
                                  ranges[i].range, ranges[i].sigma, ranges[i].flags};
      Status s = t.check_range(m);
      if (!s) return tracker->fail(s.code(), "ranges[" + std::to_string(i) + "]: " + s.message());
    }
    if (t.pending() + count > t.config().max_pending) {
      return tracker->fail(COMOCAP_ERROR_QUEUE_FULL, "the batch does not fit in the pending queue (" +
                                                         std::to_string(t.config().max_pending) +
                                                         "); call advance first");
    }
    for (uint32_t i = 0; i < count; ++i) {
      comocap::RangeMeasurement m{ranges[i].time, ranges[i].from_id, ranges[i].to_id,
                                  ranges[i].range, ranges[i].sigma, ranges[i].flags};
      Status s = t.push_range(m);
      if (!s) return tracker->fail(s);
    }
    return tracker->ok();
  });
}

COMOCAP_API comocap_result comocap_tracker_push_fix(comocap_tracker tracker_h,
                                                    const comocap_position_fix* fix) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (fix == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "fix is NULL");
    if (fix->type != COMOCAP_TYPE_POSITION_FIX) return bad_type(tracker, "comocap_position_fix");
    comocap::PositionFix f;
    f.time = fix->time;
    f.transceiver = fix->transceiver_id;
    f.position = comocap::api::vec_from(fix->position);
    f.covariance = comocap::api::mat_from(fix->covariance);
    Status s = tracker->tracker->push_fix(f);
    return s ? tracker->ok() : tracker->fail(s);
  });
}

COMOCAP_API comocap_result comocap_tracker_set_initial_state(comocap_tracker tracker_h, uint32_t id,
                                                             const double position[3],
                                                             const double velocity[3],
                                                             double position_sigma,
                                                             double velocity_sigma) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (position == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "position is NULL");
    const comocap::Vec3 v = velocity ? comocap::api::vec_from(velocity) : comocap::Vec3::Zero();
    Status s = tracker->tracker->set_initial_state(id, comocap::api::vec_from(position), v,
                                                   position_sigma, velocity_sigma);
    return s ? tracker->ok() : tracker->fail(s);
  });
}

COMOCAP_API comocap_result comocap_tracker_advance(comocap_tracker tracker_h, double t) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    Status s = tracker->tracker->advance(t);
    return s ? tracker->ok() : tracker->fail(s);
  });
}

COMOCAP_API double comocap_tracker_time(comocap_tracker tracker) {
  const filter::Tracker* t = comocap::api::tracker_of(tracker);
  return t ? t->time() : std::numeric_limits<double>::quiet_NaN();
}

namespace {
void fill_state(const filter::TransceiverEstimate& e, comocap_transceiver_state* out) {
  out->transceiver_id = e.id;
  out->user_id = e.user;
  out->initialised = e.initialised ? 1 : 0;
  comocap::api::to_array(e.position, out->position);
  comocap::api::to_array(e.velocity, out->velocity);
  comocap::api::to_array(e.covariance, out->position_covariance);
}
}  // namespace

COMOCAP_API comocap_result comocap_tracker_get_state(comocap_tracker tracker_h, uint32_t id,
                                                     comocap_transceiver_state* out_state) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (out_state == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_state is NULL");
    if (out_state->type != COMOCAP_TYPE_TRANSCEIVER_STATE) return bad_type(tracker, "comocap_transceiver_state");
    filter::TransceiverEstimate e;
    if (!tracker->tracker->estimate(id, &e)) {
      return tracker->fail(COMOCAP_ERROR_UNKNOWN_ID, "no transceiver " + std::to_string(id));
    }
    fill_state(e, out_state);
    tracker->ok();
    return e.initialised ? COMOCAP_SUCCESS : COMOCAP_NOT_READY;
  });
}

COMOCAP_API comocap_result comocap_tracker_get_states(comocap_tracker tracker_h, uint32_t capacity,
                                                      uint32_t* out_count,
                                                      comocap_transceiver_state* out_states) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (out_count == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_count is NULL");
    const filter::Tracker& t = *tracker->tracker;
    const uint32_t n = static_cast<uint32_t>(t.body_count());
    *out_count = n;
    if (capacity == 0) return tracker->ok();
    if (capacity < n) {
      return tracker->fail(COMOCAP_ERROR_SIZE_INSUFFICIENT,
                           "capacity " + std::to_string(capacity) + " < " + std::to_string(n));
    }
    if (out_states == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_states is NULL");
    for (uint32_t i = 0; i < n; ++i) {
      if (out_states[i].type != COMOCAP_TYPE_TRANSCEIVER_STATE) return bad_type(tracker, "comocap_transceiver_state");
    }
    uint32_t k = 0;
    for (const auto& d : t.rig().transceivers()) {
      if (d.is_environment()) continue;
      filter::TransceiverEstimate e;
      t.estimate(d.id, &e);
      fill_state(e, &out_states[k++]);
    }
    return tracker->ok();
  });
}

COMOCAP_API comocap_result comocap_tracker_get_relative(comocap_tracker tracker_h, uint32_t a_id,
                                                        uint32_t b_id,
                                                        comocap_relative_position* out) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (out == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_relative is NULL");
    if (out->type != COMOCAP_TYPE_RELATIVE_POSITION) return bad_type(tracker, "comocap_relative_position");
    const filter::Tracker& t = *tracker->tracker;
    filter::TransceiverEstimate e;
    if (!t.estimate(a_id, &e)) return tracker->fail(COMOCAP_ERROR_UNKNOWN_ID, "no transceiver " + std::to_string(a_id));
    if (!t.estimate(b_id, &e)) return tracker->fail(COMOCAP_ERROR_UNKNOWN_ID, "no transceiver " + std::to_string(b_id));
    comocap::Vec3 offset;
    comocap::Mat3 cov;
    if (!t.relative(a_id, b_id, &offset, &cov)) {
      tracker->ok();
      return COMOCAP_NOT_READY;
    }
    comocap::api::to_array(offset, out->offset);
    comocap::api::to_array(cov, out->covariance);
    return tracker->ok();
  });
}

namespace {
// The checks of a locate call's time: SUCCESS or EXTRAPOLATED when it may be located, else the
// error (the message on the tracker).
comocap_result locate_time(TrackerObject* tracker, double time) {
  const double now = tracker->tracker->time();
  if (!std::isfinite(time)) return tracker->fail(COMOCAP_ERROR_NOT_FINITE, "locate: time is not finite");
  if (!std::isfinite(now)) return tracker->fail(COMOCAP_ERROR_CALL_ORDER, "locate: the tracker has not advanced yet");
  if (time < now) {
    return tracker->fail(COMOCAP_ERROR_TIME_BACKWARDS, "locate: time " + std::to_string(time) +
                                                           " is before the tracker's time " + std::to_string(now));
  }
  if (time - now > COMOCAP_LOCATE_MAX_AHEAD) {
    return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "locate: time is " + std::to_string(time - now) +
                                                             " s ahead, more than COMOCAP_LOCATE_MAX_AHEAD");
  }
  return time - now > COMOCAP_LOCATE_HORIZON ? COMOCAP_EXTRAPOLATED : COMOCAP_SUCCESS;
}
}  // namespace

COMOCAP_API comocap_result comocap_tracker_locate(comocap_tracker tracker_h, uint32_t id, double time,
                                                  comocap_transceiver_state* out_state) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (out_state == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_state is NULL");
    if (out_state->type != COMOCAP_TYPE_TRANSCEIVER_STATE) return bad_type(tracker, "comocap_transceiver_state");
    const comocap_result when = locate_time(tracker, time);
    if (COMOCAP_FAILED(when)) return when;
    filter::TransceiverEstimate e;
    if (!tracker->tracker->locate(id, time, &e)) {
      return tracker->fail(COMOCAP_ERROR_UNKNOWN_ID, "no transceiver " + std::to_string(id));
    }
    fill_state(e, out_state);
    tracker->ok();
    return e.initialised ? when : COMOCAP_NOT_READY;
  });
}

COMOCAP_API comocap_result comocap_tracker_locate_relative(comocap_tracker tracker_h, uint32_t a_id,
                                                           uint32_t b_id, double time,
                                                           comocap_relative_position* out) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (out == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_relative is NULL");
    if (out->type != COMOCAP_TYPE_RELATIVE_POSITION) return bad_type(tracker, "comocap_relative_position");
    const comocap_result when = locate_time(tracker, time);
    if (COMOCAP_FAILED(when)) return when;
    const filter::Tracker& t = *tracker->tracker;
    filter::TransceiverEstimate e;
    if (!t.estimate(a_id, &e)) return tracker->fail(COMOCAP_ERROR_UNKNOWN_ID, "no transceiver " + std::to_string(a_id));
    if (!t.estimate(b_id, &e)) return tracker->fail(COMOCAP_ERROR_UNKNOWN_ID, "no transceiver " + std::to_string(b_id));
    comocap::Vec3 offset;
    comocap::Mat3 cov;
    if (!t.locate_relative(a_id, b_id, time, &offset, &cov)) {
      tracker->ok();
      return COMOCAP_NOT_READY;
    }
    comocap::api::to_array(offset, out->offset);
    comocap::api::to_array(cov, out->covariance);
    tracker->ok();
    return when;
  });
}

COMOCAP_API comocap_result comocap_tracker_get_diagnostics(comocap_tracker tracker_h,
                                                           comocap_step_diagnostics* out) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (out == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_diag is NULL");
    if (out->type != COMOCAP_TYPE_STEP_DIAGNOSTICS) return bad_type(tracker, "comocap_step_diagnostics");
    const filter::StepDiagnostics& d = tracker->tracker->diagnostics();
    out->offered = d.offered;
    out->used = d.used;
    out->gated = d.gated;
    out->deselected = d.deselected;
    out->deferred = d.deferred;
    out->refused_invalid = d.refused_invalid;
    out->nis_mean = d.nis_mean();
    out->total_used = d.total_used;
    out->total_gated = d.total_gated;
    return tracker->ok();
  });
}

COMOCAP_API comocap_result comocap_tracker_get_user_status(comocap_tracker tracker_h, uint32_t user_id,
                                                           comocap_user_status* out) {
  TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
  if (tracker == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    if (out == nullptr) return tracker->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_status is NULL");
    if (out->type != COMOCAP_TYPE_USER_STATUS) return bad_type(tracker, "comocap_user_status");
    if (tracker->tracker->rig().user_index(user_id) < 0) {
      return tracker->fail(COMOCAP_ERROR_UNKNOWN_ID, "no user " + std::to_string(user_id));
    }
    const filter::UserStatus s = tracker->tracker->user_status(user_id);
    out->user_id = user_id;
    out->flags = s.flags;
    comocap::api::to_array(s.axis, out->unobservable_axis);
    out->weakest_mode_sigma = s.weakest_sigma;
    out->nis_mean = s.nis_mean;
    return tracker->ok();
  });
}

}  // extern "C"
