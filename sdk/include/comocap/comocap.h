/**
 * @file comocap.h
 * The public C API of the COMOCAP SDK (cooperative motion capture).
 *
 * This header set (comocap.h and the comocap_*.h files it includes) is the contract: a function or
 * type that is not declared here is not a published API and may change at any time.
 *
 * Conventions, in force for every call unless its own comment says otherwise:
 *  - Units: metres, seconds, radians. The room frame is right-handed and Y up (as glTF).
 *  - Results: every fallible call returns a comocap_result; success codes are >= 0, errors < 0
 *    (COMOCAP_SUCCEEDED / COMOCAP_FAILED). comocap_result_to_string() names a code. Objects keep a
 *    last-error message with the details (comocap_tracker_last_error() and friends).
 *  - Failed calls change nothing: a rejected measurement, a bad argument or a too-small array
 *    leaves the object's estimates exactly as they were.
 *  - Handles are opaque values, not addresses: never dereference or compare them with pointers
 *    other than NULL. Every create has a destroy; destroying NULL is a no-op. Every call checks
 *    its handles without reading through them: a NULL, destroyed, forged or other-type handle
 *    gives COMOCAP_ERROR_HANDLE_INVALID (the *_last_error call of that handle type says which),
 *    a destroyed one stays invalid for good (its value is never handed out again while it could
 *    be confused with a live one), and destroying it again is a harmless no-op. The check is
 *    O(1), lock-free and allocates nothing. At most 65,536 handles are live at once (per library:
 *    libcomocap, libcomocap_render and the engine plugin count separately); a create past that
 *    gives COMOCAP_ERROR_OUT_OF_MEMORY. The handle table is thread-safe: handles may be created,
 *    checked and destroyed on several threads at once (each call's own thread rules still hold),
 *    but a handle must not be destroyed while another call on it runs.
 *  - Structs passed in or out begin with a structure type tag and a next pointer (for extensions;
 *    set next to NULL). A wrong tag gives COMOCAP_ERROR_STRUCTURE_TYPE. Use the *_INIT macros.
 *  - Arrays out use the two-call idiom: pass capacity 0 to learn the count, then call again with
 *    an array of at least that capacity; a smaller non-zero capacity gives
 *    COMOCAP_ERROR_SIZE_INSUFFICIENT and writes the required count.
 *  - Ownership: the caller owns every buffer it passes; the SDK copies what it keeps. Strings the
 *    SDK returns are owned by the SDK; their lifetime is stated per call.
 *  - Threads: a handle is not internally synchronised. Calls on one handle must not overlap
 *    (serialise them, e.g. call from one thread). Distinct handles may be used from distinct
 *    threads at once. Functions that take no handle are safe from any thread.
 *  - No C++ exception ever crosses this boundary.
 */
#ifndef COMOCAP_H_
#define COMOCAP_H_

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#  if defined(COMOCAP_BUILDING_LIBRARY)
#    define COMOCAP_API __declspec(dllexport)
#  else
#    define COMOCAP_API __declspec(dllimport)
#  endif
#else
/** Marks a function exported by the shared library. */
#  define COMOCAP_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Versions
 * ------------------------------------------------------------------------------------------- */

/** Packs a version: 10 bits major, 10 bits minor, 12 bits patch. */
#define COMOCAP_MAKE_VERSION(major, minor, patch) \
  ((((uint32_t)(major)) << 22) | (((uint32_t)(minor)) << 12) | ((uint32_t)(patch)))
/** The major of a packed version. */
#define COMOCAP_VERSION_MAJOR(v) (((uint32_t)(v) >> 22) & 0x3FFu)
/** The minor of a packed version. */
#define COMOCAP_VERSION_MINOR(v) (((uint32_t)(v) >> 12) & 0x3FFu)
/** The patch of a packed version. */
#define COMOCAP_VERSION_PATCH(v) ((uint32_t)(v)&0xFFFu)

/** The version of the headers you compile against: the one place the version is stated (CMake
 *  reads it for project(VERSION), the packages and the SONAME; tests/version checks the docs). */
#define COMOCAP_HEADER_VERSION COMOCAP_MAKE_VERSION(0, 1, 0)

/** The version of the library at run time. Compare its major with the header's: they must match.
 *  Any thread. */
COMOCAP_API uint32_t comocap_get_version(void);

/** The library version as text, "major.minor.patch" of comocap_get_version(), static storage. Any
 *  thread. */
COMOCAP_API const char* comocap_get_version_string(void);

/* ---------------------------------------------------------------------------------------------
 * Results
 * ------------------------------------------------------------------------------------------- */

