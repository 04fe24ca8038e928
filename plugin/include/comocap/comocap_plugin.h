/**
 * @file comocap_plugin.h
 * The engine plugin: one exported entry point returning a versioned table of
 * function pointers over the C API of comocap.h, plus a thread-safe inbox that a network thread
 * may feed while the engine's main thread advances and reads the tracker.
 *
 * The plugin is one file (libcomocap_plugin.so) that carries the whole SDK and exports exactly one
 * symbol, comocap_plugin_get_api. An engine loads it at run time (dlopen / LoadLibrary / Unity's
 * DllImport), asks for the table version it was compiled against, and calls everything through
 * the table. The conventions of comocap.h (results, struct tags, two-call arrays, ownership,
 * last-error messages) hold for every function in the table.
 *
 * Versions and negotiation (like OpenXR's loader and Unity's IUnityInterfaces):
 *  - The table has its own version, COMOCAP_PLUGIN_API_VERSION (major.minor.patch). The host passes
 *    the version it was compiled against. The plugin refuses a different major with
 *    COMOCAP_ERROR_VERSION_UNSUPPORTED; otherwise it answers with the highest minor both know:
 *    min(requested minor, plugin minor). table->version holds that answer and table->struct_size
 *    the size of the table prefix that answer covers.
 *  - The table only grows: a new group of functions (comocap_sim.h, comocap_io.h,
 *    comocap_avatar.h, ...) is appended after the last member and raises the minor. No member is
 *    ever moved, removed or retyped within a major. So a host built against an older header reads
 *    a prefix of a newer plugin's table, and a host built against a newer header that meets an
 *    older plugin checks COMOCAP_PLUGIN_API_HAS(table, member) before calling a newer member.
 *  - A change to the layout of any struct passed through the table raises the major.
 *
 * Threads and lifetime for engine use (created on the main thread, polled each frame, fed from a
 * network thread):
 *  - comocap_plugin_get_api and the returned table: any thread, any time while the plugin is
 *    loaded. The table is static storage; do not free it. Do not unload the plugin while any rig,
 *    tracker, inbox, scenario, avatar, retarget, source or recorder made through it is alive.
 *  - A simulator scenario (1.1) follows comocap_sim.h: not internally synchronised, one thread at
 *    a time; it may live on another thread than the tracker it feeds.
 *  - Avatars and retargeting (1.2) follow comocap_avatar.h: a retarget and its avatars are one unit
 *    whose calls must not overlap, and retarget_update must not overlap calls on its tracker (in an
 *    engine: all on the main thread, update right after tracker_advance).
 *  - Sources and recorders (1.3) follow comocap_io.h: a source's push_* and wait calls may come
 *    from any thread; attach, drain, finish and the recorder from the tracker's owning thread.
 *  - Rigs and trackers are not internally synchronised (comocap.h). Give each tracker one owning
 *    thread - normally the engine's main thread - and make every tracker call there.
 *  - A network thread never touches a tracker. It pushes into the tracker's inbox
 *    (comocap_plugin_inbox_push_ranges), which is safe from any number of threads at once and
 *    concurrently with the owner's drain. Each frame the owner drains the inbox into the tracker,
 *    advances, and reads the estimates.
 *  - Order of teardown: stop and join the producer threads, destroy the inbox, then the tracker.
 */
#ifndef COMOCAP_PLUGIN_H_
#define COMOCAP_PLUGIN_H_

#include <comocap/comocap.h>
#include <comocap/comocap_sim.h>
#include <comocap/comocap_avatar.h>
#include <comocap/comocap_io.h>
#include <comocap/comocap_schedule.h>

#if defined(_WIN32)
#  define COMOCAP_PLUGIN_EXPORT __declspec(dllexport)
#else
/** Marks the plugin's one exported symbol. */
#  define COMOCAP_PLUGIN_EXPORT __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Table versions
 * ------------------------------------------------------------------------------------------- */

