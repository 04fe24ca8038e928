/**
 * @file comocap_avatar.h
 * Avatars and retargeting: load a glTF 2.0 / VRM (0.x and 1.0) avatar, bind it
 * to a tracked user, and every frame get its pose (local joint rotations and translations, and
 * skinning matrices) from the tracker's estimates. See docs/retargeting.md.
 *
 * All conventions of comocap.h hold (units, results, handles, type tags, two-call arrays,
 * ownership, threads). Avatar poses are in the room frame of comocap.h (glTF's: metres, Y up,
 * right-handed); an avatar faces +Z at the user's rest whatever its file's convention (a VRM 0.x
 * model, which faces -Z, is turned about Y by its root node's rotation). Quaternions are
 * (x, y, z, w) as in glTF; matrices are 4x4 column-major floats as in glTF and OpenGL.
 *
 * Threads: a comocap_retarget and the avatars bound to it form one unit: calls on them must not
 * overlap, and comocap_retarget_update() must not overlap calls on its tracker.
 */
#ifndef COMOCAP_AVATAR_H_
#define COMOCAP_AVATAR_H_

#include "comocap/comocap.h"

#ifdef __cplusplus
extern "C" {
#endif

/** An avatar: its node hierarchy, skins and humanoid map, and its latest pose. */
typedef struct comocap_avatar_T* comocap_avatar;
/** Retargeting for one tracker: a body solver per bound user, the avatars, hand contacts. */
typedef struct comocap_retarget_T* comocap_retarget;

/** The VRM humanoid bones an avatar maps (VRM 1.0 names in the comments). */
typedef enum comocap_human_bone {
  COMOCAP_BONE_HIPS = 0, COMOCAP_BONE_SPINE, COMOCAP_BONE_CHEST, COMOCAP_BONE_UPPER_CHEST,
  COMOCAP_BONE_NECK, COMOCAP_BONE_HEAD,
  COMOCAP_BONE_LEFT_SHOULDER, COMOCAP_BONE_LEFT_UPPER_ARM, COMOCAP_BONE_LEFT_LOWER_ARM, COMOCAP_BONE_LEFT_HAND,
  COMOCAP_BONE_RIGHT_SHOULDER, COMOCAP_BONE_RIGHT_UPPER_ARM, COMOCAP_BONE_RIGHT_LOWER_ARM, COMOCAP_BONE_RIGHT_HAND,
  COMOCAP_BONE_LEFT_UPPER_LEG, COMOCAP_BONE_LEFT_LOWER_LEG, COMOCAP_BONE_LEFT_FOOT, COMOCAP_BONE_LEFT_TOES,
  COMOCAP_BONE_RIGHT_UPPER_LEG, COMOCAP_BONE_RIGHT_LOWER_LEG, COMOCAP_BONE_RIGHT_FOOT, COMOCAP_BONE_RIGHT_TOES,
  COMOCAP_BONE_COUNT,
  COMOCAP_BONE_MAX_ENUM = 0x7FFFFFFF
} comocap_human_bone;

/* ---------------------------------------------------------------------------------------------
 * Avatars
 * ------------------------------------------------------------------------------------------- */

/** Where to load an avatar from (comocap_avatar_load). */
typedef struct comocap_avatar_load_info {
  comocap_structure_type type;  /**< COMOCAP_TYPE_AVATAR_LOAD_INFO */
  const void* next;             /**< extension chain: NULL (no extension is defined yet) */
  const char* path;             /**< .glb, .vrm or .gltf (buffers embedded or beside it) */
  /** NULL, or a JSON bone map {"humanoid": {"hips": "node name", ...}} that overrides the VRM
   *  extension and the naming conventions for the bones it names. */
  const char* bone_map_path;
} comocap_avatar_load_info;
/** Initialises a comocap_avatar_load_info: its type tag, next = NULL and the defaults. */
#define COMOCAP_AVATAR_LOAD_INFO_INIT {COMOCAP_TYPE_AVATAR_LOAD_INFO, NULL, NULL, NULL}

/** Creates an empty avatar. Errors (the details in comocap_thread_last_error()):
 *  INVALID_ARGUMENT, OUT_OF_MEMORY. Any thread. */
COMOCAP_API comocap_result comocap_avatar_create(comocap_avatar* out_avatar);
/** Destroys an avatar (unbinding it from its retarget first); NULL or any invalid handle is a
 *  no-op. */
COMOCAP_API void comocap_avatar_destroy(comocap_avatar avatar);
/** The last error's message, owned by the avatar, valid until its next call. */
COMOCAP_API const char* comocap_avatar_last_error(comocap_avatar avatar);

/** Loads the avatar's file into an empty, unbound avatar. The humanoid map comes from the bone map
 *  if given, else the VRM extension, else naming conventions (Unreal/Mesh2Motion `upperarm_l`,
 *  Mixamo `mixamorig:LeftArm`, CMU/BVH `LeftArm`, Blender `upper_arm.L`).
 *  Errors (the avatar unchanged, the message naming the file and the problem): FILE_IO,
 *  AVATAR_LOAD (malformed glTF), AVATAR_NO_SKIN (neither a skin nor a humanoid map),
 *  BONE_UNMAPPED (a required bone, named), BONE_MAP / PARSE (a bad bone map), CALL_ORDER
 *  (already loaded). */
COMOCAP_API comocap_result comocap_avatar_load(comocap_avatar avatar, const comocap_avatar_load_info* info);

/** One node of a loaded avatar: name, parent, humanoid bone, rest transform. */
typedef struct comocap_avatar_node_info {
  comocap_structure_type type;  /**< COMOCAP_TYPE_AVATAR_NODE_INFO */
  void* next;                   /**< extension chain: NULL (no extension is defined yet) */
  const char* name;             /**< owned by the avatar, valid until it is destroyed */
  int32_t parent;               /**< node index, -1 for a root; parents may follow children */
  int32_t human_bone;           /**< the comocap_human_bone it carries, or -1 */
  float rest_translation[3];    /**< the file's local rest transform */
  float rest_rotation[4];       /**< (x, y, z, w) */
  float rest_scale[3];          /**< the file's local rest scale */
} comocap_avatar_node_info;
/** Initialises a comocap_avatar_node_info: its type tag, next = NULL and the defaults. */
#define COMOCAP_AVATAR_NODE_INFO_INIT {COMOCAP_TYPE_AVATAR_NODE_INFO, NULL, NULL, -1, -1, {0, 0, 0}, {0, 0, 0, 1}, {1, 1, 1}}

/** The glTF nodes (joints are nodes), in file order: names and parent indices, once. Two-call
 *  idiom; every element's type must be COMOCAP_TYPE_AVATAR_NODE_INFO. Errors: CALL_ORDER (not
 *  loaded), SIZE_INSUFFICIENT, STRUCTURE_TYPE. */
COMOCAP_API comocap_result comocap_avatar_get_nodes(comocap_avatar avatar, uint32_t capacity, uint32_t* out_count,
                                                    comocap_avatar_node_info* out_nodes);
/** The node carrying a humanoid bone, or -1 in *out_node when the avatar lacks that bone. */
COMOCAP_API comocap_result comocap_avatar_get_bone_node(comocap_avatar avatar, comocap_human_bone bone, int32_t* out_node);
/** The number of skins (0 for a rigid avatar, e.g. parts parented to bones). */
COMOCAP_API comocap_result comocap_avatar_get_skin_count(comocap_avatar avatar, uint32_t* out_count);
/** A skin's joints as node indices, in skin joint order (the order of its skinning matrices). */
COMOCAP_API comocap_result comocap_avatar_get_skin_joints(comocap_avatar avatar, uint32_t skin, uint32_t capacity,
                                                          uint32_t* out_count, int32_t* out_nodes);

/** The latest pose, per node in file order: local rotations (4 floats each, x y z w) and local
 *  translations (3 floats each; NULL to skip). Root nodes' values place the avatar in the room.
 *  Before any pose: the rest pose. Two-call idiom on the node count. */
COMOCAP_API comocap_result comocap_avatar_get_local_transforms(comocap_avatar avatar, uint32_t capacity,
                                                               uint32_t* out_count, float* out_rotations,
                                                               float* out_translations);
/** The latest node world matrices in the room (16 floats each, column-major), two-call idiom. */
COMOCAP_API comocap_result comocap_avatar_get_world_matrices(comocap_avatar avatar, uint32_t capacity,
                                                             uint32_t* out_count, float* out_matrices);
/** The latest skinning matrices of one skin (joint world matrix x inverse bind matrix; 16 floats
 *  each, column-major), in skin joint order, two-call idiom. Errors: INVALID_ARGUMENT (no such
 *  skin). */
COMOCAP_API comocap_result comocap_avatar_get_skinning_matrices(comocap_avatar avatar, uint32_t skin, uint32_t capacity,
                                                                uint32_t* out_count, float* out_matrices);

/* ---------------------------------------------------------------------------------------------
 * Retargeting
 * ------------------------------------------------------------------------------------------- */

/** Options of retargeting (comocap_retarget_create). */
typedef struct comocap_retarget_config {
  comocap_structure_type type;  /**< COMOCAP_TYPE_RETARGET_CONFIG */
  const void* next;             /**< extension chain: NULL (no extension is defined yet) */
  /** Frames of estimates a user's body is calibrated from (one frame per update in which all of
   *  the user's sites are initialised), e.g. a T-pose or the first second of motion. */
  uint32_t calibration_frames;
  uint32_t iterations;          /**< Gauss-Newton iterations per frame */
  comocap_bool32 contacts;      /**< non-zero: hands of different users that come close meet */
  double contact_distance;      /**< m: hands this close are in full contact */
  double release_distance;      /**< m: and from here on not at all */
} comocap_retarget_config;
/** Initialises a comocap_retarget_config: its type tag, next = NULL and the defaults. */
#define COMOCAP_RETARGET_CONFIG_INIT {COMOCAP_TYPE_RETARGET_CONFIG, NULL, 30u, 3u, 1, 0.20, 0.35}

/** Creates retargeting on a tracker (which must outlive it). The rig's body transceivers are
 *  matched to body sites by name ("head", "chest", "pelvis", "left_shoulder", "right_shoulder",
 *  "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_knee", "right_knee",
 *  "left_ankle", "right_ankle"; or a name ending in "/" and one of these, as the simulator's
 *  "A/head") with the default placement's offsets (docs/retargeting.md); comocap_retarget_set_site()
 *  places one differently.
 *  config NULL: the defaults. Errors (the details in comocap_thread_last_error()): HANDLE_INVALID,
 *  CONFIG_INVALID, STRUCTURE_TYPE, OUT_OF_MEMORY. */
COMOCAP_API comocap_result comocap_retarget_create(comocap_tracker tracker, const comocap_retarget_config* config,
                                                   comocap_retarget* out_retarget);
/** Destroys it, unbinding its avatars (they keep their last pose); NULL or any invalid handle is
 *  a no-op. */
COMOCAP_API void comocap_retarget_destroy(comocap_retarget retarget);
/** The details of the last failed call on this retargeter, or "". Valid until the next call on it. */
COMOCAP_API const char* comocap_retarget_last_error(comocap_retarget retarget);

/** Where a transceiver sits on the body: the bone it is fixed to and its offset. */
typedef struct comocap_retarget_site {
  comocap_structure_type type;  /**< COMOCAP_TYPE_RETARGET_SITE */
  const void* next;             /**< extension chain: NULL (no extension is defined yet) */
  comocap_human_bone bone;      /**< the bone whose frame carries it (not UPPER_CHEST) */
  double offset[3];             /**< m, in that bone's frame at the T-pose (room axes, facing +Z) */
  double offset_sigma;          /**< m, how well the offset is known (calibration refines it) */
} comocap_retarget_site;
/** Initialises a comocap_retarget_site: its type tag, next = NULL and the defaults. */
#define COMOCAP_RETARGET_SITE_INIT {COMOCAP_TYPE_RETARGET_SITE, NULL, COMOCAP_BONE_HIPS, {0, 0, 0}, 0.005}

/** Where a body transceiver sits, for transceivers without a standard name or worn elsewhere.
 *  Before the user is bound. Errors: UNKNOWN_ID, NOT_BODY_TRANSCEIVER, INVALID_ARGUMENT,
 *  NOT_FINITE, CALL_ORDER (user already bound), HANDLE_INVALID (also: the tracker was destroyed). */
COMOCAP_API comocap_result comocap_retarget_set_site(comocap_retarget retarget, uint32_t transceiver_id,
                                                     const comocap_retarget_site* site);

/** Binds a loaded avatar to a tracked user (several avatars may follow one user; an avatar follows
 *  one user). The avatar must outlive the binding or be destroyed (which unbinds it). Errors:
 *  UNKNOWN_ID (no such user), CALL_ORDER (avatar not loaded or already bound), BONE_UNMAPPED (an
 *  avatar without the bones posing needs), INVALID_ARGUMENT (the user wears no known site),
 *  HANDLE_INVALID (the retarget, or the avatar, or the tracker was destroyed; the message, on the
 *  retarget, says which). */
COMOCAP_API comocap_result comocap_retarget_bind(comocap_retarget retarget, comocap_avatar avatar, uint32_t user_id);

/** One frame: reads every bound user's estimates from the tracker (call after
 *  comocap_tracker_advance()), solves each user's body and poses their avatars, with contacts.
 *  Returns NOT_READY while some bound user is still calibrating (its avatars keep their rest pose)
 *  and SUCCESS once all are posed. No allocation once every user is calibrated.
 *  Errors: HANDLE_INVALID (the tracker was destroyed); a calibration that fails (e.g. no frame of
 *  the window shows the user standing) returns its error naming the user, and that user's window
 *  starts again with the next update (the only state a failed call changes). */
COMOCAP_API comocap_result comocap_retarget_update(comocap_retarget retarget);

/** A bound user's solved joint positions in the room, for diagnostics: 3 doubles per
 *  comocap_human_bone in enum order (COMOCAP_BONE_COUNT joints; the upper chest reported at the
 *  chest). Two-call idiom on the joint count: capacity (in joints) 0 writes *out_count only.
 *  Errors: UNKNOWN_ID, NOT_CALIBRATED, SIZE_INSUFFICIENT, INVALID_ARGUMENT. */
COMOCAP_API comocap_result comocap_retarget_get_joint_positions(comocap_retarget retarget, uint32_t user_id,
                                                                uint32_t capacity, uint32_t* out_count,
                                                                double* out_positions);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* COMOCAP_AVATAR_H_ */