/** The outcome of a call: success codes >= 0, errors < 0. */
typedef enum comocap_result {
  COMOCAP_SUCCESS = 0,
  /** The call worked but there is nothing yet (e.g. a transceiver not initialised). */
  COMOCAP_NOT_READY = 1,
  /** A read reached the end of its source (recording, stream). */
  COMOCAP_END_OF_STREAM = 2,
  /** A prediction (comocap_tracker_locate) further than COMOCAP_LOCATE_HORIZON past the tracker's
   *  time: valid, but extrapolated beyond what the motion model was made for. */
  COMOCAP_EXTRAPOLATED = 3,

  /* generic */
  COMOCAP_ERROR_INVALID_ARGUMENT = -1,   /**< a NULL pointer or an argument out of its domain */
  COMOCAP_ERROR_HANDLE_INVALID = -2,     /**< a NULL, destroyed, forged or other-type handle */
  COMOCAP_ERROR_STRUCTURE_TYPE = -3,     /**< a struct's type tag is not the one expected */
  COMOCAP_ERROR_SIZE_INSUFFICIENT = -4,  /**< an output array is too small */
  COMOCAP_ERROR_OUT_OF_MEMORY = -5,
  COMOCAP_ERROR_RUNTIME_FAILURE = -6,    /**< an internal failure; the message says what */
  COMOCAP_ERROR_VERSION_UNSUPPORTED = -7,/**< an API/format version this library cannot serve */
  COMOCAP_ERROR_CALL_ORDER = -8,         /**< the call is not valid in the object's state */

  /* measurements and rigs */
  COMOCAP_ERROR_NOT_FINITE = -20,         /**< NaN or infinity in a value */
  COMOCAP_ERROR_RANGE_INVALID = -21,      /**< a negative range or one beyond the configured maximum */
  COMOCAP_ERROR_SIGMA_INVALID = -22,      /**< a zero, negative or absurd standard deviation */
  COMOCAP_ERROR_UNKNOWN_ID = -23,         /**< a transceiver or user id that the rig does not have */
  COMOCAP_ERROR_SELF_PAIR = -24,          /**< a measurement from a transceiver to itself */
  COMOCAP_ERROR_TIME_BACKWARDS = -25,     /**< a timestamp older than the tracker's time minus its tolerance */
  COMOCAP_ERROR_DUPLICATE_ID = -26,       /**< two transceivers or users with one id */
  COMOCAP_ERROR_NO_ENVIRONMENT = -27,     /**< a rig without any environment transceiver */
  COMOCAP_ERROR_ENVIRONMENT_PAIR = -28,   /**< a range between two fixed environment transceivers */
  COMOCAP_ERROR_QUEUE_FULL = -29,         /**< more pending measurements than the configured capacity */
  COMOCAP_ERROR_COVARIANCE_INVALID = -30, /**< a covariance that is not symmetric positive definite */
  COMOCAP_ERROR_RIG_INVALID = -31,        /**< a rig that cannot be tracked; the message says why */
  COMOCAP_ERROR_CONFIG_INVALID = -32,     /**< a config value out of its domain */
  COMOCAP_ERROR_NOT_BODY_TRANSCEIVER = -33, /**< a call that needs a body-worn transceiver got an environment one */

  /* files, streams and parsing (simulation inputs, recordings, datagrams) */
  COMOCAP_ERROR_FILE_IO = -40,            /**< a file could not be opened, read or written */
  COMOCAP_ERROR_PARSE = -41,              /**< malformed text or binary input; the message names file, line/offset */
  COMOCAP_ERROR_FORMAT_MAGIC = -42,       /**< not a comocap stream or recording */
  COMOCAP_ERROR_FORMAT_VERSION = -43,     /**< a wire/recording format version this library cannot read */
  COMOCAP_ERROR_CHECKSUM = -44,           /**< a CRC32 mismatch */
  COMOCAP_ERROR_TRUNCATED = -45,          /**< input ended inside a record or chunk */
  COMOCAP_ERROR_NETWORK = -46,            /**< a socket could not be opened, bound or used */
  COMOCAP_ERROR_ADDRESS = -47,            /**< an address or URL that cannot be parsed or resolved */

  /* avatars and retargeting */
  COMOCAP_ERROR_AVATAR_LOAD = -60,        /**< a glTF/VRM file that cannot be loaded */
  COMOCAP_ERROR_AVATAR_NO_SKIN = -61,     /**< an avatar that has neither a skin nor a humanoid map */
  COMOCAP_ERROR_BONE_UNMAPPED = -62,      /**< a required humanoid bone could not be mapped; the message names it */
  COMOCAP_ERROR_BONE_MAP = -63,           /**< a bone map that names nodes the avatar does not have */
  COMOCAP_ERROR_NOT_CALIBRATED = -64,     /**< retargeting asked for before its calibration finished */

  /* rendering */
  COMOCAP_ERROR_GL_CONTEXT = -80,         /**< no display, no OSMesa, or no usable GL version */
  COMOCAP_ERROR_SHADER = -81,             /**< a shader failed to compile or link; the log is in the message */
  COMOCAP_ERROR_IMAGE = -82,              /**< a texture or image that cannot be decoded or written */

  COMOCAP_RESULT_MAX_ENUM = 0x7FFFFFFF
} comocap_result;

