// The renderer core (OpenGL 3.3 core profile): avatars skinned on the GPU, a floor grid and the
// tracking overlays, drawn into its own framebuffer object (colour + depth + an ID pass) so that the
// same code serves an OSMesa context and a GLFW window.
//
// Per frame nothing is allocated: the caller passes spans (Scene), joint matrices go into a
// uniform buffer sized at creation, link vertices into a vertex buffer sized at creation, and
// read_color / read_ids reuse the caller's image storage once it has the frame's size.
//
// Threads: one renderer per context; every call needs that context current on the calling thread.
// Destroy the renderer before its context.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "avatar/model.hpp"
#include "core/status.hpp"
#include "render/camera.hpp"
#include "render/context.hpp"
#include "render/image.hpp"

namespace comocap::render {

inline constexpr int kMaxJointsPerSkin = 256;  // the Joints block in shaders/avatar.vert
inline constexpr int kMaxImageSize = 8192;     // per side

struct RendererOptions {
  // Empty: found at run time (render/shader_dir.hpp: COMOCAP_SHADER_DIR, then the installed
  // share/comocap/shaders beside the library, then the build tree's); else that directory only.
  std::string shader_dir;
  int width = 512, height = 512;
  int max_skins_per_frame = 32;  // skin uploads (instances x skins) in one frame
  int max_markers = 1024;        // transceivers per frame
  int max_links = 8192;          // measurement links per frame
};

// Overlay bits for Scene::overlays.
inline constexpr unsigned kOverlayTransceivers = 1u, kOverlayEllipsoids = 2u, kOverlayLinks = 4u;
// "transceivers,ellipsoids,links" (any subset, comma separated; empty = none).
Status parse_overlays(const std::string& list, unsigned* out);

// One avatar in the frame. skin_matrices: joint world x inverse bind for every skin of the model,
// concatenated in Model::skins order (pose.hpp: skinning_matrices). node_world: world matrix of
// every node, needed when the model has rigid (unskinned) meshes. Both in the avatar frame, which
// room_from_avatar places in the room.
struct AvatarInstance {
  int avatar = -1;  // from Renderer::add_avatar
  const Eigen::Matrix4f* skin_matrices = nullptr;
  size_t skin_matrix_count = 0;
  const Eigen::Matrix4f* node_world = nullptr;
  size_t node_world_count = 0;
  Eigen::Matrix4f room_from_avatar = Eigen::Matrix4f::Identity();
  Eigen::Vector4f tint = Eigen::Vector4f::Ones();
};

enum class LinkKind : uint8_t { Environment = 0, IntraUser = 1, InterUser = 2 };

struct TransceiverMarker {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();
  Eigen::Matrix3f covariance = Eigen::Matrix3f::Zero();  // m^2; zero: no ellipsoid
  int user = 0;              // colours body transceivers per user
  bool environment = false;  // room-fixed transceivers are drawn grey
};

struct MeasurementLink {
  Eigen::Vector3f from = Eigen::Vector3f::Zero(), to = Eigen::Vector3f::Zero();
  LinkKind kind = LinkKind::Environment;
};

struct Scene {
  Camera camera;
  const AvatarInstance* avatars = nullptr;
  size_t avatar_count = 0;
  const TransceiverMarker* markers = nullptr;
  size_t marker_count = 0;
  const MeasurementLink* links = nullptr;
  size_t link_count = 0;
  unsigned overlays = 0;
  bool floor = true;
  bool id_pass = false;          // also write the ID attachment (read_ids)
  float marker_radius = 0.025f;  // m
  float ellipsoid_sigmas = 3.0f; // ellipsoid half-axes in standard deviations
};

// Colours of the overlays, also used by docs and tests.
Eigen::Vector4f link_color(LinkKind kind);

class Renderer {
 public:
  // Compiles the shaders of options.shader_dir or of the directory found (COMOCAP_ERROR_SHADER with
  // the compiler's log, or COMOCAP_ERROR_FILE_IO for a missing file, naming the directories tried) and makes a width x height framebuffer
  // (COMOCAP_ERROR_INVALID_ARGUMENT outside 1..kMaxImageSize or the GL limits).
  static Status create(GlContext& context, const RendererOptions& options, std::unique_ptr<Renderer>* out);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Uploads a model's meshes and textures; `*id` goes into AvatarInstance::avatar. Bad geometry
  // gives COMOCAP_ERROR_INVALID_ARGUMENT, a texture whose pixels do not match its size
  // COMOCAP_ERROR_IMAGE; nothing is kept then.
  Status add_avatar(const avatar::Model& model, int* id);
  size_t triangle_count(int avatar) const;

  // Reallocates the framebuffer (not per frame: only when the size changes).
  Status resize(int width, int height);
  int width() const { return width_; }
  int height() const { return height_; }
  // The directory the shaders were read from.
  const std::string& shader_dir() const { return options_.shader_dir; }

  // Draws one frame into the framebuffer. Mismatched instance data is COMOCAP_ERROR_INVALID_ARGUMENT,
  // a NaN in a matrix COMOCAP_ERROR_NOT_FINITE; nothing is drawn then.
  Status draw(const Scene& scene);
  // Waits for the frame (glFinish) and copies it out, top row first.
  Status read_color(Image* out);
  Status read_ids(IdImage* out);  // needs the frame drawn with Scene::id_pass
  // Scales the last frame into the current window's framebuffer (GLFW path).
  void present(int window_width, int window_height);
  // glFinish only: for benchmarks that do not read the pixels.
  void finish();

 private:
  Renderer(GlContext& context, const RendererOptions& options);
  struct Impl;
  GlContext& context_;
  RendererOptions options_;
  int width_ = 0, height_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace comocap::render
