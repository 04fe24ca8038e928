// The C entry points of comocap_render.h (libcomocap_render.so).
//
// Why this library links libcomocap.so rather than its own copy of the API: the avatars it draws
// are comocap_avatar handles created, posed and owned by libcomocap, next to the tracker and the
// retargeter. Reading their poses through the public getters (comocap_avatar_get_*) keeps one copy
// of that state and of its handle types. The meshes and textures an avatar handle imported are
// taken from libcomocap through comocap_internal_avatar_model (an exported, unpublished call): the
// file is parsed once, by comocap_avatar_load. The static internals linked in here (render/) are
// hidden by render_exports.map, so they cannot clash with libcomocap's own copy.
#include "comocap/comocap_render.h"

#include <GLFW/glfw3.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "api/api_internal.hpp"
#include "avatar/model.hpp"
#include "render/camera.hpp"
#include "render/context.hpp"
#include "render/image.hpp"
#include "render/renderer.hpp"

using comocap::Status;
using comocap::api::guard;
using comocap::api::invalid_message;
using comocap::api::publish;
using comocap::api::resolve;
using comocap::api::retire;
namespace render = comocap::render;

namespace {

struct RenderAvatar {
  comocap_avatar handle = nullptr;
  int id = -1;
  std::vector<uint32_t> skin_sizes;
  // Pose buffers sized at add time: the per-frame path only copies into them.
  std::vector<float> world_raw;
  std::vector<std::vector<float>> skin_raw;
  std::vector<Eigen::Matrix4f> world, skinning;
  Eigen::Vector4f tint = Eigen::Vector4f::Ones();
};

// The outcome of a create or of a call without a handle, for comocap_thread_last_error() (the slot
// is libcomocap's: one per thread for both libraries).
comocap_result thread_outcome(comocap_result r, const std::string& message) {
  comocap_internal_set_thread_error(r == COMOCAP_SUCCESS ? "" : message.empty() ? comocap_result_to_string(r)
                                                                                : message.c_str());
  return r;
}

bool finite(const float* v, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

struct RendererObject : comocap::api::HandleBase {
  static constexpr comocap::handles::Kind kKind = comocap::handles::Kind::kRenderer;
  using Handle = comocap_renderer;
  RendererObject() = default;
  RendererObject(const RendererObject&) = delete;
  RendererObject& operator=(const RendererObject&) = delete;
  ~RendererObject();
  comocap_render_target target = COMOCAP_RENDER_OFFSCREEN;
  std::unique_ptr<render::GlContext> context;   // off-screen
  std::unique_ptr<render::WindowContext> window;  // or a window
  std::unique_ptr<render::Renderer> renderer;
  std::vector<RenderAvatar> avatars;
  std::vector<render::AvatarInstance> instances;   // capacity: avatar count
  std::vector<render::TransceiverMarker> markers;  // capacity: max_markers
  std::vector<render::MeasurementLink> links;      // capacity: max_links
  render::Image image;
  bool drawn = false;
  std::deque<int> keys;
  render::GlContext& gl() { return window ? static_cast<render::GlContext&>(*window) : *context; }
};

// The window renderer that receives key presses (GLFW's window user pointer is the context's).
RendererObject* g_key_sink = nullptr;

RendererObject::~RendererObject() {
  if (g_key_sink == this) g_key_sink = nullptr;
  if (renderer && (window || context)) (void)gl().make_current();
  renderer.reset();  // before its context
}

void on_key(GLFWwindow*, int key, int, int action, int) {
  if (g_key_sink != nullptr && (action == GLFW_PRESS || action == GLFW_REPEAT) && g_key_sink->keys.size() < 256)
    g_key_sink->keys.push_back(key);
}
}  // namespace

extern "C" {

COMOCAP_API comocap_result comocap_renderer_create(const comocap_renderer_config* info, comocap_renderer* out) {
  std::string message;
  if (out == nullptr) return thread_outcome(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_create: out_renderer is NULL");
  *out = nullptr;
  const comocap_result r = guard(nullptr, [&]() -> comocap_result {
    if (info == nullptr) return message = "comocap_renderer_create: config is NULL", COMOCAP_ERROR_INVALID_ARGUMENT;
    if (info->type != COMOCAP_TYPE_RENDERER_CONFIG)
      return message = "comocap_renderer_create: config.type is not COMOCAP_TYPE_RENDERER_CONFIG",
             COMOCAP_ERROR_STRUCTURE_TYPE;
    if (info->width < 1 || info->height < 1 || info->width > render::kMaxImageSize || info->height > render::kMaxImageSize)
      return message = "comocap_renderer_create: size " + std::to_string(info->width) + "x" + std::to_string(info->height) +
                       " is outside 1..8192",
             COMOCAP_ERROR_INVALID_ARGUMENT;
    if (info->max_markers == 0 || info->max_links == 0 || info->max_markers > 65536 || info->max_links > 1000000)
      return message = "comocap_renderer_create: max_markers must be 1..65536 and max_links 1..1000000",
             COMOCAP_ERROR_INVALID_ARGUMENT;
    if (info->target != COMOCAP_RENDER_OFFSCREEN && info->target != COMOCAP_RENDER_WINDOW)
      return message = "comocap_renderer_create: unknown target " + std::to_string(info->target),
             COMOCAP_ERROR_INVALID_ARGUMENT;
    auto h = std::make_unique<RendererObject>();
    h->target = info->target;
    Status s;
    if (info->target == COMOCAP_RENDER_OFFSCREEN) {
      s = render::create_osmesa_context(render::OsmesaOptions{}, &h->context);
    } else {
      render::WindowOptions wo;
      wo.width = info->width, wo.height = info->height;
      if (info->title != nullptr) wo.title = info->title;
      s = render::create_window_context(wo, &h->window);
    }
    if (!s) return message = s.message(), s.code();
    render::RendererOptions ro;
    if (info->shader_dir != nullptr) ro.shader_dir = info->shader_dir;
    ro.width = info->width, ro.height = info->height;
    ro.max_markers = static_cast<int>(info->max_markers);
    ro.max_links = static_cast<int>(info->max_links);
    s = render::Renderer::create(h->gl(), ro, &h->renderer);
    if (!s) return message = s.message(), s.code();
    h->markers.reserve(info->max_markers);
    h->links.reserve(info->max_links);
    h->image.width = info->width, h->image.height = info->height;
    h->image.rgba.resize(static_cast<size_t>(info->width) * info->height * 4);
    RendererObject* object = h.get();
    *out = publish(std::move(h));  // a full table: the renderer and its context are freed
    if (*out == nullptr) return message = comocap::api::kHandleTableFull, COMOCAP_ERROR_OUT_OF_MEMORY;
    if (object->window) {
      glfwSetKeyCallback(glfwGetCurrentContext(), on_key);
      g_key_sink = object;
    }
    return COMOCAP_SUCCESS;
  });
  return thread_outcome(r, message);
}

COMOCAP_API void comocap_renderer_destroy(comocap_renderer h) { retire<RendererObject>(h); }

COMOCAP_API const char* comocap_renderer_last_error(comocap_renderer h_h) {
  const RendererObject* h = resolve<RendererObject>(h_h);
  return h ? h->last_error.c_str() : invalid_message<RendererObject>(h_h);
}

COMOCAP_API comocap_result comocap_renderer_add_avatar(comocap_renderer h_h, const comocap_render_avatar_info* info,
                                                       uint32_t* out_index) {
  RendererObject* h = resolve<RendererObject>(h_h);
  if (h == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(h, [&]() -> comocap_result {
    if (info == nullptr || out_index == nullptr)
      return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_add_avatar: info or out_index is NULL");
    if (info->type != COMOCAP_TYPE_RENDER_AVATAR_INFO)
      return h->fail(COMOCAP_ERROR_STRUCTURE_TYPE, "comocap_renderer_add_avatar: info.type is not COMOCAP_TYPE_RENDER_AVATAR_INFO");
    if (!finite(info->tint, 4)) return h->fail(COMOCAP_ERROR_NOT_FINITE, "comocap_renderer_add_avatar: tint is not finite");
    // The asset the avatar handle holds (no second parse of its file): an asset / posed-instance
    // split, the renderer uploading the asset once and drawing the handle's pose each frame.
    const void* asset = nullptr;
    const comocap_result got = comocap_internal_avatar_model(info->avatar, &asset);
    if (got != COMOCAP_SUCCESS)
      return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, std::string("comocap_renderer_add_avatar: the avatar is ") +
                                                         (got == COMOCAP_ERROR_CALL_ORDER ? "not loaded (comocap_avatar_load)"
                                                                                          : "not a live comocap_avatar"));
    const comocap::avatar::Model& model = *static_cast<const comocap::avatar::Model*>(asset);
    RenderAvatar a;
    a.handle = info->avatar;
    const uint32_t nodes = static_cast<uint32_t>(model.nodes.size());
    const uint32_t skins = static_cast<uint32_t>(model.skins.size());
    size_t total = 0;
    for (uint32_t k = 0; k < skins; ++k) {
      uint32_t n = 0;
      (void)comocap_avatar_get_skin_joints(info->avatar, k, 0, &n, nullptr);
      a.skin_sizes.push_back(n);
      a.skin_raw.emplace_back(static_cast<size_t>(n) * 16);
      total += n;
    }
    a.world_raw.resize(static_cast<size_t>(nodes) * 16);
    a.world.resize(nodes);
    a.skinning.resize(total);
    a.tint = Eigen::Vector4f(info->tint[0], info->tint[1], info->tint[2], info->tint[3]);
    (void)h->gl().make_current();
    const Status s = h->renderer->add_avatar(model, &a.id);
    if (!s) return h->fail(s);
    h->avatars.push_back(std::move(a));
    h->instances.resize(h->avatars.size());
    *out_index = static_cast<uint32_t>(h->avatars.size() - 1);
    return h->ok();
  });
}

COMOCAP_API comocap_result comocap_renderer_draw(comocap_renderer h_h, const comocap_render_frame_info* f) {
  RendererObject* h = resolve<RendererObject>(h_h);
  if (h == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(h, [&]() -> comocap_result {
    if (f == nullptr) return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_draw: frame is NULL");
    if (f->type != COMOCAP_TYPE_RENDER_FRAME_INFO)
      return h->fail(COMOCAP_ERROR_STRUCTURE_TYPE, "comocap_renderer_draw: frame.type is not COMOCAP_TYPE_RENDER_FRAME_INFO");
    if (f->visible != nullptr && f->visible_count != h->avatars.size())
      return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_draw: visible_count " + std::to_string(f->visible_count) +
                                                         " is not the avatar count " + std::to_string(h->avatars.size()));
    if (f->marker_count > h->markers.capacity() || f->link_count > h->links.capacity())
      return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_draw: more markers or links than the renderer was created for");
    if ((f->marker_count > 0 && f->markers == nullptr) || (f->link_count > 0 && f->links == nullptr))
      return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_draw: markers or links is NULL");
    if (f->camera < COMOCAP_RENDER_CAMERA_FRONT || f->camera > COMOCAP_RENDER_CAMERA_CONTACT)
      return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_draw: unknown camera " + std::to_string(f->camera));
    if (!finite(f->focus, 3) || !finite(f->across, 3) || !std::isfinite(f->extent) || f->extent <= 0.0f)
      return h->fail(COMOCAP_ERROR_NOT_FINITE, "comocap_renderer_draw: focus, across or extent is not finite and positive");
    // Poses from the avatar handles (room frame: room_from_avatar stays the identity).
    size_t drawn = 0;
    for (size_t i = 0; i < h->avatars.size(); ++i) {
      if (f->visible != nullptr && !f->visible[i]) continue;
      RenderAvatar& a = h->avatars[i];
      uint32_t n = 0;
      comocap_result r = comocap_avatar_get_world_matrices(a.handle, static_cast<uint32_t>(a.world.size()), &n, a.world_raw.data());
      if (r != COMOCAP_SUCCESS) return h->fail(r, "comocap_renderer_draw: avatar " + std::to_string(i) + ": " + comocap_avatar_last_error(a.handle));
      for (size_t k = 0; k < a.world.size(); ++k) a.world[k] = Eigen::Map<const Eigen::Matrix4f>(&a.world_raw[k * 16]);
      size_t off = 0;
      for (size_t s = 0; s < a.skin_sizes.size(); ++s) {
        r = comocap_avatar_get_skinning_matrices(a.handle, static_cast<uint32_t>(s), a.skin_sizes[s], &n, a.skin_raw[s].data());
        if (r != COMOCAP_SUCCESS) return h->fail(r, "comocap_renderer_draw: avatar " + std::to_string(i) + ": " + comocap_avatar_last_error(a.handle));
        for (uint32_t k = 0; k < a.skin_sizes[s]; ++k) a.skinning[off + k] = Eigen::Map<const Eigen::Matrix4f>(&a.skin_raw[s][k * 16]);
        off += a.skin_sizes[s];
      }
      render::AvatarInstance& inst = h->instances[drawn++];
      inst = render::AvatarInstance{};
      inst.avatar = a.id;
      inst.skin_matrices = a.skinning.data(), inst.skin_matrix_count = a.skinning.size();
      inst.node_world = a.world.data(), inst.node_world_count = a.world.size();
      inst.tint = a.tint;
    }
    h->markers.clear();
    for (uint32_t k = 0; k < f->marker_count; ++k) {
      const comocap_render_marker& m = f->markers[k];
      if (!finite(m.position, 3) || !finite(m.covariance, 9))
        return h->fail(COMOCAP_ERROR_NOT_FINITE, "comocap_renderer_draw: marker " + std::to_string(k) + " is not finite");
      render::TransceiverMarker t;
      t.position = Eigen::Vector3f(m.position[0], m.position[1], m.position[2]);
      t.covariance = Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>(m.covariance);
      t.user = static_cast<int>(m.user);
      t.environment = m.environment != 0;
      h->markers.push_back(t);
    }
    h->links.clear();
    for (uint32_t k = 0; k < f->link_count; ++k) {
      const comocap_render_link& l = f->links[k];
      if (l.kind > 2) return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_draw: link " + std::to_string(k) + " has kind " + std::to_string(l.kind) + " (0..2)");
      if (!finite(l.from, 3) || !finite(l.to, 3))
        return h->fail(COMOCAP_ERROR_NOT_FINITE, "comocap_renderer_draw: link " + std::to_string(k) + " is not finite");
      render::MeasurementLink m;
      m.from = Eigen::Vector3f(l.from[0], l.from[1], l.from[2]);
      m.to = Eigen::Vector3f(l.to[0], l.to[1], l.to[2]);
      m.kind = static_cast<render::LinkKind>(l.kind);
      h->links.push_back(m);
    }
    render::Scene scene;
    const Eigen::Vector3f focus(f->focus[0], f->focus[1], f->focus[2]);
    const Eigen::Vector3f across(f->across[0], f->across[1], f->across[2]);
    scene.camera = render::camera_preset(static_cast<render::CameraPreset>(f->camera), focus, f->extent,
                                         across.norm() > 1e-6f ? across.normalized() : Eigen::Vector3f::UnitZ());
    scene.avatars = h->instances.data(), scene.avatar_count = drawn;
    scene.markers = h->markers.data(), scene.marker_count = h->markers.size();
    scene.links = h->links.data(), scene.link_count = h->links.size();
    scene.overlays = (h->markers.empty() ? 0u : render::kOverlayTransceivers | render::kOverlayEllipsoids) |
                     (h->links.empty() ? 0u : render::kOverlayLinks);
    scene.floor = f->floor != 0;
    Status s = h->gl().make_current();
    if (!s) return h->fail(s);
    s = h->renderer->draw(scene);
    if (!s) return h->fail(s);
    h->drawn = true;
    return h->ok();
  });
}

COMOCAP_API comocap_result comocap_renderer_read_pixels(comocap_renderer h_h, uint32_t capacity, uint32_t* out_size,
                                                        uint8_t* out_pixels) {
  RendererObject* h = resolve<RendererObject>(h_h);
  if (h == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(h, [&]() -> comocap_result {
    if (out_size == nullptr) return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_read_pixels: out_size is NULL");
    const size_t bytes = static_cast<size_t>(h->renderer->width()) * h->renderer->height() * 4;
    *out_size = static_cast<uint32_t>(bytes);
    if (out_pixels == nullptr) return h->ok();
    if (capacity < bytes)
      return h->fail(COMOCAP_ERROR_SIZE_INSUFFICIENT, "comocap_renderer_read_pixels: " + std::to_string(bytes) + " bytes needed");
    if (!h->drawn) return h->fail(COMOCAP_ERROR_CALL_ORDER, "comocap_renderer_read_pixels: nothing drawn yet");
    Status s = h->gl().make_current();
    if (s) s = h->renderer->read_color(&h->image);  // reuses its storage
    if (!s) return h->fail(s);
    std::memcpy(out_pixels, h->image.rgba.data(), bytes);
    return h->ok();
  });
}

COMOCAP_API comocap_result comocap_renderer_get_shader_dir(comocap_renderer h_h, const char** out_dir) {
  RendererObject* h = resolve<RendererObject>(h_h);
  if (h == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(h, [&]() -> comocap_result {
    if (out_dir == nullptr) return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_get_shader_dir: out_dir is NULL");
    *out_dir = h->renderer->shader_dir().c_str();
    return h->ok();
  });
}

COMOCAP_API comocap_result comocap_render_write_png(const char* path, int32_t width, int32_t height, const uint8_t* rgba) {
  std::string message;
  const comocap_result r = guard(nullptr, [&]() -> comocap_result {
    if (path == nullptr || rgba == nullptr) return message = "comocap_render_write_png: path or rgba is NULL", COMOCAP_ERROR_INVALID_ARGUMENT;
    if (width < 1 || height < 1 || width > 16384 || height > 16384)
      return message = "comocap_render_write_png: " + std::string(path) + ": size " + std::to_string(width) + "x" +
                       std::to_string(height) + " is outside 1..16384",
             COMOCAP_ERROR_INVALID_ARGUMENT;
    render::Image image;
    image.width = width, image.height = height;
    image.rgba.assign(rgba, rgba + static_cast<size_t>(width) * height * 4);
    const Status s = render::write_png(path, image);
    if (!s) return message = s.message(), s.code();
    return COMOCAP_SUCCESS;
  });
  return thread_outcome(r, message);
}

COMOCAP_API comocap_result comocap_renderer_present(comocap_renderer h_h) {
  RendererObject* h = resolve<RendererObject>(h_h);
  if (h == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(h, [&]() -> comocap_result {
    if (!h->window) return h->fail(COMOCAP_ERROR_CALL_ORDER, "comocap_renderer_present: an off-screen renderer has no window");
    Status s = h->window->make_current();
    if (!s) return h->fail(s);
    int w = 0, ht = 0;
    h->window->framebuffer_size(&w, &ht);
    h->renderer->present(w, ht);
    h->window->swap_buffers();
    h->window->poll_events();
    return h->ok();
  });
}

COMOCAP_API comocap_bool32 comocap_renderer_should_close(comocap_renderer h_h) {
  RendererObject* h = resolve<RendererObject>(h_h);
  if (h == nullptr || !h->window) return COMOCAP_FALSE;
  return h->window->should_close() ? COMOCAP_TRUE : COMOCAP_FALSE;
}

COMOCAP_API comocap_result comocap_renderer_poll_keys(comocap_renderer h_h, uint32_t capacity, uint32_t* out_count,
                                                      int32_t* out_keys) {
  RendererObject* h = resolve<RendererObject>(h_h);
  if (h == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(h, [&]() -> comocap_result {
    if (out_count == nullptr || (capacity > 0 && out_keys == nullptr))
      return h->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_renderer_poll_keys: out_count or out_keys is NULL");
    if (!h->window) return h->fail(COMOCAP_ERROR_CALL_ORDER, "comocap_renderer_poll_keys: an off-screen renderer has no window");
    h->window->poll_events();
    const uint32_t queued = static_cast<uint32_t>(h->keys.size());
    *out_count = queued;
    if (capacity == 0) return h->ok();
    if (capacity < queued) {
      return h->fail(COMOCAP_ERROR_SIZE_INSUFFICIENT, "comocap_renderer_poll_keys: capacity " + std::to_string(capacity) +
                                                          " < " + std::to_string(queued) + " queued keys");
    }
    for (uint32_t n = 0; n < queued; ++n) {
      out_keys[n] = h->keys.front();
      h->keys.pop_front();
    }
    return h->ok();
  });
}

}  // extern "C"