/** Whether a comocap_result is a success (>= 0). */
#define COMOCAP_SUCCEEDED(r) ((r) >= 0)
/** Whether a comocap_result is an error (< 0). */
#define COMOCAP_FAILED(r) ((r) < 0)

/** The enumerant's name, e.g. "COMOCAP_ERROR_SIGMA_INVALID"; "COMOCAP_RESULT_UNKNOWN" for others.
 *  Static storage. Any thread. */
COMOCAP_API const char* comocap_result_to_string(comocap_result result);

/* ---------------------------------------------------------------------------------------------
 * Structure type tags
 * ------------------------------------------------------------------------------------------- */

/** The type tag that begins every struct passed in or out: one enum for every header, one range
 *  of values per header (1-99 the tracker: comocap.h and comocap_schedule.h; 100-199
 *  comocap_sim.h; 200-299 comocap_io.h; 300-399 comocap_avatar.h; 400-499 comocap_render.h;
 *  500-599 comocap_plugin.h). Values are never reused. */
typedef enum comocap_structure_type {
  COMOCAP_TYPE_UNKNOWN = 0,
  COMOCAP_TYPE_RIG_USER_INFO = 1,             /**< comocap_user_info */
  COMOCAP_TYPE_RIG_TRANSCEIVER_INFO = 2,      /**< comocap_transceiver_info */
  COMOCAP_TYPE_TRACKER_CONFIG = 3,            /**< comocap_tracker_config */
  COMOCAP_TYPE_RANGE_MEASUREMENT = 4,         /**< comocap_range_measurement */
  COMOCAP_TYPE_POSITION_FIX = 5,              /**< comocap_position_fix */
  COMOCAP_TYPE_TRANSCEIVER_STATE = 6,         /**< comocap_transceiver_state */
  COMOCAP_TYPE_RELATIVE_POSITION = 7,         /**< comocap_relative_position */
  COMOCAP_TYPE_STEP_DIAGNOSTICS = 8,          /**< comocap_step_diagnostics */
  COMOCAP_TYPE_USER_STATUS = 9,               /**< comocap_user_status */
  COMOCAP_TYPE_SCHEDULE_INFO = 10,            /**< comocap_schedule_info (comocap_schedule.h) */
  COMOCAP_TYPE_SIM_CONFIG = 100,              /**< comocap_sim_config (comocap_sim.h) */
  COMOCAP_TYPE_SIM_INFO = 101,                /**< comocap_sim_info */
  COMOCAP_TYPE_SIM_TRUTH = 102,               /**< comocap_sim_truth */
  COMOCAP_TYPE_SOURCE_CONFIG = 200,           /**< comocap_source_config (comocap_io.h) */
  COMOCAP_TYPE_SENDER_STATS = 201,            /**< comocap_sender_stats */
  COMOCAP_TYPE_SOURCE_TOTALS = 202,           /**< comocap_source_totals */
  COMOCAP_TYPE_RECORDER_CONFIG = 203,         /**< comocap_recorder_config */
  COMOCAP_TYPE_AVATAR_LOAD_INFO = 300,        /**< comocap_avatar_load_info (comocap_avatar.h) */
  COMOCAP_TYPE_AVATAR_NODE_INFO = 301,        /**< comocap_avatar_node_info */
  COMOCAP_TYPE_RETARGET_CONFIG = 302,         /**< comocap_retarget_config */
  COMOCAP_TYPE_RETARGET_SITE = 303,           /**< comocap_retarget_site */
  COMOCAP_TYPE_RENDERER_CONFIG = 400,         /**< comocap_renderer_config (comocap_render.h) */
  COMOCAP_TYPE_RENDER_AVATAR_INFO = 401,      /**< comocap_render_avatar_info */
  COMOCAP_TYPE_RENDER_FRAME_INFO = 402,       /**< comocap_render_frame_info */
  COMOCAP_TYPE_PLUGIN_INBOX_CONFIG = 500,     /**< comocap_plugin_inbox_config (comocap_plugin.h) */
  COMOCAP_TYPE_PLUGIN_INBOX_STATS = 501,      /**< comocap_plugin_inbox_stats */
  COMOCAP_TYPE_MAX_ENUM = 0x7FFFFFFF
} comocap_structure_type;

/** The enumerant's name, e.g. "COMOCAP_TYPE_RANGE_MEASUREMENT"; "COMOCAP_TYPE_UNKNOWN" for a value
 *  no header defines. Static storage. Any thread. */
COMOCAP_API const char* comocap_structure_type_to_string(comocap_structure_type type);

/* ---------------------------------------------------------------------------------------------
 * Booleans, flags and the thread's last message
 * ------------------------------------------------------------------------------------------- */