/** 1.0: every function of comocap.h and the inbox. */
#define COMOCAP_PLUGIN_API_VERSION_1_0 COMOCAP_MAKE_VERSION(1, 0, 0)
/** 1.1: 1.0 and every function of comocap_sim.h (the transceiver simulator). */
#define COMOCAP_PLUGIN_API_VERSION_1_1 COMOCAP_MAKE_VERSION(1, 1, 0)
/** 1.2: 1.1 and every function of comocap_avatar.h (avatars and retargeting). */
#define COMOCAP_PLUGIN_API_VERSION_1_2 COMOCAP_MAKE_VERSION(1, 2, 0)
/** 1.3: 1.2 and every function of comocap_io.h (sources, recorders, the wire format). */
#define COMOCAP_PLUGIN_API_VERSION_1_3 COMOCAP_MAKE_VERSION(1, 3, 0)
/** 1.4: 1.3 and every function of comocap_schedule.h (transmitter scheduling). */
#define COMOCAP_PLUGIN_API_VERSION_1_4 COMOCAP_MAKE_VERSION(1, 4, 0)
/** The newest table version this header describes: pass it to comocap_plugin_get_api. */
#define COMOCAP_PLUGIN_API_VERSION COMOCAP_PLUGIN_API_VERSION_1_4

/** The exported symbol's name, for dlsym / GetProcAddress. */
#define COMOCAP_PLUGIN_ENTRY_POINT_NAME "comocap_plugin_get_api"

/* ---------------------------------------------------------------------------------------------
 * The inbox: a bounded, lock-protected queue of range measurements in front of one tracker
 * ------------------------------------------------------------------------------------------- */

/** An inbox bound to one tracker. */
typedef struct comocap_plugin_inbox_T* comocap_plugin_inbox;

/** The type tag of comocap_plugin_inbox_config. */
#define COMOCAP_TYPE_PLUGIN_INBOX_CONFIG ((comocap_structure_type)500)
/** The type tag of comocap_plugin_inbox_stats. */
#define COMOCAP_TYPE_PLUGIN_INBOX_STATS ((comocap_structure_type)501)

/** Options of a plugin inbox (comocap_plugin_api::inbox_create). */
typedef struct comocap_plugin_inbox_config {
  comocap_structure_type type; /**< COMOCAP_TYPE_PLUGIN_INBOX_CONFIG */
  const void* next; /**< extension chain: NULL (no extension is defined yet) */
  /** Ranges the inbox holds between two drains; in [1, 16777216]. Size it for the frames the owner
   *  may miss (a 429-range-per-frame rig at 120 Hz and a 90 Hz engine: a few thousand), and no
   *  larger than the tracker's max_pending so that a full drain fits the tracker's queue. */
  uint32_t capacity;
} comocap_plugin_inbox_config;
/** Initialises a comocap_plugin_inbox_config: its type tag, next = NULL and the defaults. */
#define COMOCAP_PLUGIN_INBOX_CONFIG_INIT {COMOCAP_TYPE_PLUGIN_INBOX_CONFIG, NULL, 8192u}

/** Counters of a plugin inbox (comocap_plugin_api::inbox_get_stats). */
typedef struct comocap_plugin_inbox_stats {
  comocap_structure_type type; /**< COMOCAP_TYPE_PLUGIN_INBOX_STATS */
  void* next;                 /**< extension chain: NULL (no extension is defined yet) */
  uint64_t pushed;            /**< ranges accepted by push since creation */
  uint64_t dropped;           /**< ranges push refused as the inbox was full (perhaps retried) */
  uint64_t dropped_batches;   /**< push calls refused because the inbox was full */
  uint64_t delivered;         /**< ranges drain queued into the tracker */
  uint64_t refused;           /**< ranges the tracker refused at drain (invalid, late, its queue full) */
  comocap_result last_refusal;/**< the code of the latest tracker refusal, COMOCAP_SUCCESS if none */
  uint32_t queued;            /**< ranges waiting for the next drain */
  uint32_t capacity;          /**< the most ranges the inbox holds (its config's capacity) */
  uint32_t high_water;        /**< the most ranges ever waiting at once */
} comocap_plugin_inbox_stats;
/** Initialises a comocap_plugin_inbox_stats: its type tag, next = NULL and the defaults. */
#define COMOCAP_PLUGIN_INBOX_STATS_INIT \
  {COMOCAP_TYPE_PLUGIN_INBOX_STATS, NULL, 0u, 0u, 0u, 0u, 0u, COMOCAP_SUCCESS, 0u, 0u, 0u}

