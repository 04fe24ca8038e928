// `comocap view`: the interactive GLFW viewer. Drag with the left button to orbit, scroll to zoom,
// close the window (or Esc via the window manager) to quit. Two avatars play the renderer's "reach"
// sequence in a loop; one avatar stands with bent arms. --frames N quits after N frames (tests).
#include "command.hpp"

#if COMOCAP_HAVE_RENDER
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "avatar/gltf_import.hpp"
#include "lab/frame_source.hpp"
#include "render/context.hpp"
#include "render/pose.hpp"
#include "render/renderer.hpp"

namespace {

using namespace comocap;
using namespace comocap::render;

struct ViewOptions {
  std::vector<std::string> avatars;
  std::string overlay = "transceivers,links";
  long frames = 0;  // 0: until the window closes
  int width = 960, height = 720;
};

int run_view(const ViewOptions& o) {
  unsigned overlays = 0;
  Status s = parse_overlays(o.overlay, &overlays);
  if (!s || o.avatars.empty() || o.avatars.size() > 2) {
    std::fprintf(stderr, "comocap view: %s\n", s ? "give one or two avatars with --avatar" : s.message().c_str());
    return tool::kExitBadInput;
  }
  std::vector<avatar::Model> models(o.avatars.size());
  for (size_t i = 0; i < models.size(); ++i) {
    s = avatar::load_avatar(o.avatars[i], &models[i]);
    if (!s) {
      std::fprintf(stderr, "comocap view: %s\n", s.message().c_str());
      return tool::kExitBadInput;
    }
  }
  std::unique_ptr<WindowContext> window;
  WindowOptions wo;
  wo.width = o.width, wo.height = o.height, wo.title = "comocap view";
  s = create_window_context(wo, &window);
  if (!s) {
    std::fprintf(stderr, "comocap view: %s\n", s.message().c_str());
    return tool::kExitFailure;
  }
  RendererOptions ro;
  ro.width = o.width, ro.height = o.height;
  std::unique_ptr<Renderer> renderer;
  s = Renderer::create(*window, ro, &renderer);
  if (!s) {
    std::fprintf(stderr, "comocap view: %s\n", s.message().c_str());
    return tool::kExitFailure;
  }
  std::vector<int> ids(models.size());
  for (size_t i = 0; i < models.size(); ++i) {
    s = renderer->add_avatar(models[i], &ids[i]);
    if (!s) {
      std::fprintf(stderr, "comocap view: %s\n", s.message().c_str());
      return tool::kExitBadInput;
    }
  }
  std::unique_ptr<FrameSource> source;
  FrameData data;
  if (models.size() == 2) {
    s = make_reach_source({&models[0], &models[1]}, 90, 30.0, &source);
    if (!s) {
      std::fprintf(stderr, "comocap view: %s\n", s.message().c_str());
      return tool::kExitBadInput;
    }
  } else {
    std::vector<Eigen::Matrix4f> local;
    rest_local_matrices(models[0], &local);
    data.node_world.resize(1), data.skinning.resize(1), data.room_from_avatar = {Eigen::Matrix4f::Identity()};
    (void)world_matrices(models[0], local, &data.node_world[0]);
    (void)bend_arms(models[0], ArmBend{}, &local, &data.node_world[0]);
    skinning_matrices(models[0], data.node_world[0], &data.skinning[0]);
  }
  std::printf("comocap view: %s, %s; drag to orbit, scroll to zoom\n", window->gl_renderer().c_str(),
              window->gl_version().c_str());
  std::vector<AvatarInstance> inst(models.size());
  double yaw = 0.0, pitch = 0.15, zoom = 1.0;
  for (long frame = 0; !window->should_close() && (o.frames == 0 || frame < o.frames); ++frame) {
    window->poll_events();
    double dx = 0, dy = 0, scroll = 0;
    window->take_input(&dx, &dy, &scroll);
    yaw -= 0.01 * dx;
    pitch = std::clamp(pitch + 0.01 * dy, -0.2, 1.4);
    zoom = std::clamp(zoom * std::pow(0.9, scroll), 0.2, 5.0);
    if (source) {
      // Play forwards, hold the touch for a second, start again.
      const size_t n = source->frame_count(), k = static_cast<size_t>(frame % long(n + 30));
      s = source->frame(std::min(k, n - 1), &data);
      if (!s) {
        std::fprintf(stderr, "comocap view: %s\n", s.message().c_str());
        return tool::kExitFailure;
      }
    }
    for (size_t i = 0; i < models.size(); ++i) {
      inst[i].avatar = ids[i];
      inst[i].skin_matrices = data.skinning[i].data(), inst[i].skin_matrix_count = data.skinning[i].size();
      inst[i].node_world = data.node_world[i].data(), inst[i].node_world_count = data.node_world[i].size();
      inst[i].room_from_avatar = data.room_from_avatar[i];
    }
    Scene scene;
    scene.camera = camera_preset(CameraPreset::Front, data.focus, data.extent * float(zoom));
    const Eigen::Vector3f offset = scene.camera.eye - scene.camera.target;
    const float r = offset.norm();
    scene.camera.eye = scene.camera.target + r * Eigen::Vector3f(float(std::sin(yaw) * std::cos(pitch)), float(std::sin(pitch)),
                                                                 float(std::cos(yaw) * std::cos(pitch)));
    scene.avatars = inst.data(), scene.avatar_count = inst.size();
    scene.markers = data.markers.data(), scene.marker_count = data.markers.size();
    scene.links = data.links.data(), scene.link_count = data.links.size();
    scene.overlays = overlays;
    int fw = 0, fh = 0;
    window->framebuffer_size(&fw, &fh);
    if (fw > 0 && fh > 0 && (fw != renderer->width() || fh != renderer->height())) (void)renderer->resize(fw, fh);
    s = renderer->draw(scene);
    if (!s) {
      std::fprintf(stderr, "comocap view: %s\n", s.message().c_str());
      return tool::kExitFailure;
    }
    renderer->present(fw, fh);
    window->swap_buffers();
  }
  return tool::kExitOk;
}

const tool::Register kView("", "view", "show avatars in a window (GLFW; needs a display)", [](CLI::App& sub) {
  auto o = std::make_shared<ViewOptions>();
  sub.add_option("--avatar", o->avatars, "one or two glTF/VRM avatars, comma separated")->delimiter(',')->required();
  sub.add_option("--overlay", o->overlay, "any of transceivers,ellipsoids,links (default transceivers,links)");
  sub.add_option("--frames", o->frames, "quit after this many frames (0: when the window closes)")->check(CLI::Range(0L, 100000000L));
  sub.add_option("--width", o->width, "window width")->check(CLI::Range(1, 8192));
  sub.add_option("--height", o->height, "window height")->check(CLI::Range(1, 8192));
  return std::function<int()>([o] { return run_view(*o); });
});

}  // namespace
#else
#include <cstdio>
namespace {
const comocap::tool::Register kView("", "view", "(not built: COMOCAP_BUILD_RENDER=OFF)", [](CLI::App&) {
  return std::function<int()>([] {
    std::fprintf(stderr, "comocap view: this build has no renderer (COMOCAP_BUILD_RENDER=OFF)\n");
    return comocap::tool::kExitFailure;
  });
});
}  // namespace
#endif