/** A boolean in a struct or an argument: COMOCAP_FALSE (0) or COMOCAP_TRUE (1); any non-zero value
 *  passed in counts as true. 32 bits wide, so that structs keep their alignment in every language. */
typedef int32_t comocap_bool32;
/** comocap_bool32 false. */
#define COMOCAP_FALSE 0
/** comocap_bool32 true. */
#define COMOCAP_TRUE 1

/** Bits of COMOCAP_RANGE_FLAG_* (comocap_range_measurement::flags). */
typedef uint32_t comocap_range_flags;
/** Bits of COMOCAP_STATUS_* (comocap_user_status::flags). */
typedef uint32_t comocap_status_flags;

/** The details of the latest failed call made on this thread that has no handle to keep a
 *  message: every create (comocap_rig_create, comocap_tracker_create, comocap_sim_scenario_create_*,
 *  comocap_source_create, comocap_recorder_create, comocap_retarget_create,
 *  comocap_scheduler_create, comocap_avatar_create, comocap_renderer_create) and every call that
 *  takes no handle (comocap_method_from_name, comocap_encode_ranges, comocap_render_write_png).
 *  "" after such a call succeeds. This is the one way a creation failure is reported: the create
 *  returns its code, leaves *out NULL and writes the reason here. Calls on a handle keep their
 *  message on the handle (the *_last_error call of its type). Per thread (thread-local storage),
 *  shared by libcomocap and libcomocap_render; valid until the next such call on this thread.
 *  Any thread. */
COMOCAP_API const char* comocap_thread_last_error(void);

/* ---------------------------------------------------------------------------------------------
 * Rig: who wears which transceiver, and which transceivers stand fixed in the room
 * ------------------------------------------------------------------------------------------- */

/** A rig under construction or finished. Build it, then create trackers from it; a tracker copies
 *  what it needs, so the rig may be destroyed afterwards. */
typedef struct comocap_rig_T* comocap_rig;

/** Identifies the environment (the room) where a user id is expected. */
#define COMOCAP_ENVIRONMENT_USER UINT32_MAX

/** One user (a person) of a rig. */
typedef struct comocap_user_info {
  comocap_structure_type type; /**< COMOCAP_TYPE_RIG_USER_INFO */
  const void* next;            /**< extension chain: NULL (no extension is defined yet) */
  uint32_t user_id;            /**< unique among users; not COMOCAP_ENVIRONMENT_USER */
  const char* name;            /**< copied; may be NULL */
} comocap_user_info;
/** Initialises a comocap_user_info: its type tag, next = NULL and the defaults. */
#define COMOCAP_USER_INFO_INIT {COMOCAP_TYPE_RIG_USER_INFO, NULL, 0u, NULL}

/** One transceiver of a rig: worn by a user, or fixed in the room at a surveyed position. */
typedef struct comocap_transceiver_info {
  comocap_structure_type type; /**< COMOCAP_TYPE_RIG_TRANSCEIVER_INFO */
  const void* next;            /**< extension chain: NULL (no extension is defined yet) */
  uint32_t transceiver_id;     /**< unique over the whole rig */
  uint32_t user_id;            /**< the wearer, or COMOCAP_ENVIRONMENT_USER for a fixed one */
  const char* name;            /**< copied; may be NULL */
  double position[3];          /**< environment only: the surveyed position in the room frame */
  double position_sigma;       /**< environment only: std. dev. of each coordinate, 0 = exact */
} comocap_transceiver_info;
/** Initialises a comocap_transceiver_info: its type tag, next = NULL and the defaults. */
#define COMOCAP_TRANSCEIVER_INFO_INIT \
  {COMOCAP_TYPE_RIG_TRANSCEIVER_INFO, NULL, 0u, 0u, NULL, {0.0, 0.0, 0.0}, 0.0}

/** Creates an empty rig. *out_rig receives the handle. Any thread. */
COMOCAP_API comocap_result comocap_rig_create(comocap_rig* out_rig);
/** Destroys a rig; NULL (or any handle that is not a live rig) is a no-op. Trackers made from it
 *  are unaffected. */
COMOCAP_API void comocap_rig_destroy(comocap_rig rig);
/** Adds a user. COMOCAP_ERROR_DUPLICATE_ID when the id exists. */
COMOCAP_API comocap_result comocap_rig_add_user(comocap_rig rig, const comocap_user_info* info);
/** Adds a transceiver worn by an added user or fixed in the environment.
 *  Errors: DUPLICATE_ID, UNKNOWN_ID (no such user), NOT_FINITE, SIGMA_INVALID. */
COMOCAP_API comocap_result comocap_rig_add_transceiver(comocap_rig rig,
                                                       const comocap_transceiver_info* info);
/** Loads users and transceivers from a JSON rig file (format in docs/rig-format.md) into an empty
 *  rig. Errors: FILE_IO, PARSE (the message names the problem), and those of the add calls. */