/** @struct comocap_plugin_api
 * @par The inbox functions
 * The inbox functions are reached through the table (members inbox_*). An inbox handle is checked
 * like every handle of comocap.h, without reading through it: a NULL, destroyed, forged or
 * other-type inbox gives HANDLE_INVALID (destroy: a no-op), and inbox_last_error says why. Their
 * contracts:
 *
 * inbox_create(tracker, config, out_inbox): on the tracker's owning thread. config NULL = defaults.
 *   All memory is allocated here (two buffers of capacity ranges). The inbox refers to the tracker:
 *   destroy the inbox first. Errors: INVALID_ARGUMENT, HANDLE_INVALID, STRUCTURE_TYPE,
 *   CONFIG_INVALID (capacity out of range), OUT_OF_MEMORY.
 *
 * inbox_destroy(inbox): on the owning thread, after every producer has stopped. NULL (or any
 *   invalid handle) is a no-op.
 *
 * inbox_push_ranges(inbox, ranges, count): ANY thread, concurrently with other pushes, drain and
 *   get_stats. Copies the batch (next pointers are not followed and are stored as NULL); never
 *   blocks beyond a short critical section, never allocates, never touches the tracker.
 *   Policy when full: the whole batch is refused with COMOCAP_ERROR_QUEUE_FULL, nothing of it is
 *   queued, and stats.dropped / stats.dropped_batches count it. The producer keeps its freshest
 *   data to retry or drops it; measurements already queued are never evicted, so what reaches the
 *   tracker is always in the order it was pushed. A batch larger than the capacity can never fit
 *   and is refused the same way. Other errors: HANDLE_INVALID, INVALID_ARGUMENT (ranges NULL with
 *   count > 0), STRUCTURE_TYPE (a wrong tag; the batch is refused and not counted as dropped).
 *   Only the tracker validates values, at drain. No message is kept for push errors (there is no
 *   thread-safe place for one): the code says it all.
 *
 * inbox_drain(inbox, out_delivered, out_refused): on the tracker's owning thread, typically once a
 *   frame just before tracker_advance. Moves every queued range into the tracker's pending queue
 *   (comocap_tracker_push_ranges), in push order. The critical section is a buffer swap, so
 *   producers are held up for O(1), not for the tracker's validation. When the tracker refuses
 *   the whole set, the ranges are offered one at a time, so one bad or late measurement costs only
 *   itself; refused ones are counted and the first one's message is kept (inbox_last_error).
 *   Returns COMOCAP_SUCCESS even when some were refused (read out_refused or the stats); the out
 *   pointers may be NULL. Errors: HANDLE_INVALID.
 *
 * inbox_get_stats(inbox, out_stats): any thread. Errors: HANDLE_INVALID, INVALID_ARGUMENT,
 *   STRUCTURE_TYPE.
 *
 * inbox_last_error(inbox): on the owning thread. The message of the first tracker refusal in the
 *   latest drain, "" when that drain refused nothing. Owned by the inbox, valid until the next
 *   drain or destroy.
 */

/* ---------------------------------------------------------------------------------------------
 * The table
 * ------------------------------------------------------------------------------------------- */

