/*
 * comocap_render.h - headless (OSMesa) or windowed (GLFW) rendering of posed avatars and the
 * tracking overlays, for samples and regression images. Library: libcomocap_render (links
 * libcomocap). See docs/renderer.md.
 *
 * All conventions of comocap.h hold. Positions are in the room frame (metres, Y up); images are
 * RGBA8, top row first. An avatar is drawn in the pose its comocap_avatar handle holds
 * (comocap_avatar.h: the retargeter's latest pose, or the rest pose).
 *
 * Shaders: the renderer compiles GLSL sources (avatar, floor and overlay, .vert and .frag) read
 * at run time from the first of:
 *   1. comocap_renderer_config::shader_dir, when not NULL (that directory only);
 *   2. the COMOCAP_SHADER_DIR environment variable, when set and not empty (that directory only);
 *   3. <dir of libcomocap_render.so>/../share/comocap/shaders: where `cmake --install` puts them
 *      (precisely: the install datadir relative to the install libdir), so a moved install works;
 *   4. <that dir>/../share/comocap/shaders in a build tree (bin/ and lib/ beside share/, a link to
 *      the source shaders/), for in-tree programs.
 * 3 and 4 count only when they hold all six files. When nothing fits, comocap_renderer_create
 * fails with COMOCAP_ERROR_FILE_IO and a message naming every directory tried;
 * comocap_renderer_get_shader_dir() tells which one a renderer uses.
 *
 * Threads: a renderer owns an OpenGL context; create it and make every call on it from one
 * thread. The avatars it draws must not be updated (comocap_retarget_update) during
 * comocap_renderer_draw().
 */
#ifndef COMOCAP_RENDER_H_
#define COMOCAP_RENDER_H_

#include "comocap/comocap.h"
#include "comocap/comocap_avatar.h"