COMOCAP_API comocap_result comocap_rig_load_json(comocap_rig rig, const char* path);
/** Counts. Any NULL output pointer is skipped. */
COMOCAP_API comocap_result comocap_rig_get_counts(comocap_rig rig, uint32_t* out_users,
                                                  uint32_t* out_body_transceivers,
                                                  uint32_t* out_environment_transceivers);
/** The details of the last failed call on this rig. Valid until the next call on the rig. */
COMOCAP_API const char* comocap_rig_last_error(comocap_rig rig);

/* ---------------------------------------------------------------------------------------------
 * Tracker: the cooperative extended Kalman filter
 * ------------------------------------------------------------------------------------------- */

/** A tracker: the cooperative filter over one rig. Not internally synchronised. */
typedef struct comocap_tracker_T* comocap_tracker;

/** The estimation method of a tracker. */
typedef enum comocap_method {
  /** The paper's COMOCAP EKF: environment, intra-user and inter-user ranges; per step a target
   *  user in turn, target-reference cross-covariances kept, reference-reference ones dropped. */
  COMOCAP_METHOD_COMOCAP = 0,
  /** COMOCAP with measurement selection (paper section 3.3): per target user only the top
   *  selection_fraction of candidates by H P H^T / R are used. */
  COMOCAP_METHOD_MS_COMOCAP = 1,
  /** The conventional EKF: environment ranges (and position fixes) only. */
  COMOCAP_METHOD_ENV_ONLY = 2,
  /** One EKF over every user with every cross-covariance: the exact reference. */
  COMOCAP_METHOD_JOINT = 3,
  COMOCAP_METHOD_MAX_ENUM = 0x7FFFFFFF
} comocap_method;

/** How comocap, ms-comocap and env-only keep their covariance (joint always keeps all of it). */
typedef enum comocap_structure {
  /** Each user has its own EKF (6 x transceivers states, its own covariance); other users enter a
   *  user's update through their estimate, their covariance folded into the range noise. All
   *  ranges of one step are linearised at the prediction and applied together in a square-root
   *  information update. Work per range does not grow with the number of users. The default. */
  COMOCAP_STRUCTURE_DECOUPLED = 0,
  /** The paper's aggregate: target-reference cross-covariances kept, reference-reference ones
   *  dropped, one scalar (rank-one) update per range in arrival order. Work per range grows with
   *  the number of users. */
  COMOCAP_STRUCTURE_AGGREGATE = 1,
  COMOCAP_STRUCTURE_MAX_ENUM = 0x7FFFFFFF
} comocap_structure;

/** Tracker options (comocap_tracker_create); start from COMOCAP_TRACKER_CONFIG_INIT. */
typedef struct comocap_tracker_config {
  comocap_structure_type type; /**< COMOCAP_TYPE_TRACKER_CONFIG */
  const void* next;            /**< extension chain: NULL (no extension is defined yet) */
  comocap_method method;       /**< the estimation method */
  double process_noise_q;      /**< PV model spectral density q (m^2/s^3), eqs 7-9; > 0 */
  double default_range_sigma;  /**< for ranges flagged COMOCAP_RANGE_FLAG_DEFAULT_SIGMA (m); > 0 */
  double gate_chi2;            /**< innovation gate on NIS (1 dof); 0 disables gating */
  double selection_fraction;   /**< ms-comocap: fraction of candidates kept, in (0, 1] */
  double max_range;            /**< ranges above this are refused (m) */
  double time_tolerance;       /**< how far before the tracker's time a measurement may lie (s) */
  double group_window;         /**< measurements within this window share one prediction (s); 0 = exact times */
  uint32_t max_pending;        /**< capacity of the pending-measurement queue */
  double initial_position_sigma; /**< auto-initialisation: std. dev. given to a multilaterated position (m) */
  double initial_velocity_sigma; /**< std. dev. of the initial velocity (m/s) */
  comocap_structure structure;   /**< covariance structure of comocap, ms-comocap and env-only */
  uint32_t threads;              /**< worker threads for per-user updates (decoupled); 0 or 1 = none.
                                      Results do not depend on the count. */
  uint32_t max_reference_users;  /**< ms-comocap, decoupled: per target, inter-user ranges only to
                                      this many nearest other users (0 = all) */
} comocap_tracker_config;

/** Defaults: comocap, q = 10, sigma 2 mm, gate 16 (4 sigma), fraction 2/3, max range 100 m,
 *  tolerance 0.05 s, group window 0 (exact), 65536 pending, init sigma 0.05 m / 0.5 m/s,
 *  decoupled structure, no worker threads, ms-comocap with the 3 nearest reference users. */
#define COMOCAP_TRACKER_CONFIG_INIT                                                       \
  {COMOCAP_TYPE_TRACKER_CONFIG, NULL, COMOCAP_METHOD_COMOCAP, 10.0, 0.002, 16.0, 2.0 / 3.0, \
   100.0, 0.05, 0.0, 65536u, 0.05, 0.5, COMOCAP_STRUCTURE_DECOUPLED, 0u, 3u}

