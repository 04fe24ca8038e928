// The C entry points of comocap_sim.h: simulated scenarios.
#include <cstring>

#include "api/api_internal.hpp"
#include "comocap/comocap_sim.h"
#include "motion/motion.hpp"
#include "motion/placement.hpp"
#include "sim/scenario.hpp"

using comocap::Status;
using comocap::api::guard;
using comocap::api::invalid_message;
using comocap::api::publish;
using comocap::api::resolve;
using comocap::api::retire;
using comocap::api::RigObject;
namespace sim = comocap::sim;

namespace {

struct ScenarioObject : comocap::api::HandleBase {
  static constexpr comocap::handles::Kind kKind = comocap::handles::Kind::kSimScenario;
  using Handle = comocap_sim_scenario;
  std::unique_ptr<sim::Scenario> scenario;
};

Status options_from(const comocap_sim_config* in, sim::ScenarioOptions* out, std::string* layout,
                    std::string* placement, double* contact) {
  sim::ScenarioOptions o;
  *layout = "room4";
  placement->clear();
  *contact = 0.12;
  if (in != nullptr) {
    if (in->type != COMOCAP_TYPE_SIM_CONFIG) {
      return {COMOCAP_ERROR_STRUCTURE_TYPE, "comocap_sim_config: wrong structure type tag"};
    }
    if (in->layout) *layout = in->layout;
    if (in->placement_path) *placement = in->placement_path;
    o.rate_hz = in->rate_hz;
    o.noise_sigma_m = in->noise_sigma;
    o.seed = in->seed;
    *contact = in->contact_distance;
    if (in->timing != COMOCAP_SIM_TIMING_ALL_PAIRS && in->timing != COMOCAP_SIM_TIMING_BROADCAST) {
      return {COMOCAP_ERROR_INVALID_ARGUMENT, "unknown timing"};
    }
    o.timing = in->timing == COMOCAP_SIM_TIMING_BROADCAST ? sim::Timing::Broadcast : sim::Timing::AllPairs;
    o.speed_of_sound = in->speed_of_sound;
    o.nlos_probability = in->nlos_probability;
    o.nlos_mean_m = in->nlos_mean_excess;
    o.dropout_probability = in->dropout_probability;
    o.paper_occlusion = in->paper_occlusion != 0;
    o.geometric_occlusion = in->body_occlusion != 0;
    o.headset = in->headset != 0;
  }
  COMOCAP_RETURN_IF_ERROR(o.validate());
  *out = o;
  return Status::ok();
}

// Creates a scenario with build(&made); the outcome's message goes to the calling thread's slot.
template <typename F>
comocap_result create_with(comocap_sim_scenario* out, F&& build) {
  return comocap::api::thread_call([&](comocap::api::HandleBase& slot) {
    if (out == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_scenario is NULL");
    *out = nullptr;
    std::unique_ptr<sim::Scenario> made;
    const Status s = build(&made);
    if (!s) return slot.fail(s);
    auto object = std::make_unique<ScenarioObject>();
    object->scenario = std::move(made);
    *out = publish(std::move(object));
    if (*out == nullptr) return slot.fail(COMOCAP_ERROR_OUT_OF_MEMORY, comocap::api::kHandleTableFull);
    return slot.ok();
  });
}

int user_index(const sim::Scenario& s, uint32_t user_id) {
  const int u = s.rig().user_index(user_id);
  return u;
}

// The two-call idiom's common part: count, capacity check, element type check.
template <typename T>
comocap_result array_prelude(ScenarioObject* h, uint32_t n, uint32_t capacity, uint32_t* out_count,
                             T* out, comocap_structure_type type, const char* what, bool* write) {
  *write = false;
  if (out_count == nullptr) return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_count is NULL");
  *out_count = n;
  if (capacity == 0) return h->ok();
  if (capacity < n) {
    return h->fail(COMOCAP_ERROR_SIZE_INSUFFICIENT, "capacity " + std::to_string(capacity) + " < " + std::to_string(n));
  }
  if (out == nullptr) return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, std::string(what) + " array is NULL");
  for (uint32_t i = 0; i < n; ++i) {
    if (out[i].type != type) return h->fail(COMOCAP_ERROR_STRUCTURE_TYPE, std::string(what) + ": wrong structure type tag");
  }
  *write = true;
  return COMOCAP_SUCCESS;
}

}  // namespace