#ifdef __cplusplus
extern "C" {
#endif

/** A renderer with its own GL context and framebuffer. */
typedef struct comocap_renderer_T* comocap_renderer;

/** Where a renderer draws. */
typedef enum comocap_render_target {
  COMOCAP_RENDER_OFFSCREEN = 0, /**< OSMesa, no display needed */
  COMOCAP_RENDER_WINDOW = 1,    /**< a GLFW window (needs a display) */
  COMOCAP_RENDER_TARGET_MAX_ENUM = 0x7FFFFFFF
} comocap_render_target;

/** How to create a renderer (comocap_renderer_create). */
typedef struct comocap_renderer_config {
  comocap_structure_type type;  /**< COMOCAP_TYPE_RENDERER_CONFIG */
  const void* next;             /**< extension chain: NULL (no extension is defined yet) */
  comocap_render_target target; /**< off-screen (OSMesa) or a window */
  int32_t width;                /**< framebuffer pixels, 1..8192 */
  int32_t height;               /**< framebuffer pixels, 1..8192 */
  const char* title;            /**< window title; NULL = "comocap" */
  const char* shader_dir;       /**< NULL = look up (see "Shaders" above); else this directory only */
  uint32_t max_markers;         /**< overlay transceivers per frame */
  uint32_t max_links;           /**< overlay measurement links per frame */
} comocap_renderer_config;
/** Initialises a comocap_renderer_config: its type tag, next = NULL and the defaults (off-screen,
 *  512 x 512, the shader lookup, 1024 markers, 8192 links). */
#define COMOCAP_RENDERER_CONFIG_INIT \
  {COMOCAP_TYPE_RENDERER_CONFIG, NULL, COMOCAP_RENDER_OFFSCREEN, 512, 512, NULL, NULL, 1024u, 8192u}

/** Creates a renderer. Any thread (which then owns it). On failure *out_renderer is NULL and
 *  comocap_thread_last_error() gives the reason. Errors: INVALID_ARGUMENT (a size outside 1..8192, zero capacities), STRUCTURE_TYPE,
 *  GL_CONTEXT (no OSMesa / no display / no GL 3.3 core), SHADER, FILE_IO (no shader directory
 *  found, or one missing a file: the message names the directories tried). */
COMOCAP_API comocap_result comocap_renderer_create(const comocap_renderer_config* config,
                                                   comocap_renderer* out_renderer);
/** Destroys it and its context; NULL or any invalid handle is a no-op. */
COMOCAP_API void comocap_renderer_destroy(comocap_renderer renderer);
/** The last error's message, owned by the renderer, valid until its next call. */
COMOCAP_API const char* comocap_renderer_last_error(comocap_renderer renderer);

/** An avatar to draw (comocap_renderer_add_avatar). */
typedef struct comocap_render_avatar_info {
  comocap_structure_type type;  /**< COMOCAP_TYPE_RENDER_AVATAR_INFO */
  const void* next;             /**< extension chain: NULL (no extension is defined yet) */
  /** A loaded avatar: the renderer uploads its meshes, materials and textures (the asset the
   *  handle holds since comocap_avatar_load; no file is read again) and draws its pose each frame.
   *  It must outlive the renderer. */
  comocap_avatar avatar;
  float tint[4];                /**< RGBA multiplier; {1,1,1,1} = the file's colours */
} comocap_render_avatar_info;
/** Initialises a comocap_render_avatar_info: its type tag, next = NULL and the defaults. */
#define COMOCAP_RENDER_AVATAR_INFO_INIT {COMOCAP_TYPE_RENDER_AVATAR_INFO, NULL, NULL, {1, 1, 1, 1}}

/** The directory the renderer's shaders were read from (the lookup's answer, see "Shaders"
 *  above), owned by the renderer and valid until it is destroyed. Errors: INVALID_ARGUMENT
 *  (out_dir NULL). */
COMOCAP_API comocap_result comocap_renderer_get_shader_dir(comocap_renderer renderer, const char** out_dir);

/** Uploads an avatar's meshes and textures from its handle; *out_index is its place in
 *  comocap_render_frame_info::visible. Errors: INVALID_ARGUMENT (not a live, loaded avatar),
 *  IMAGE (a bad texture). Nothing is kept on failure. */
COMOCAP_API comocap_result comocap_renderer_add_avatar(comocap_renderer renderer, const comocap_render_avatar_info* info,
                                                       uint32_t* out_index);

/** The camera presets of a frame. */
typedef enum comocap_render_camera {
  COMOCAP_RENDER_CAMERA_FRONT = 0,   /**< from +Z towards focus */
  COMOCAP_RENDER_CAMERA_SIDE = 1,    /**< from +X */
  COMOCAP_RENDER_CAMERA_TOP = 2,     /**< from above */
  COMOCAP_RENDER_CAMERA_CONTACT = 3, /**< close up on focus, from `across` and a little above */
  COMOCAP_RENDER_CAMERA_MAX_ENUM = 0x7FFFFFFF
} comocap_render_camera;

/** An overlay transceiver: a sphere, and its 3-sigma ellipsoid when covariance is not zero. An
 *  element of comocap_render_frame_info::markers (plain data: no type tag). */
typedef struct comocap_render_marker {
  float position[3];    /**< room frame, m */
  float covariance[9];  /**< m^2, row-major; all zero: no ellipsoid */
  uint32_t user;        /**< index colouring body transceivers per user */
  comocap_bool32 environment; /**< non-zero: a room-fixed transceiver, drawn grey */
} comocap_render_marker;

/** An overlay measurement link. kind: 0 environment, 1 intra-user, 2 inter-user. An element of
 *  comocap_render_frame_info::links (plain data: no type tag). */
typedef struct comocap_render_link {
  float from[3];        /**< one end, room frame, m */
  float to[3];          /**< the other end, room frame, m */
  uint32_t kind;        /**< 0 environment, 1 intra-user, 2 inter-user (the colour) */
} comocap_render_link;

/** One frame (comocap_renderer_draw): camera, visible avatars, overlays, floor. */
typedef struct comocap_render_frame_info {
  comocap_structure_type type;  /**< COMOCAP_TYPE_RENDER_FRAME_INFO */
  const void* next;             /**< extension chain: NULL (no extension is defined yet) */
  comocap_render_camera camera; /**< the preset the view is set up from */
  float focus[3];               /**< what the camera looks at (m) */
  float extent;                 /**< m that must fit in the vertical field of view */
  float across[3];              /**< CONTACT: horizontal view direction; ignored otherwise */
  /** Per added avatar (in add order): draw it when true (non-zero). NULL: draw all. */
  const comocap_bool32* visible;
  uint32_t visible_count;       /**< entries of visible: the avatar count (0 with NULL) */
  const comocap_render_marker* markers; /**< overlay transceivers; NULL when marker_count is 0 */
  uint32_t marker_count;        /**< at most comocap_renderer_config::max_markers */
  const comocap_render_link* links;     /**< overlay measurement links; NULL when link_count is 0 */
  uint32_t link_count;          /**< at most comocap_renderer_config::max_links */
  comocap_bool32 floor;         /**< non-zero: draw the floor grid */
} comocap_render_frame_info;
/** Initialises a comocap_render_frame_info: its type tag, next = NULL and the defaults. */
#define COMOCAP_RENDER_FRAME_INFO_INIT                                                              \
  {COMOCAP_TYPE_RENDER_FRAME_INFO, NULL, COMOCAP_RENDER_CAMERA_FRONT, {0, 0.9f, 0}, 2.2f, {0, 0, 1}, \
   NULL, 0u, NULL, 0u, NULL, 0u, 1}

/** Draws one frame of every visible avatar in its current pose. No allocation.
 *  Errors: STRUCTURE_TYPE, INVALID_ARGUMENT (counts above the capacities, visible_count not the
 *  avatar count, a bad link kind, camera), NOT_FINITE (a NaN in a pose or overlay); nothing is
 *  drawn then. */
COMOCAP_API comocap_result comocap_renderer_draw(comocap_renderer renderer, const comocap_render_frame_info* frame);
/** Copies the last frame out: width * height * 4 bytes, top row first. Two-call idiom on bytes
 *  (capacity in bytes; out_pixels NULL asks for the size). */
COMOCAP_API comocap_result comocap_renderer_read_pixels(comocap_renderer renderer, uint32_t capacity,
                                                        uint32_t* out_size, uint8_t* out_pixels);
/** Writes RGBA8 pixels (e.g. from read_pixels, or several frames laid side by side) as a PNG.
 *  Any thread; no renderer needed. Errors (the details in comocap_thread_last_error()):
 *  INVALID_ARGUMENT (NULL, sizes outside 1..16384), IMAGE (cannot be written; the message names
 *  the file). */
COMOCAP_API comocap_result comocap_render_write_png(const char* path, int32_t width, int32_t height,
                                                    const uint8_t* rgba);

/* Window targets only (CALL_ORDER on an off-screen renderer). */
/** Shows the last frame scaled to the window, swaps and polls events. */
COMOCAP_API comocap_result comocap_renderer_present(comocap_renderer renderer);
/** COMOCAP_TRUE once the user asked to close the window. */
COMOCAP_API comocap_bool32 comocap_renderer_should_close(comocap_renderer renderer);
/** Keys pressed since the last call, oldest first (GLFW key codes: 32 space, 262 right arrow,
 *  letters as upper-case ASCII; 256 escape). Two-call idiom: capacity 0 writes the number queued
 *  to *out_count and takes none; a non-zero capacity below it gives SIZE_INSUFFICIENT (nothing
 *  taken); otherwise every queued key is returned and the queue emptied. */
COMOCAP_API comocap_result comocap_renderer_poll_keys(comocap_renderer renderer, uint32_t capacity,
                                                      uint32_t* out_count, int32_t* out_keys);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* COMOCAP_RENDER_H_ */