/** The method's name ("comocap", "ms-comocap", "env-only", "joint"), static. Any thread. */
COMOCAP_API const char* comocap_method_name(comocap_method method);
/** Parses a method name. COMOCAP_ERROR_INVALID_ARGUMENT for an unknown name. Any thread. */
COMOCAP_API comocap_result comocap_method_from_name(const char* name, comocap_method* out_method);

/** Creates a tracker for a rig. config may be NULL for the defaults. The rig is copied.
 *  Errors: NO_ENVIRONMENT, RIG_INVALID, CONFIG_INVALID, STRUCTURE_TYPE, OUT_OF_MEMORY.
 *  All memory the tracker needs while running is allocated here. Any thread. */
COMOCAP_API comocap_result comocap_tracker_create(comocap_rig rig,
                                                  const comocap_tracker_config* config,
                                                  comocap_tracker* out_tracker);
/** Destroys a tracker; NULL (or any handle that is not a live tracker) is a no-op. */
COMOCAP_API void comocap_tracker_destroy(comocap_tracker tracker);
/** The details of the last failed call on this tracker, or "" after a success. Owned by the
 *  tracker, valid until the next call on it. */
COMOCAP_API const char* comocap_tracker_last_error(comocap_tracker tracker);

/** Flags on a range measurement. */
#define COMOCAP_RANGE_FLAG_NLOS_SUSPECTED 0x1u /**< the sender suspects a non-line-of-sight path */
#define COMOCAP_RANGE_FLAG_DEFAULT_SIGMA 0x2u  /**< ignore sigma, use config.default_range_sigma */

/** One range between two transceivers, at least one of them worn by a user. */
typedef struct comocap_range_measurement {
  comocap_structure_type type; /**< COMOCAP_TYPE_RANGE_MEASUREMENT */
  const void* next;            /**< extension chain: NULL (no extension is defined yet) */
  double time;                 /**< when the range was measured (s, tracker clock) */
  uint32_t from_id;            /**< transceiver ids: at least one worn by a user */
  uint32_t to_id;              /**< the other end of the range */
  double range;                /**< m, >= 0 and <= config.max_range */
  double sigma;                /**< m, in [1e-6, 10]; ignored with COMOCAP_RANGE_FLAG_DEFAULT_SIGMA */
  comocap_range_flags flags;   /**< COMOCAP_RANGE_FLAG_* */
} comocap_range_measurement;
/** Initialises a comocap_range_measurement: its type tag, next = NULL and the defaults. */
#define COMOCAP_RANGE_MEASUREMENT_INIT \
  {COMOCAP_TYPE_RANGE_MEASUREMENT, NULL, 0.0, 0u, 0u, 0.0, 0.0, 0u}

/** An absolute position of one body transceiver with its covariance (e.g. from a headset). */
typedef struct comocap_position_fix {
  comocap_structure_type type; /**< COMOCAP_TYPE_POSITION_FIX */
  const void* next;            /**< extension chain: NULL (no extension is defined yet) */
  double time;                 /**< when the position was measured (s, tracker clock) */
  uint32_t transceiver_id;     /**< a body-worn transceiver, e.g. the one on a tracked headset */
  double position[3];          /**< room frame (m) */
  double covariance[9];        /**< row-major 3x3, symmetric positive definite (m^2) */
} comocap_position_fix;
/** Initialises a comocap_position_fix: its type tag, next = NULL and the defaults. */
#define COMOCAP_POSITION_FIX_INIT \
  {COMOCAP_TYPE_POSITION_FIX, NULL, 0.0, 0u, {0, 0, 0}, {0, 0, 0, 0, 0, 0, 0, 0, 0}}

/** Queues range measurements for the next advance. Validates each; on the first invalid one
 *  returns its code and queues none of the batch. Does not run the filter.
 *  Errors: NOT_FINITE, RANGE_INVALID, SIGMA_INVALID, UNKNOWN_ID, SELF_PAIR, ENVIRONMENT_PAIR,
 *  TIME_BACKWARDS, QUEUE_FULL, STRUCTURE_TYPE. */
COMOCAP_API comocap_result comocap_tracker_push_ranges(comocap_tracker tracker,
                                                       const comocap_range_measurement* ranges,
                                                       uint32_t count);
/** Queues a position fix. Errors: NOT_FINITE, COVARIANCE_INVALID, UNKNOWN_ID,
 *  NOT_BODY_TRANSCEIVER, TIME_BACKWARDS, QUEUE_FULL, STRUCTURE_TYPE. */
COMOCAP_API comocap_result comocap_tracker_push_fix(comocap_tracker tracker,
                                                    const comocap_position_fix* fix);

