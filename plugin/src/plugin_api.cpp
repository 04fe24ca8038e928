// The plugin's one exported function and the table behind it. Each published minor version has
// its own static copy of the table that differs only in struct_size and version, so a host sees
// exactly the prefix it negotiated.
#include <cstddef>

#include "comocap/comocap_plugin.h"
#include "inbox.hpp"

namespace {

constexpr uint32_t kMajor = COMOCAP_VERSION_MAJOR(COMOCAP_PLUGIN_API_VERSION);
constexpr uint32_t kMinor = COMOCAP_VERSION_MINOR(COMOCAP_PLUGIN_API_VERSION);
constexpr uint32_t kPatch = COMOCAP_VERSION_PATCH(COMOCAP_PLUGIN_API_VERSION);

// The bytes each minor covers: the end of its last member. Append a line per new minor.
constexpr uint32_t kSizeOfMinor[] = {
    static_cast<uint32_t>(COMOCAP_PLUGIN_API_SIZE_1_0),  // 1.0: comocap.h + inbox
    static_cast<uint32_t>(COMOCAP_PLUGIN_API_SIZE_1_1),  // 1.1: + comocap_sim.h
    static_cast<uint32_t>(COMOCAP_PLUGIN_API_SIZE_1_2),  // 1.2: + comocap_avatar.h
    static_cast<uint32_t>(COMOCAP_PLUGIN_API_SIZE_1_3),  // 1.3: + comocap_io.h
    static_cast<uint32_t>(COMOCAP_PLUGIN_API_SIZE_1_4),  // 1.4: + comocap_schedule.h
};
static_assert(sizeof(kSizeOfMinor) / sizeof(kSizeOfMinor[0]) == kMinor + 1,
              "one size per published minor");
static_assert(kSizeOfMinor[kMinor] == sizeof(comocap_plugin_api),
              "the newest minor covers the whole table: a member was added without a new minor");

// The 1.0 layout is frozen: these offsets are the ABI that shipped hosts rely on.
static_assert(offsetof(comocap_plugin_api, struct_size) == 0, "size first");
static_assert(offsetof(comocap_plugin_api, version) == 4, "version second");
static_assert(offsetof(comocap_plugin_api, get_version) == 8, "functions from byte 8");
static_assert(COMOCAP_PLUGIN_API_SIZE_1_0 == 8 + 31 * sizeof(void*), "1.0 has 31 functions");
static_assert(offsetof(comocap_plugin_api, inbox_last_error) == 8 + 30 * sizeof(void*),
              "the last 1.0 member stays put");
// 1.1 starts right after 1.0 and is frozen the same way once published.
static_assert(offsetof(comocap_plugin_api, sim_scenario_create_bvh) == COMOCAP_PLUGIN_API_SIZE_1_0,
              "1.1 appends directly after 1.0");
static_assert(COMOCAP_PLUGIN_API_SIZE_1_1 == COMOCAP_PLUGIN_API_SIZE_1_0 + 13 * sizeof(void*),
              "1.1 adds the 13 functions of comocap_sim.h");
static_assert(offsetof(comocap_plugin_api, avatar_create) == COMOCAP_PLUGIN_API_SIZE_1_1,
              "1.2 appends directly after 1.1");
static_assert(COMOCAP_PLUGIN_API_SIZE_1_2 == COMOCAP_PLUGIN_API_SIZE_1_1 + 18 * sizeof(void*),
              "1.2 adds the 18 functions of comocap_avatar.h");
static_assert(offsetof(comocap_plugin_api, source_create) == COMOCAP_PLUGIN_API_SIZE_1_2,
              "1.3 appends directly after 1.2");
static_assert(COMOCAP_PLUGIN_API_SIZE_1_3 == COMOCAP_PLUGIN_API_SIZE_1_2 + 22 * sizeof(void*),
              "1.3 adds the 22 functions of comocap_io.h");
static_assert(offsetof(comocap_plugin_api, scheduler_create) == COMOCAP_PLUGIN_API_SIZE_1_3,
              "1.4 appends directly after 1.3");
static_assert(COMOCAP_PLUGIN_API_SIZE_1_4 == COMOCAP_PLUGIN_API_SIZE_1_3 + 4 * sizeof(void*),
              "1.4 adds the 4 functions of comocap_schedule.h");

constexpr comocap_plugin_api make_table(uint32_t minor) {
  comocap_plugin_api t{};
  t.struct_size = kSizeOfMinor[minor];
  t.version = COMOCAP_MAKE_VERSION(kMajor, minor, kPatch);
  t.get_version = comocap_get_version;
  t.get_version_string = comocap_get_version_string;
  t.result_to_string = comocap_result_to_string;
  t.rig_create = comocap_rig_create;
  t.rig_destroy = comocap_rig_destroy;
  t.rig_add_user = comocap_rig_add_user;
  t.rig_add_transceiver = comocap_rig_add_transceiver;
  t.rig_load_json = comocap_rig_load_json;
  t.rig_get_counts = comocap_rig_get_counts;
  t.rig_last_error = comocap_rig_last_error;
  t.method_name = comocap_method_name;
  t.method_from_name = comocap_method_from_name;
  t.tracker_create = comocap_tracker_create;
  t.tracker_destroy = comocap_tracker_destroy;
  t.tracker_last_error = comocap_tracker_last_error;
  t.tracker_push_ranges = comocap_tracker_push_ranges;
  t.tracker_push_fix = comocap_tracker_push_fix;
  t.tracker_set_initial_state = comocap_tracker_set_initial_state;
  t.tracker_advance = comocap_tracker_advance;
  t.tracker_time = comocap_tracker_time;
  t.tracker_get_state = comocap_tracker_get_state;
  t.tracker_get_states = comocap_tracker_get_states;
  t.tracker_get_relative = comocap_tracker_get_relative;
  t.tracker_get_diagnostics = comocap_tracker_get_diagnostics;
  t.tracker_get_user_status = comocap_tracker_get_user_status;
  t.inbox_create = comocap::plugin::inbox_create;
  t.inbox_destroy = comocap::plugin::inbox_destroy;
  t.inbox_push_ranges = comocap::plugin::inbox_push_ranges;
  t.inbox_drain = comocap::plugin::inbox_drain;
  t.inbox_get_stats = comocap::plugin::inbox_get_stats;
  t.inbox_last_error = comocap::plugin::inbox_last_error;
  if (minor < 1) return t;  // an older table stays NULL past its size, like the plugin that shipped it
  t.sim_scenario_create_bvh = comocap_sim_scenario_create_bvh;
  t.sim_scenario_create_csv = comocap_sim_scenario_create_csv;
  t.sim_scenario_destroy = comocap_sim_scenario_destroy;
  t.sim_scenario_last_error = comocap_sim_scenario_last_error;
  t.sim_scenario_get_info = comocap_sim_scenario_get_info;
  t.sim_scenario_create_rig = comocap_sim_scenario_create_rig;
  t.sim_scenario_step = comocap_sim_scenario_step;
  t.sim_scenario_reset = comocap_sim_scenario_reset;
  t.sim_scenario_get_ranges = comocap_sim_scenario_get_ranges;
  t.sim_scenario_get_fixes = comocap_sim_scenario_get_fixes;
  t.sim_scenario_get_truth = comocap_sim_scenario_get_truth;
  t.sim_scenario_get_joints = comocap_sim_scenario_get_joints;
  t.sim_scenario_joint_name = comocap_sim_scenario_joint_name;
  if (minor < 2) return t;
  t.avatar_create = comocap_avatar_create;
  t.avatar_destroy = comocap_avatar_destroy;
  t.avatar_last_error = comocap_avatar_last_error;
  t.avatar_load = comocap_avatar_load;
  t.avatar_get_nodes = comocap_avatar_get_nodes;
  t.avatar_get_bone_node = comocap_avatar_get_bone_node;
  t.avatar_get_skin_count = comocap_avatar_get_skin_count;
  t.avatar_get_skin_joints = comocap_avatar_get_skin_joints;
  t.avatar_get_local_transforms = comocap_avatar_get_local_transforms;
  t.avatar_get_world_matrices = comocap_avatar_get_world_matrices;
  t.avatar_get_skinning_matrices = comocap_avatar_get_skinning_matrices;
  t.retarget_create = comocap_retarget_create;
  t.retarget_destroy = comocap_retarget_destroy;
  t.retarget_last_error = comocap_retarget_last_error;
  t.retarget_set_site = comocap_retarget_set_site;
  t.retarget_bind = comocap_retarget_bind;
  t.retarget_update = comocap_retarget_update;
  t.retarget_get_joint_positions = comocap_retarget_get_joint_positions;
  if (minor < 3) return t;
  t.source_create = comocap_source_create;
  t.io_last_create_error = comocap_io_last_create_error;
  t.source_destroy = comocap_source_destroy;
  t.source_last_error = comocap_source_last_error;
  t.source_get_local_port = comocap_source_get_local_port;
  t.source_attach = comocap_source_attach;
  t.source_drain = comocap_source_drain;
  t.source_finish = comocap_source_finish;
  t.source_wait = comocap_source_wait;
  t.source_push_datagram = comocap_source_push_datagram;
  t.source_push_ranges = comocap_source_push_ranges;
  t.source_get_sender_stats = comocap_source_get_sender_stats;
  t.source_get_totals = comocap_source_get_totals;
  t.source_get_rig = comocap_source_get_rig;
  t.recorder_create = comocap_recorder_create;
  t.recorder_destroy = comocap_recorder_destroy;
  t.recorder_last_error = comocap_recorder_last_error;
  t.recorder_write_ranges = comocap_recorder_write_ranges;
  t.recorder_flush = comocap_recorder_flush;
  t.recorder_get_counts = comocap_recorder_get_counts;
  t.source_set_recorder = comocap_source_set_recorder;
  t.encode_ranges = comocap_encode_ranges;
  if (minor < 4) return t;
  t.scheduler_create = comocap_scheduler_create;
  t.scheduler_destroy = comocap_scheduler_destroy;
  t.scheduler_last_error = comocap_scheduler_last_error;
  t.scheduler_choose = comocap_scheduler_choose;
  return t;
}

const comocap_plugin_api kTables[] = {make_table(0), make_table(1), make_table(2), make_table(3),
                                     make_table(4)};
static_assert(sizeof(kTables) / sizeof(kTables[0]) == kMinor + 1, "one table per published minor");

}  // namespace

extern "C" COMOCAP_PLUGIN_EXPORT comocap_result comocap_plugin_get_api(uint32_t requested_version,
                                                                      const comocap_plugin_api** out_api) {
  if (out_api == nullptr) return COMOCAP_ERROR_INVALID_ARGUMENT;
  *out_api = nullptr;
  if (COMOCAP_VERSION_MAJOR(requested_version) != kMajor) return COMOCAP_ERROR_VERSION_UNSUPPORTED;
  const uint32_t wanted = COMOCAP_VERSION_MINOR(requested_version);
  *out_api = &kTables[wanted < kMinor ? wanted : kMinor];
  return COMOCAP_SUCCESS;
}