/** The versioned table of functions that comocap_plugin_get_api returns. */
typedef struct comocap_plugin_api {
  /** Bytes of this table that the plugin filled for the negotiated version. Never less than the
   *  1.0 table. Check with COMOCAP_PLUGIN_API_HAS before calling a member newer than 1.0. */
  uint32_t struct_size;
  /** The negotiated version: the requested major, min(requested minor, the plugin's minor). */
  uint32_t version;

  /** @name 1.0: comocap.h, versions and results */
  /** @{ */
  /** The comocap.h function of the same name with the comocap_ prefix (comocap_get_version,
   *  comocap_get_version_string, comocap_result_to_string): same arguments, results, contract. */
  uint32_t (*get_version)(void);
  const char* (*get_version_string)(void);
  const char* (*result_to_string)(comocap_result result);
  /** @} */

  /** @name 1.0: comocap.h, rigs */
  /** @{ */
  /** The comocap.h function of the same name with the comocap_ prefix (comocap_rig_create()
   *  and the other comocap_rig_* functions): same arguments, results and contract. */
  comocap_result (*rig_create)(comocap_rig* out_rig);
  void (*rig_destroy)(comocap_rig rig);
  comocap_result (*rig_add_user)(comocap_rig rig, const comocap_user_info* info);
  comocap_result (*rig_add_transceiver)(comocap_rig rig, const comocap_transceiver_info* info);
  comocap_result (*rig_load_json)(comocap_rig rig, const char* path);
  comocap_result (*rig_get_counts)(comocap_rig rig, uint32_t* out_users,
                                   uint32_t* out_body_transceivers,
                                   uint32_t* out_environment_transceivers);
  const char* (*rig_last_error)(comocap_rig rig);
  /** @} */

  /** @name 1.0: comocap.h, trackers */
  /** @{ */
  /** The comocap.h function of the same name with the comocap_ prefix (comocap_method_name(),
   *  comocap_tracker_create() and the other comocap_tracker_* functions): same arguments,
   *  results and contract. */
  const char* (*method_name)(comocap_method method);
  comocap_result (*method_from_name)(const char* name, comocap_method* out_method);
  comocap_result (*tracker_create)(comocap_rig rig, const comocap_tracker_config* config,
                                   comocap_tracker* out_tracker);
  void (*tracker_destroy)(comocap_tracker tracker);
  const char* (*tracker_last_error)(comocap_tracker tracker);
  comocap_result (*tracker_push_ranges)(comocap_tracker tracker,
                                        const comocap_range_measurement* ranges, uint32_t count);
  comocap_result (*tracker_push_fix)(comocap_tracker tracker, const comocap_position_fix* fix);
  comocap_result (*tracker_set_initial_state)(comocap_tracker tracker, uint32_t transceiver_id,
                                              const double position[3], const double velocity[3],
                                              double position_sigma, double velocity_sigma);
  comocap_result (*tracker_advance)(comocap_tracker tracker, double t);
  double (*tracker_time)(comocap_tracker tracker);
  comocap_result (*tracker_get_state)(comocap_tracker tracker, uint32_t transceiver_id,
                                      comocap_transceiver_state* out_state);
  comocap_result (*tracker_get_states)(comocap_tracker tracker, uint32_t capacity,
                                       uint32_t* out_count, comocap_transceiver_state* out_states);
  comocap_result (*tracker_get_relative)(comocap_tracker tracker, uint32_t a_id, uint32_t b_id,
                                         comocap_relative_position* out_relative);
  comocap_result (*tracker_get_diagnostics)(comocap_tracker tracker,
                                            comocap_step_diagnostics* out_diag);
  comocap_result (*tracker_get_user_status)(comocap_tracker tracker, uint32_t user_id,
                                            comocap_user_status* out_status);

  /** @} */

  /** @name 1.0: the plugin's inbox */
  /** @{ */
  /** An inbox function; the contract of each (push from any thread, drain on the tracker's owning
   *  thread) is under "The inbox functions" in this table's description. */
  comocap_result (*inbox_create)(comocap_tracker tracker, const comocap_plugin_inbox_config* config,
                                 comocap_plugin_inbox* out_inbox);
  void (*inbox_destroy)(comocap_plugin_inbox inbox);
  comocap_result (*inbox_push_ranges)(comocap_plugin_inbox inbox,
                                      const comocap_range_measurement* ranges, uint32_t count);
  comocap_result (*inbox_drain)(comocap_plugin_inbox inbox, uint32_t* out_delivered,
                                uint32_t* out_refused);
  comocap_result (*inbox_get_stats)(comocap_plugin_inbox inbox,
                                    comocap_plugin_inbox_stats* out_stats);
  const char* (*inbox_last_error)(comocap_plugin_inbox inbox);

  /** @} */

  /** @name 1.1: comocap_sim.h (contracts there; check COMOCAP_PLUGIN_API_HAS(api, sim_scenario_create_bvh)) */
  /** @{ */
  /** The comocap_sim.h function of the same name with the comocap_ prefix: same arguments, results,
   *  contract. */
  comocap_result (*sim_scenario_create_bvh)(const char* bvh_a, const char* bvh_b,
                                            const comocap_sim_options* options,
                                            comocap_sim_scenario* out_scenario, char* error_message,
                                            size_t error_capacity);
  comocap_result (*sim_scenario_create_csv)(const char* csv_path, const comocap_sim_options* options,
                                            comocap_sim_scenario* out_scenario, char* error_message,
                                            size_t error_capacity);
  void (*sim_scenario_destroy)(comocap_sim_scenario scenario);
  const char* (*sim_scenario_last_error)(comocap_sim_scenario scenario);
  comocap_result (*sim_scenario_get_info)(comocap_sim_scenario scenario, comocap_sim_info* out_info);
  comocap_result (*sim_scenario_create_rig)(comocap_sim_scenario scenario, comocap_rig* out_rig);
  comocap_result (*sim_scenario_step)(comocap_sim_scenario scenario, double* out_time);
  comocap_result (*sim_scenario_reset)(comocap_sim_scenario scenario);
  comocap_result (*sim_scenario_get_ranges)(comocap_sim_scenario scenario, uint32_t capacity,
                                            uint32_t* out_count, comocap_range_measurement* out_ranges);
  comocap_result (*sim_scenario_get_fixes)(comocap_sim_scenario scenario, uint32_t capacity,
                                           uint32_t* out_count, comocap_position_fix* out_fixes);
  comocap_result (*sim_scenario_get_truth)(comocap_sim_scenario scenario, uint32_t capacity,
                                           uint32_t* out_count, comocap_sim_truth* out_truth);
  comocap_result (*sim_scenario_get_joints)(comocap_sim_scenario scenario, uint32_t user_id,
                                            uint32_t capacity, uint32_t* out_count, double* out_xyz);
  const char* (*sim_scenario_joint_name)(comocap_sim_scenario scenario, uint32_t user_id,
                                         uint32_t index);

  /** @} */

  /** @name 1.2: comocap_avatar.h (contracts there; check COMOCAP_PLUGIN_API_HAS(api, retarget_update)) */
  /** @{ */
  /** The comocap_avatar.h function of the same name with the comocap_ prefix: same arguments, results,
   *  contract. */
  comocap_result (*avatar_create)(comocap_avatar* out_avatar);
  void (*avatar_destroy)(comocap_avatar avatar);
  const char* (*avatar_last_error)(comocap_avatar avatar);
  comocap_result (*avatar_load)(comocap_avatar avatar, const comocap_avatar_load_info* info);
  comocap_result (*avatar_get_nodes)(comocap_avatar avatar, uint32_t capacity, uint32_t* out_count,
                                     comocap_avatar_node_info* out_nodes);
  comocap_result (*avatar_get_bone_node)(comocap_avatar avatar, comocap_human_bone bone, int32_t* out_node);
  comocap_result (*avatar_get_skin_count)(comocap_avatar avatar, uint32_t* out_count);
  comocap_result (*avatar_get_skin_joints)(comocap_avatar avatar, uint32_t skin, uint32_t capacity,
                                           uint32_t* out_count, int32_t* out_nodes);
  comocap_result (*avatar_get_local_transforms)(comocap_avatar avatar, uint32_t capacity, uint32_t* out_count,
                                                float* out_rotations, float* out_translations);
  comocap_result (*avatar_get_world_matrices)(comocap_avatar avatar, uint32_t capacity, uint32_t* out_count,
                                              float* out_matrices);
  comocap_result (*avatar_get_skinning_matrices)(comocap_avatar avatar, uint32_t skin, uint32_t capacity,
                                                 uint32_t* out_count, float* out_matrices);
  comocap_result (*retarget_create)(comocap_tracker tracker, const comocap_retarget_config* config,
                                    comocap_retarget* out_retarget);
  void (*retarget_destroy)(comocap_retarget retarget);
  const char* (*retarget_last_error)(comocap_retarget retarget);
  comocap_result (*retarget_set_site)(comocap_retarget retarget, uint32_t transceiver_id,
                                      const comocap_retarget_site* site);
  comocap_result (*retarget_bind)(comocap_retarget retarget, comocap_avatar avatar, uint32_t user_id);
  comocap_result (*retarget_update)(comocap_retarget retarget);
  comocap_result (*retarget_get_joint_positions)(comocap_retarget retarget, uint32_t user_id,
                                                 double out_positions[COMOCAP_BONE_COUNT * 3]);

  /** @} */

  /** @name 1.3: comocap_io.h (contracts and threads there; check COMOCAP_PLUGIN_API_HAS(api, encode_ranges)) */
  /** @{ */
  /** The comocap_io.h function of the same name with the comocap_ prefix: same arguments, results,
   *  contract. */
  comocap_result (*source_create)(const char* url, const comocap_source_config* config,
                                  comocap_source* out_source);
  const char* (*io_last_create_error)(void);
  void (*source_destroy)(comocap_source source);
  const char* (*source_last_error)(comocap_source source);
  comocap_result (*source_get_local_port)(comocap_source source, uint16_t* out_port);
  comocap_result (*source_attach)(comocap_source source, comocap_tracker tracker);
  comocap_result (*source_drain)(comocap_source source, uint32_t max_records, uint32_t* out_applied);
  comocap_result (*source_finish)(comocap_source source, uint32_t* out_applied);
  comocap_result (*source_wait)(comocap_source source, double timeout_s, int32_t* out_ready);
  comocap_result (*source_push_datagram)(comocap_source source, const void* data, size_t size);
  comocap_result (*source_push_ranges)(comocap_source source, uint32_t sender, uint32_t sequence,
                                       const comocap_range_measurement* ranges, uint32_t count);
  comocap_result (*source_get_sender_stats)(comocap_source source, uint32_t capacity, uint32_t* out_count,
                                            comocap_sender_stats* out_stats);
  comocap_result (*source_get_totals)(comocap_source source, comocap_source_totals* out_totals);
  comocap_result (*source_get_rig)(comocap_source source, comocap_rig rig);
  comocap_result (*recorder_create)(const char* path, comocap_rig rig, const comocap_recorder_config* config,
                                    comocap_recorder* out_recorder);
  void (*recorder_destroy)(comocap_recorder recorder);
  const char* (*recorder_last_error)(comocap_recorder recorder);
  comocap_result (*recorder_write_ranges)(comocap_recorder recorder, const comocap_range_measurement* ranges,
                                          uint32_t count);
  comocap_result (*recorder_flush)(comocap_recorder recorder);
  comocap_result (*recorder_get_counts)(comocap_recorder recorder, uint64_t* out_chunks, uint64_t* out_records);
  comocap_result (*source_set_recorder)(comocap_source source, comocap_recorder recorder);
  comocap_result (*encode_ranges)(uint32_t sender, uint32_t sequence, const comocap_range_measurement* ranges,
                                  uint32_t count, void* buffer, size_t capacity, size_t* out_size);

  /** @} */

  /** @name 1.4: comocap_schedule.h (contracts and threads there; check COMOCAP_PLUGIN_API_HAS(api, scheduler_choose)) */
  /** @{ */
  /** The comocap_schedule.h function of the same name with the comocap_ prefix: same arguments,
   *  results, contract. */
  comocap_result (*scheduler_create)(comocap_tracker tracker, comocap_scheduler* out_scheduler);
  void (*scheduler_destroy)(comocap_scheduler scheduler);
  const char* (*scheduler_last_error)(comocap_scheduler scheduler);
  comocap_result (*scheduler_choose)(comocap_scheduler scheduler, const comocap_schedule_request* request,
                                     uint32_t capacity, uint32_t* out_count, uint32_t* out_ids,
                                     double* out_gains);

  /** @} */

  /* ---- 1.5 and later append here: one group per header, in the order they are published. ---- */
} comocap_plugin_api;