/** Gives a body transceiver's starting position (and velocity, may be NULL = 0) before the first
 *  advance, instead of multilateration. position_sigma/velocity_sigma <= 0 use the config's. */
COMOCAP_API comocap_result comocap_tracker_set_initial_state(comocap_tracker tracker,
                                                             uint32_t transceiver_id,
                                                             const double position[3],
                                                             const double velocity[3],
                                                             double position_sigma,
                                                             double velocity_sigma);

/** Runs the filter over every queued measurement with time <= t, in time order, and predicts the
 *  state to t. Transceivers without a start are initialised by multilateration from ranges to
 *  known points as soon as those suffice. Errors: TIME_BACKWARDS (t before the tracker's time). */
COMOCAP_API comocap_result comocap_tracker_advance(comocap_tracker tracker, double t);

/** The tracker's current time (s), NaN before the first advance. */
COMOCAP_API double comocap_tracker_time(comocap_tracker tracker);

/** One transceiver's estimate at the tracker's time. */
typedef struct comocap_transceiver_state {
  comocap_structure_type type; /**< COMOCAP_TYPE_TRANSCEIVER_STATE */
  void* next; /**< extension chain: NULL (no extension is defined yet) */
  uint32_t transceiver_id;     /**< the transceiver */
  uint32_t user_id;            /**< its wearer, or COMOCAP_ENVIRONMENT_USER */
  comocap_bool32 initialised;  /**< COMOCAP_FALSE until the filter has a position for it */
  double position[3];          /**< room frame (m) */
  double velocity[3];          /**< room frame (m/s) */
  double position_covariance[9]; /**< row-major 3x3 (m^2). While the user's group is flagged
                                   *  COMOCAP_STATUS_ROTATION_UNOBSERVABLE or _TRANSLATION_UNOBSERVABLE,
                                   *  it includes the uncertainty the motion model adds along the
                                   *  unobserved rigid modes since they were lost (docs/filter.md,
                                   *  "held modes"): metres, after a few seconds without anchors. */
} comocap_transceiver_state;
/** Initialises a comocap_transceiver_state: its type tag, next = NULL and the defaults. */
#define COMOCAP_TRANSCEIVER_STATE_INIT \
  {COMOCAP_TYPE_TRANSCEIVER_STATE, NULL, 0u, 0u, 0, {0, 0, 0}, {0, 0, 0}, {0, 0, 0, 0, 0, 0, 0, 0, 0}}

/** One transceiver's estimate at the tracker's time. COMOCAP_NOT_READY (with initialised = 0)
 *  before it has one. Environment transceivers report their fixed position. */
COMOCAP_API comocap_result comocap_tracker_get_state(comocap_tracker tracker,
                                                     uint32_t transceiver_id,
                                                     comocap_transceiver_state* out_state);
/** Every body transceiver's estimate, in rig order (two-call idiom). Each element's type must be
 *  COMOCAP_TYPE_TRANSCEIVER_STATE. */
COMOCAP_API comocap_result comocap_tracker_get_states(comocap_tracker tracker, uint32_t capacity,
                                                      uint32_t* out_count,
                                                      comocap_transceiver_state* out_states);

/** The vector between two transceivers and its covariance (comocap_tracker_get_relative). */
typedef struct comocap_relative_position {
  comocap_structure_type type; /**< COMOCAP_TYPE_RELATIVE_POSITION */
  void* next;                  /**< extension chain: NULL (no extension is defined yet) */
  double offset[3];            /**< position(b) - position(a), room frame */
  double covariance[9];        /**< Cov(b) + Cov(a) - Cov(a,b) - Cov(b,a), with the cross terms the method keeps */
} comocap_relative_position;
/** Initialises a comocap_relative_position: its type tag, next = NULL and the defaults. */
#define COMOCAP_RELATIVE_POSITION_INIT \
  {COMOCAP_TYPE_RELATIVE_POSITION, NULL, {0, 0, 0}, {0, 0, 0, 0, 0, 0, 0, 0, 0}}

/** The vector from transceiver a to b with its covariance (any two, same or different users, or an
 *  environment one). COMOCAP_NOT_READY if either is not initialised. */
COMOCAP_API comocap_result comocap_tracker_get_relative(comocap_tracker tracker, uint32_t a_id,
                                                        uint32_t b_id,
                                                        comocap_relative_position* out_relative);