extern "C" {

COMOCAP_API comocap_result comocap_sim_scenario_create_bvh(const char* bvh_a, const char* bvh_b,
                                                           const comocap_sim_config* options,
                                                           comocap_sim_scenario* out_scenario) {
  return create_with(out_scenario, [&](std::unique_ptr<sim::Scenario>* made) {
    if (bvh_a == nullptr || bvh_b == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "a BVH path is NULL");
    sim::ScenarioOptions o;
    std::string layout_name, placement_path;
    double contact = 0;
    COMOCAP_RETURN_IF_ERROR(options_from(options, &o, &layout_name, &placement_path, &contact));
    sim::Layout layout;
    COMOCAP_RETURN_IF_ERROR(sim::make_layout(layout_name, &layout));
    sim::Placement placement = sim::default_placement();
    if (!placement_path.empty()) COMOCAP_RETURN_IF_ERROR(sim::load_placement_json(placement_path, &placement));
    sim::MotionSet motion;
    COMOCAP_RETURN_IF_ERROR(sim::motion_from_bvh_pair(bvh_a, bvh_b, sim::kCmuUnitM, placement, &motion));
    if (contact >= 0.0) {
      const std::string wrist = motion.point_index(0, "right_wrist") >= 0 ? "right_wrist" : "";
      if (wrist.empty()) {
        return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "alignment needs a site named \"right_wrist\" (or contact_distance < 0)");
      }
      COMOCAP_RETURN_IF_ERROR(sim::align_pair(&motion, wrist, contact));
    }
    return sim::Scenario::create(std::move(motion), std::move(layout), o, made);
  });
}

COMOCAP_API comocap_result comocap_sim_scenario_create_csv(const char* csv_path,
                                                           const comocap_sim_config* options,
                                                           comocap_sim_scenario* out_scenario) {
  return create_with(out_scenario, [&](std::unique_ptr<sim::Scenario>* made) {
    if (csv_path == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "csv_path is NULL");
    sim::ScenarioOptions o;
    std::string layout_name, placement_path;
    double contact = 0;
    COMOCAP_RETURN_IF_ERROR(options_from(options, &o, &layout_name, &placement_path, &contact));
    sim::Layout layout;
    COMOCAP_RETURN_IF_ERROR(sim::make_layout(layout_name, &layout));
    sim::MotionSet motion;
    COMOCAP_RETURN_IF_ERROR(sim::load_trajectory_csv(csv_path, &motion));
    return sim::Scenario::create(std::move(motion), std::move(layout), o, made);
  });
}

COMOCAP_API void comocap_sim_scenario_destroy(comocap_sim_scenario scenario) { retire<ScenarioObject>(scenario); }

COMOCAP_API const char* comocap_sim_scenario_last_error(comocap_sim_scenario scenario_h) {
  const ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  return scenario ? scenario->last_error.c_str() : invalid_message<ScenarioObject>(scenario_h);
}

COMOCAP_API comocap_result comocap_sim_scenario_get_info(comocap_sim_scenario scenario_h,
                                                         comocap_sim_info* out_info) {
  ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  if (scenario == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scenario, [&] {
    if (out_info == nullptr) return scenario->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_info is NULL");
    if (out_info->type != COMOCAP_TYPE_SIM_INFO) {
      return scenario->fail(COMOCAP_ERROR_STRUCTURE_TYPE, "comocap_sim_info: wrong structure type tag");
    }
    const sim::Scenario& s = *scenario->scenario;
    out_info->users = static_cast<uint32_t>(s.rig().users().size());
    out_info->body_transceivers = static_cast<uint32_t>(s.rig().body_count());
    out_info->environment_transceivers = static_cast<uint32_t>(s.rig().environment_count());
    out_info->cycles = static_cast<uint32_t>(s.cycles());
    out_info->rate_hz = s.options().rate_hz;
    out_info->duration = s.motion().duration();
    const auto& al = s.motion().alignment;
    out_info->alignment_shift = al.applied ? al.shift_m : 0.0;
    comocap::api::to_array(al.axis, out_info->approach_axis);
    return scenario->ok();
  });
}

COMOCAP_API comocap_result comocap_sim_scenario_create_rig(comocap_sim_scenario scenario_h,
                                                           comocap_rig* out_rig) {
  ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  if (scenario == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scenario, [&] {
    if (out_rig == nullptr) return scenario->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_rig is NULL");
    *out_rig = nullptr;
    auto r = std::make_unique<RigObject>();
    r->rig = scenario->scenario->rig();
    *out_rig = publish(std::move(r));
    if (*out_rig == nullptr) return scenario->fail(COMOCAP_ERROR_OUT_OF_MEMORY, comocap::api::kHandleTableFull);
    return scenario->ok();
  });
}

COMOCAP_API comocap_result comocap_sim_scenario_step(comocap_sim_scenario scenario_h, double* out_time) {
  ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  if (scenario == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scenario, [&] {
    sim::Scenario& s = *scenario->scenario;
    if (!s.step()) {
      scenario->last_error.clear();
      return COMOCAP_END_OF_STREAM;
    }
    if (out_time) *out_time = s.time();
    return scenario->ok();
  });
}

COMOCAP_API comocap_result comocap_sim_scenario_reset(comocap_sim_scenario scenario_h) {
  ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  if (scenario == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scenario, [&] {
    scenario->scenario->reset();
    return scenario->ok();
  });
}