/** Whether a table covers a member (it was negotiated at a version that has it). */
#define COMOCAP_PLUGIN_API_HAS(api, member)                                         \
  ((api) != NULL && (size_t)(api)->struct_size >= offsetof(comocap_plugin_api, member) + \
                                                      sizeof((api)->member))

/** The size of the 1.0 table: every plugin of major 1 fills at least this much. */
#define COMOCAP_PLUGIN_API_SIZE_1_0 \
  (offsetof(comocap_plugin_api, inbox_last_error) + sizeof(void (*)(void)))

/** The size of the 1.1 table: 1.0 and the comocap_sim.h group. */
#define COMOCAP_PLUGIN_API_SIZE_1_1 \
  (offsetof(comocap_plugin_api, sim_scenario_joint_name) + sizeof(void (*)(void)))

/** The size of the 1.2 table: 1.1 and the comocap_avatar.h group. */
#define COMOCAP_PLUGIN_API_SIZE_1_2 \
  (offsetof(comocap_plugin_api, retarget_get_joint_positions) + sizeof(void (*)(void)))

/** The size of the 1.3 table: 1.2 and the comocap_io.h group. */
#define COMOCAP_PLUGIN_API_SIZE_1_3 \
  (offsetof(comocap_plugin_api, encode_ranges) + sizeof(void (*)(void)))

/** The size of the 1.4 table: 1.3 and the comocap_schedule.h group. */
#define COMOCAP_PLUGIN_API_SIZE_1_4 \
  (offsetof(comocap_plugin_api, scheduler_choose) + sizeof(void (*)(void)))

/** The entry point's type, for the pointer dlsym returns. */
typedef comocap_result (*comocap_plugin_get_api_fn)(uint32_t requested_version,
                                                    const comocap_plugin_api** out_api);

/** The one exported function. Any thread.
 *  requested_version: the table version the host was compiled against (COMOCAP_PLUGIN_API_VERSION);
 *  its patch is ignored. On success *out_api points at a static table whose version and
 *  struct_size state what was negotiated. On failure *out_api is set to NULL (when out_api is not
 *  NULL). Errors: INVALID_ARGUMENT (out_api NULL), VERSION_UNSUPPORTED (another major). */
COMOCAP_PLUGIN_EXPORT comocap_result comocap_plugin_get_api(uint32_t requested_version,
                                                            const comocap_plugin_api** out_api);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* COMOCAP_PLUGIN_H_ */