/** What the last comocap_tracker_advance did with the queued measurements. */
typedef struct comocap_step_diagnostics {
  comocap_structure_type type; /**< COMOCAP_TYPE_STEP_DIAGNOSTICS */
  void* next;                  /**< extension chain: NULL (no extension is defined yet) */
  uint64_t offered;            /**< measurements taken from the queue by the last advance */
  uint64_t used;               /**< applied in an update */
  uint64_t gated;              /**< refused by the innovation gate */
  uint64_t deselected;         /**< left out by ms-comocap's selection or by env-only */
  uint64_t deferred;           /**< waiting for a transceiver to be initialised (kept queued) */
  uint64_t refused_invalid;    /**< refused at push since the previous advance */
  double nis_mean;             /**< mean normalised innovation squared of the used ones (1 when consistent) */
  uint64_t total_used;         /**< since creation */
  uint64_t total_gated;        /**< gated since creation */
} comocap_step_diagnostics;
/** Initialises a comocap_step_diagnostics: its type tag, next = NULL and the defaults. */
#define COMOCAP_STEP_DIAGNOSTICS_INIT \
  {COMOCAP_TYPE_STEP_DIAGNOSTICS, NULL, 0u, 0u, 0u, 0u, 0u, 0u, 0.0, 0u, 0u}

/** Diagnostics of the last advance. */
COMOCAP_API comocap_result comocap_tracker_get_diagnostics(comocap_tracker tracker,
                                                           comocap_step_diagnostics* out_diag);

/** How far past the tracker's time (its latest advance) comocap_tracker_locate predicts before it
 *  answers COMOCAP_EXTRAPOLATED instead of COMOCAP_SUCCESS (s): 0.1, several display frames. */
#define COMOCAP_LOCATE_HORIZON 0.1
/** The furthest past the tracker's time comocap_tracker_locate predicts at all (s): 10. */
#define COMOCAP_LOCATE_MAX_AHEAD 10.0

/** One transceiver's estimate predicted to `time` (an engine's predicted display time, at or after
 *  the tracker's time) by the position-velocity model, without changing the tracker: position +
 *  velocity x dt, and the covariance grown by the model's process noise (eqs 4-5), so that it
 *  still covers the error of the prediction. out_state->type must be
 *  COMOCAP_TYPE_TRANSCEIVER_STATE. Returns COMOCAP_SUCCESS, COMOCAP_EXTRAPOLATED (more than
 *  COMOCAP_LOCATE_HORIZON ahead; the values are still the prediction) or COMOCAP_NOT_READY (no
 *  estimate yet, initialised = 0). At the tracker's time it equals comocap_tracker_get_state.
 *  Errors: UNKNOWN_ID, NOT_FINITE (time), TIME_BACKWARDS (before the tracker's time),
 *  INVALID_ARGUMENT (more than COMOCAP_LOCATE_MAX_AHEAD ahead), CALL_ORDER (before the first
 *  advance), STRUCTURE_TYPE. Allocates nothing. */
COMOCAP_API comocap_result comocap_tracker_locate(comocap_tracker tracker, uint32_t transceiver_id,
                                                  double time, comocap_transceiver_state* out_state);
/** The vector from transceiver a to b predicted to `time`, with its covariance (the cross terms the
 *  method keeps, carried by the motion model). Results and errors as comocap_tracker_locate; at
 *  the tracker's time it equals comocap_tracker_get_relative. */
COMOCAP_API comocap_result comocap_tracker_locate_relative(comocap_tracker tracker, uint32_t a_id,
                                                           uint32_t b_id, double time,
                                                           comocap_relative_position* out_relative);

/** Per-user observability and health flags. */
#define COMOCAP_STATUS_OK 0u
#define COMOCAP_STATUS_NOT_INITIALISED 0x1u         /**< some transceiver of the user has no estimate */
#define COMOCAP_STATUS_TRANSLATION_UNOBSERVABLE 0x2u /**< absolute position not fixed by env ranges/fixes */
#define COMOCAP_STATUS_ROTATION_UNOBSERVABLE 0x4u    /**< the group may rotate about some axis unseen */
#define COMOCAP_STATUS_DIVERGING 0x8u               /**< innovations far beyond their covariance */

/** Observability and health of one user (comocap_tracker_get_user_status). */
typedef struct comocap_user_status {
  comocap_structure_type type; /**< COMOCAP_TYPE_USER_STATUS */
  void* next;                  /**< extension chain: NULL (no extension is defined yet) */
  uint32_t user_id;            /**< the user */
  comocap_status_flags flags;  /**< COMOCAP_STATUS_* */
  double unobservable_axis[3]; /**< with ROTATION_UNOBSERVABLE: the worst-observed rotation axis */
  double weakest_mode_sigma;   /**< std. dev. (m, rotations at 1 m lever) of the weakest absolute mode */
  double nis_mean;             /**< recent mean NIS of this user's measurements */
} comocap_user_status;
/** Initialises a comocap_user_status: its type tag, next = NULL and the defaults. */
#define COMOCAP_USER_STATUS_INIT \
  {COMOCAP_TYPE_USER_STATUS, NULL, 0u, 0u, {0, 0, 0}, 0.0, 0.0}

/** Whether the user's absolute pose is observable from what the tracker has recently heard. */
COMOCAP_API comocap_result comocap_tracker_get_user_status(comocap_tracker tracker,
                                                           uint32_t user_id,
                                                           comocap_user_status* out_status);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* COMOCAP_H_ */