COMOCAP_API comocap_result comocap_sim_scenario_get_ranges(comocap_sim_scenario scenario_h,
                                                           uint32_t capacity, uint32_t* out_count,
                                                           comocap_range_measurement* out_ranges) {
  ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  if (scenario == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scenario, [&] {
    const sim::Scenario& s = *scenario->scenario;
    if (s.cycle() < 0) return scenario->fail(COMOCAP_ERROR_CALL_ORDER, "no cycle yet: call comocap_sim_scenario_step first");
    const auto& rs = s.ranges();
    bool write = false;
    const comocap_result r = array_prelude(scenario, static_cast<uint32_t>(rs.size()), capacity, out_count,
                                           out_ranges, COMOCAP_TYPE_RANGE_MEASUREMENT, "comocap_range_measurement", &write);
    if (!write) return r;
    for (size_t i = 0; i < rs.size(); ++i) {
      comocap_range_measurement& m = out_ranges[i];
      m.time = rs[i].time;
      m.from_id = rs[i].from;
      m.to_id = rs[i].to;
      m.range = rs[i].range;
      m.sigma = rs[i].sigma;
      m.flags = rs[i].flags;
    }
    return scenario->ok();
  });
}

COMOCAP_API comocap_result comocap_sim_scenario_get_fixes(comocap_sim_scenario scenario_h,
                                                          uint32_t capacity, uint32_t* out_count,
                                                          comocap_position_fix* out_fixes) {
  ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  if (scenario == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scenario, [&] {
    const sim::Scenario& s = *scenario->scenario;
    if (s.cycle() < 0) return scenario->fail(COMOCAP_ERROR_CALL_ORDER, "no cycle yet: call comocap_sim_scenario_step first");
    const auto& fs = s.fixes();
    bool write = false;
    const comocap_result r = array_prelude(scenario, static_cast<uint32_t>(fs.size()), capacity, out_count,
                                           out_fixes, COMOCAP_TYPE_POSITION_FIX, "comocap_position_fix", &write);
    if (!write) return r;
    for (size_t i = 0; i < fs.size(); ++i) {
      out_fixes[i].time = fs[i].time;
      out_fixes[i].transceiver_id = fs[i].transceiver;
      comocap::api::to_array(fs[i].position, out_fixes[i].position);
      comocap::api::to_array(fs[i].covariance, out_fixes[i].covariance);
    }
    return scenario->ok();
  });
}

COMOCAP_API comocap_result comocap_sim_scenario_get_truth(comocap_sim_scenario scenario_h,
                                                          uint32_t capacity, uint32_t* out_count,
                                                          comocap_sim_truth* out_truth) {
  ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  if (scenario == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scenario, [&] {
    const sim::Scenario& s = *scenario->scenario;
    const auto& ids = s.body_ids();
    bool write = false;
    const comocap_result r = array_prelude(scenario, static_cast<uint32_t>(ids.size()), capacity, out_count,
                                           out_truth, COMOCAP_TYPE_SIM_TRUTH, "comocap_sim_truth", &write);
    if (!write) return r;
    for (size_t i = 0; i < ids.size(); ++i) {
      out_truth[i].transceiver_id = ids[i];
      out_truth[i].user_id = s.rig().users()[static_cast<size_t>(s.body_user()[i])].id;
      comocap::api::to_array(s.truth()[i], out_truth[i].position);
    }
    return scenario->ok();
  });
}

COMOCAP_API comocap_result comocap_sim_scenario_get_joints(comocap_sim_scenario scenario_h,
                                                           uint32_t user_id, uint32_t capacity,
                                                           uint32_t* out_count, double* out_xyz) {
  ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  if (scenario == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scenario, [&] {
    const sim::Scenario& s = *scenario->scenario;
    const int u = user_index(s, user_id);
    if (u < 0) return scenario->fail(COMOCAP_ERROR_UNKNOWN_ID, "no user " + std::to_string(user_id));
    if (out_count == nullptr) return scenario->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_count is NULL");
    const auto& joints = s.truth_joints(u);
    const uint32_t n = static_cast<uint32_t>(joints.size());
    *out_count = n;
    if (capacity == 0) return scenario->ok();
    if (capacity < n) {
      return scenario->fail(COMOCAP_ERROR_SIZE_INSUFFICIENT, "capacity " + std::to_string(capacity) + " < " + std::to_string(n));
    }
    if (out_xyz == nullptr) return scenario->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_xyz is NULL");
    for (uint32_t j = 0; j < n; ++j) comocap::api::to_array(joints[j], out_xyz + 3 * j);
    return scenario->ok();
  });
}

COMOCAP_API const char* comocap_sim_scenario_joint_name(comocap_sim_scenario scenario_h,
                                                        uint32_t user_id, uint32_t index) {
  const ScenarioObject* scenario = resolve<ScenarioObject>(scenario_h);
  if (scenario == nullptr) return nullptr;
  const sim::Scenario& s = *scenario->scenario;
  const int u = user_index(s, user_id);
  if (u < 0) return nullptr;
  const auto& names = s.motion().users[static_cast<size_t>(u)].joint_names;
  return index < names.size() ? names[index].c_str() : nullptr;
}

}  // extern "C"
