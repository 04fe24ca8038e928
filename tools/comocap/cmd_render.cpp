// `comocap render`: draws frames of posed avatars (and optionally the tracking overlays) off-screen
// with OSMesa and writes them as PNG, plus a contact sheet of all of them.
//
//   comocap render --avatar A.glb,B.vrm (--recording REC | --scenario NAME) [--frames A:B]
//                  [--size WxH] [--camera front|side|top|contact] [--overlay transceivers,ellipsoids,links]
//                  --out DIR
//
// Frames come from a render::FrameSource. Scenario "reach" is the renderer's own kinematic source.
// Scenario "handshake" (the simulator's two-person scene) and --recording need posed avatars from
// the retargeting layer, which this build does not have: they are refused with that reason.
#include "command.hpp"

#if COMOCAP_HAVE_RENDER
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "avatar/gltf_import.hpp"
#include "render/context.hpp"
#include "render/frame_source.hpp"
#include "render/image.hpp"
#include "render/renderer.hpp"

namespace {

using namespace comocap;
using namespace comocap::render;

struct RenderOptions {
  std::vector<std::string> avatars;
  std::string recording, scenario, frames, size = "512x512", camera = "front", overlay, out;
  int reach_frames = 48;
};

int bad_input(const std::string& message) {
  std::fprintf(stderr, "comocap render: %s\n", message.c_str());
  return tool::kExitBadInput;
}

int failure(const std::string& message) {
  std::fprintf(stderr, "comocap render: %s\n", message.c_str());
  return tool::kExitFailure;
}

bool parse_size(const std::string& text, int* w, int* h) {
  size_t x = text.find('x');
  if (x == std::string::npos || x == 0 || x + 1 >= text.size()) return false;
  try {
    size_t used = 0;
    const long a = std::stol(text.substr(0, x), &used);
    if (used != x) return false;
    const long b = std::stol(text.substr(x + 1), &used);
    if (used != text.size() - x - 1) return false;
    if (a < 0 || b < 0 || a > 1000000 || b > 1000000) return false;
    *w = static_cast<int>(a), *h = static_cast<int>(b);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

// "A:B" (inclusive), "A" (one frame) or empty (all).
bool parse_frames(const std::string& text, size_t count, size_t* first, size_t* last) {
  if (text.empty()) {
    *first = 0, *last = count - 1;
    return true;
  }
  try {
    const size_t colon = text.find(':');
    size_t used = 0;
    const long a = std::stol(text.substr(0, colon), &used);
    if (used != (colon == std::string::npos ? text.size() : colon)) return false;
    long b = a;
    if (colon != std::string::npos) {
      b = std::stol(text.substr(colon + 1), &used);
      if (used != text.size() - colon - 1) return false;
    }
    if (a < 0 || b < a || static_cast<size_t>(b) >= count) return false;
    *first = static_cast<size_t>(a), *last = static_cast<size_t>(b);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

int run_render(const RenderOptions& o) {
  // ---- arguments first: nothing is loaded or written for a bad command line ----
  if (o.recording.empty() == o.scenario.empty())
    return bad_input("give exactly one of --recording REC and --scenario NAME");
  if (!o.recording.empty())
    return failure("--recording is not available yet: rendering a recording needs posed avatars from the "
                   "retargeting layer, which this build does not have (" + o.recording + " was not read)");
  if (o.scenario == "handshake")
    return failure("--scenario handshake is not available yet: it needs the simulator's handshake scene "
                   "retargeted onto the avatars, and this build has no retargeting layer; "
                   "--scenario reach renders the renderer's own kinematic two-avatar sequence");
  if (o.scenario != "reach") return bad_input("unknown scenario \"" + o.scenario + "\" (expected handshake or reach)");
  int width = 0, height = 0;
  if (!parse_size(o.size, &width, &height)) return bad_input("--size \"" + o.size + "\" is not WxH (e.g. 512x512)");
  if (width < 1 || height < 1 || width > kMaxImageSize || height > kMaxImageSize)
    return bad_input("--size " + o.size + " is outside 1.." + std::to_string(kMaxImageSize) + " per side");
  CameraPreset preset;
  Status s = parse_camera_preset(o.camera, &preset);
  if (!s) return bad_input(s.message());
  unsigned overlays = 0;
  s = parse_overlays(o.overlay, &overlays);
  if (!s) return bad_input(s.message());
  if (o.out.empty()) return bad_input("--out DIR is required");
  if (o.avatars.empty()) return bad_input("--avatar FILE[,FILE] is required");

  std::vector<avatar::Model> models(o.avatars.size());
  for (size_t i = 0; i < o.avatars.size(); ++i) {
    s = avatar::load_avatar(o.avatars[i], &models[i]);
    if (!s) return bad_input(s.message());
  }
  std::vector<const avatar::Model*> model_ptrs;
  for (const auto& m : models) model_ptrs.push_back(&m);
  std::unique_ptr<FrameSource> source;
  s = make_reach_source(model_ptrs, static_cast<size_t>(o.reach_frames), 30.0, &source);
  if (!s) return bad_input(s.message());
  size_t first = 0, last = 0;
  if (!parse_frames(o.frames, source->frame_count(), &first, &last))
    return bad_input("--frames \"" + o.frames + "\" is not A:B within 0:" + std::to_string(source->frame_count() - 1));

  // ---- render ----
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  if (ec) return failure("cannot create " + o.out + ": " + ec.message());
  std::unique_ptr<GlContext> context;
  s = create_osmesa_context(OsmesaOptions{}, &context);
  if (!s) return failure(s.message());
  RendererOptions ro;
  ro.width = width, ro.height = height;
  std::unique_ptr<Renderer> renderer;
  s = Renderer::create(*context, ro, &renderer);
  if (!s) return failure(s.message());
  std::vector<int> ids(models.size());
  for (size_t i = 0; i < models.size(); ++i) {
    s = renderer->add_avatar(models[i], &ids[i]);
    if (!s) return bad_input(s.message());
  }
  FrameData data;
  std::vector<AvatarInstance> inst(models.size());
  std::vector<Image> frames;
  for (size_t f = first; f <= last; ++f) {
    s = source->frame(f, &data);
    if (!s) return failure(s.message());
    for (size_t i = 0; i < models.size(); ++i) {
      inst[i].avatar = ids[i];
      inst[i].skin_matrices = data.skinning[i].data(), inst[i].skin_matrix_count = data.skinning[i].size();
      inst[i].node_world = data.node_world[i].data(), inst[i].node_world_count = data.node_world[i].size();
      inst[i].room_from_avatar = data.room_from_avatar[i];
    }
    Scene scene;
    if (preset == CameraPreset::Contact && data.has_contact)
      scene.camera = camera_preset(preset, data.contact, 0.6f, data.contact_across);
    else
      scene.camera = camera_preset(preset == CameraPreset::Contact ? CameraPreset::Front : preset, data.focus, data.extent);
    scene.avatars = inst.data(), scene.avatar_count = inst.size();
    scene.markers = data.markers.data(), scene.marker_count = data.markers.size();
    scene.links = data.links.data(), scene.link_count = data.links.size();
    scene.overlays = overlays;
    s = renderer->draw(scene);
    if (!s) return failure("frame " + std::to_string(f) + ": " + s.message());
    frames.emplace_back();
    s = renderer->read_color(&frames.back());
    if (!s) return failure(s.message());
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%05zu.png", f);
    s = write_png((std::filesystem::path(o.out) / name).string(), frames.back());
    if (!s) return failure(s.message());
  }
  Image sheet;
  const int columns = frames.size() < 4 ? static_cast<int>(frames.size()) : (frames.size() <= 16 ? 4 : 8);
  s = contact_sheet(frames, columns, std::max(64, std::min(width, 2048 / columns)), &sheet);
  if (!s) return failure(s.message());
  const std::string sheet_path = (std::filesystem::path(o.out) / "contact_sheet.png").string();
  s = write_png(sheet_path, sheet);
  if (!s) return failure(s.message());
  std::printf("wrote %zu frames (%s, %dx%d, camera %s) to %s and %s\n", frames.size(), context->gl_renderer().c_str(),
              width, height, camera_preset_name(preset), o.out.c_str(), sheet_path.c_str());
  return tool::kExitOk;
}

const tool::Register kRender("", "render", "draw posed avatars off-screen to PNG frames and a contact sheet",
                             [](CLI::App& sub) {
  auto o = std::make_shared<RenderOptions>();
  sub.add_option("--avatar", o->avatars, "glTF/VRM avatars, comma separated")->delimiter(',');
  sub.add_option("--recording", o->recording, "a comocap recording (needs retargeting: not available yet)");
  sub.add_option("--scenario", o->scenario, "reach (kinematic, built in) or handshake (needs retargeting: not available yet)");
  sub.add_option("--frames", o->frames, "A:B, inclusive (default: all)");
  sub.add_option("--size", o->size, "WxH (default 512x512)");
  sub.add_option("--camera", o->camera, "front, side, top or contact (default front)");
  sub.add_option("--overlay", o->overlay, "any of transceivers,ellipsoids,links");
  sub.add_option("--reach-frames", o->reach_frames, "frames in the reach scenario (default 48)")->check(CLI::Range(1, 100000));
  sub.add_option("--out", o->out, "output directory");
  return std::function<int()>([o] { return run_render(*o); });
});

}  // namespace
#else
#include <cstdio>
namespace {
const comocap::tool::Register kRender("", "render", "(not built: COMOCAP_BUILD_RENDER=OFF)", [](CLI::App&) {
  return std::function<int()>([] {
    std::fprintf(stderr, "comocap render: this build has no renderer (COMOCAP_BUILD_RENDER=OFF)\n");
    return comocap::tool::kExitFailure;
  });
});
}  // namespace
#endif
