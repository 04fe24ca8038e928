// `comocap render`: draws frames of posed avatars (and optionally the tracking overlays) off-screen
// with OSMesa and writes them as PNG, plus a contact sheet of all of them.
//
//   comocap render --avatar A.glb,B.vrm (--recording REC | --scenario NAME) [--frames A:B]
//                  [--size WxH] [--camera front|side|top|contact] [--overlay transceivers,ellipsoids,links]
//                  --out DIR
//
// Frames come from a render::FrameSource. Scenario "handshake": the simulator's two-person CMU scene
// (subjects 18 and 19, right wrists aligned to 0.12 m, 13 transceivers each, room4, 2 mm noise,
// 120 Hz), tracked by the comocap filter, each person calibrated and solved from the filter's
// estimates, the avatars retargeted onto them with contacts (as `comocap bench retarget` does);
// its overlays are the filter's estimates, covariances and each cycle's ranges. Scenario "reach" is
// the renderer's own kinematic sequence. --recording is refused: not done yet.
#include "command.hpp"

#if COMOCAP_HAVE_RENDER
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "avatar/gltf_import.hpp"
#include "filter/tracker.hpp"
#include "render/context.hpp"
#include "render/frame_source.hpp"
#include "render/image.hpp"
#include "render/renderer.hpp"
#include "retarget/bvh_reference.hpp"
#include "retarget/room.hpp"
#include "sim/motion.hpp"
#include "sim/placement.hpp"
#include "sim/scenario.hpp"

namespace {

using namespace comocap;
using namespace comocap::render;

struct RenderOptions {
  std::vector<std::string> avatars;
  std::string recording, scenario, frames, size = "512x512", camera = "front", overlay, out;
  int reach_frames = 48;
};

// The simulator's handshake, tracked and retargeted. Frames must be asked for in increasing order
// (the person solvers are sequential); everything else is computed at creation.
class HandshakeSource final : public FrameSource {
 public:
  static Status create(const std::vector<const avatar::Model*>& models, std::unique_ptr<FrameSource>* out);
  size_t frame_count() const override { return frames_ - first_; }
  double frame_rate() const override { return rate_; }
  Status frame(size_t index, FrameData* out) override;

 private:
  static constexpr double kSettleS = 0.5, kCalibrationEndS = 1.5;
  sim::MotionSet motion_;
  std::vector<retarget::Site> sites_;
  std::vector<retarget::Observation> obs_;  // frames x 2 users x sites (filter estimates)
  std::vector<Eigen::Vector3f> env_;        // environment transceiver positions
  std::vector<std::pair<uint32_t, uint32_t>> pairs_;  // every cycle's ranged pairs, by frame
  std::vector<size_t> pair_offset_;         // frames + 1
  std::unique_ptr<retarget::Room> room_;
  size_t frames_ = 0, first_ = 0, next_ = 0;  // next_: the next frame the solvers have not seen
  double rate_ = 120.0;
  std::vector<uint32_t> marker_ids_;  // per frame, reused
};

Status HandshakeSource::create(const std::vector<const avatar::Model*>& models, std::unique_ptr<FrameSource>* out) {
  if (models.size() != 2) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "the handshake scenario needs exactly two avatars");
  auto src = std::unique_ptr<HandshakeSource>(new HandshakeSource());
  const std::string dir = std::string(COMOCAP_SOURCE_DIR) + "/samples/data/mocap/cmu";
  const sim::Placement placement = sim::default_placement();
  COMOCAP_RETURN_IF_ERROR(sim::motion_from_bvh_pair(dir + "/18_01.bvh", dir + "/19_01.bvh", sim::kCmuUnitM, placement, &src->motion_));
  COMOCAP_RETURN_IF_ERROR(sim::align_pair(&src->motion_, "right_wrist", 0.12));
  sim::Layout layout;
  COMOCAP_RETURN_IF_ERROR(sim::make_layout("room4", &layout));
  for (const auto& e : layout.transceivers) src->env_.push_back(e.position.cast<float>());
  COMOCAP_RETURN_IF_ERROR(retarget::sites_from_placement(placement, &src->sites_));
  const size_t S = src->sites_.size();
  src->frames_ = src->motion_.times.size();
  if (src->frames_ < 2) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "handshake: the motion has fewer than 2 frames");
  sim::ScenarioOptions so;
  so.rate_hz = src->rate_ = 1.0 / (src->motion_.times[1] - src->motion_.times[0]);
  so.noise_sigma_m = 0.002;
  std::unique_ptr<sim::Scenario> scenario;
  COMOCAP_RETURN_IF_ERROR(sim::Scenario::create(src->motion_, layout, so, &scenario));
  std::unique_ptr<filter::Tracker> tracker;
  filter::TrackerConfig tc;
  tc.method = filter::Method::Comocap;
  COMOCAP_RETURN_IF_ERROR(filter::Tracker::create(scenario->rig(), tc, &tracker));
  src->obs_.assign(src->frames_ * 2 * S, retarget::Observation{});
  src->pair_offset_.assign(src->frames_ + 1, 0);
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> by_frame(src->frames_);
  while (scenario->step()) {
    for (const auto& m : scenario->ranges()) (void)tracker->push_range(m);  // gating is the filter's business
    COMOCAP_RETURN_IF_ERROR(tracker->advance(scenario->time()));
    const long f = std::lround(scenario->time() * so.rate_hz);
    if (f < 0 || f >= static_cast<long>(src->frames_)) continue;
    for (const auto& m : scenario->ranges()) by_frame[f].push_back({m.from, m.to});
    for (size_t b = 0; b < scenario->body_ids().size(); ++b) {
      const int u = scenario->body_user()[b];
      const size_t i = b - static_cast<size_t>(scenario->body_slot(u, 0));
      filter::TransceiverEstimate e;
      retarget::Observation& o = src->obs_[(static_cast<size_t>(f) * 2 + u) * S + i];
      o.valid = tracker->estimate(scenario->body_ids()[b], &e) && e.initialised;
      o.position = e.position;
      o.covariance = e.covariance;
    }
  }
  for (size_t f = 0; f < src->frames_; ++f) {
    src->pairs_.insert(src->pairs_.end(), by_frame[f].begin(), by_frame[f].end());
    src->pair_offset_[f + 1] = src->pairs_.size();
  }
  src->room_ = std::make_unique<retarget::Room>();
  for (int u = 0; u < 2; ++u) src->room_->add_person(src->sites_);
  for (int u = 0; u < 2; ++u) {
    std::unique_ptr<retarget::AvatarRetargeter> r;
    COMOCAP_RETURN_IF_ERROR(retarget::AvatarRetargeter::create(*models[u], &r));
    src->room_->add_avatar(u, std::move(r));
  }
  // Calibrate each person on [0.5 s, 1.5 s) of the filter's estimates, then solve from 0.5 s.
  const auto& times = src->motion_.times;
  while (src->first_ < src->frames_ && times[src->first_] < kSettleS - 1e-9) ++src->first_;
  for (int u = 0; u < 2; ++u) {
    std::vector<retarget::Observation> window;
    int n = 0;
    for (size_t f = src->first_; f < src->frames_ && times[f] < kCalibrationEndS; f += 4, ++n)
      window.insert(window.end(), src->obs_.begin() + (f * 2 + u) * S, src->obs_.begin() + (f * 2 + u + 1) * S);
    COMOCAP_RETURN_IF_ERROR(src->room_->person(u).calibrate(window, n));
    src->room_->person(u).set_pose(src->room_->person(u).pose());
  }
  src->next_ = src->first_;
  *out = std::move(src);
  return Status::ok();
}

Status HandshakeSource::frame(size_t index, FrameData* out) {
  const size_t f = first_ + index;
  if (f >= frames_) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "handshake: frame " + std::to_string(index) + " out of range");
  if (f + 1 < next_) return Status(COMOCAP_ERROR_CALL_ORDER, "handshake: frames must be asked for in increasing order");
  const size_t S = sites_.size();
  for (; next_ <= f; ++next_) {
    for (int u = 0; u < 2; ++u) COMOCAP_RETURN_IF_ERROR(room_->person(u).solve(&obs_[(next_ * 2 + u) * S]));
    room_->pose_avatars();
  }
  out->time = motion_.times[f];
  out->skinning.resize(2), out->node_world.resize(2), out->room_from_avatar.assign(2, Eigen::Matrix4f::Identity());
  for (int a = 0; a < 2; ++a) {
    const retarget::AvatarRetargeter& r = room_->avatar(a);
    out->skinning[a].clear();
    for (size_t k = 0; k < r.skin_count(); ++k) out->skinning[a].insert(out->skinning[a].end(), r.skinning(k).begin(), r.skinning(k).end());
    out->node_world[a].resize(r.node_count());
    for (size_t n = 0; n < r.node_count(); ++n) out->node_world[a][n] = r.world_matrix(n).cast<float>();
  }
  // Overlays: the filter's estimates with covariances, the room transceivers, this cycle's ranges.
  out->markers.clear();
  std::vector<uint32_t>& ids = marker_ids_;
  ids.clear();
  for (int u = 0; u < 2; ++u)
    for (size_t i = 0; i < S; ++i) {
      const retarget::Observation& o = obs_[(f * 2 + u) * S + i];
      if (!o.valid) continue;
      TransceiverMarker m;
      m.position = o.position.cast<float>();
      m.covariance = (0.5 * (o.covariance + o.covariance.transpose())).cast<float>();
      m.user = u;
      out->markers.push_back(m);
      ids.push_back(static_cast<uint32_t>((u + 1) * 100 + i));
    }
  for (size_t e = 0; e < env_.size(); ++e) {
    TransceiverMarker m;
    m.position = env_[e];
    m.environment = true;
    out->markers.push_back(m);
    ids.push_back(static_cast<uint32_t>(1000 + e));
  }
  out->links.clear();
  auto find = [&](uint32_t id) -> int {
    for (size_t k = 0; k < ids.size(); ++k)
      if (ids[k] == id) return static_cast<int>(k);
    return -1;
  };
  for (size_t k = pair_offset_[f]; k < pair_offset_[f + 1]; ++k) {
    const int a = find(pairs_[k].first), b = find(pairs_[k].second);
    if (a < 0 || b < 0) continue;  // a transceiver the filter has not initialised yet
    const TransceiverMarker &ma = out->markers[a], &mb = out->markers[b];
    const LinkKind kind = ma.environment || mb.environment ? LinkKind::Environment
                          : ma.user == mb.user            ? LinkKind::IntraUser
                                                          : LinkKind::InterUser;
    out->links.push_back({ma.position, mb.position, kind});
  }
  // Cameras: both people in view; the contact camera on the right hands' midpoint (the tracked
  // contact when there is one), looking across the line between the two people.
  const Eigen::Vector3f hips0 = room_->person(0).world().position[retarget::kHips].cast<float>();
  const Eigen::Vector3f hips1 = room_->person(1).world().position[retarget::kHips].cast<float>();
  out->focus = Eigen::Vector3f(0.5f * (hips0.x() + hips1.x()), 0.9f, 0.5f * (hips0.z() + hips1.z()));
  out->extent = std::max(2.2f, (hips0 - hips1).norm() + 1.2f);
  const Eigen::Vector3f between(hips1.x() - hips0.x(), 0.0f, hips1.z() - hips0.z());
  out->contact_across = between.norm() > 1e-3f ? Eigen::Vector3f(-between.z(), 0.0f, between.x()).normalized() : Eigen::Vector3f::UnitZ();
  out->has_contact = true;
  const Vec3 hand0 = room_->avatar(0).hand_position(1), hand1 = room_->avatar(1).hand_position(1);
  out->contact = (0.5 * (hand0 + hand1)).cast<float>();
  out->contact_extent = std::max(0.6f, static_cast<float>((hand0 - hand1).norm()) + 0.4f);  // both hands in view
  for (const retarget::Contact& c : room_->contacts())
    if (c.weight > 0) out->contact = c.point.cast<float>();
  return Status::ok();
}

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
    return failure("--recording is not available yet: the renderer has no frame source for recordings "
                   "(" + o.recording + " was not read); use --scenario handshake or reach");
  if (o.scenario != "reach" && o.scenario != "handshake")
    return bad_input("unknown scenario \"" + o.scenario + "\" (expected handshake or reach)");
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
  if (o.scenario == "reach")
    s = make_reach_source(model_ptrs, static_cast<size_t>(o.reach_frames), 30.0, &source);
  else
    s = HandshakeSource::create(model_ptrs, &source);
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
  // The contact sheet shows at most 48 frames, evenly spread over the range; only those are kept.
  const size_t count = last - first + 1, shown = std::min<size_t>(count, 48);
  std::vector<size_t> keep;
  for (size_t k = 0; k < shown; ++k) keep.push_back(first + (shown > 1 ? k * (count - 1) / (shown - 1) : 0));
  std::vector<Image> frames;
  Image image;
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
      scene.camera = camera_preset(preset, data.contact, data.contact_extent, data.contact_across);
    else
      scene.camera = camera_preset(preset == CameraPreset::Contact ? CameraPreset::Front : preset, data.focus, data.extent);
    scene.avatars = inst.data(), scene.avatar_count = inst.size();
    scene.markers = data.markers.data(), scene.marker_count = data.markers.size();
    scene.links = data.links.data(), scene.link_count = data.links.size();
    scene.overlays = overlays;
    s = renderer->draw(scene);
    if (!s) return failure("frame " + std::to_string(f) + ": " + s.message());
    s = renderer->read_color(&image);
    if (!s) return failure(s.message());
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%05zu.png", f);
    s = write_png((std::filesystem::path(o.out) / name).string(), image);
    if (!s) return failure(s.message());
    if (std::find(keep.begin(), keep.end(), f) != keep.end()) frames.push_back(image);
  }
  Image sheet;
  const int columns = frames.size() < 4 ? static_cast<int>(frames.size()) : (frames.size() <= 16 ? 4 : 8);
  s = contact_sheet(frames, columns, std::max(64, std::min(width, 2048 / columns)), &sheet);
  if (!s) return failure(s.message());
  const std::string sheet_path = (std::filesystem::path(o.out) / "contact_sheet.png").string();
  s = write_png(sheet_path, sheet);
  if (!s) return failure(s.message());
  std::printf("wrote %zu frames (%s, %dx%d, camera %s) to %s and %s (%zu frames)\n", count, context->gl_renderer().c_str(),
              width, height, camera_preset_name(preset), o.out.c_str(), sheet_path.c_str(), frames.size());
  return tool::kExitOk;
}

const tool::Register kRender("", "render", "draw posed avatars off-screen to PNG frames and a contact sheet",
                             [](CLI::App& sub) {
  auto o = std::make_shared<RenderOptions>();
  sub.add_option("--avatar", o->avatars, "glTF/VRM avatars, comma separated")->delimiter(',');
  sub.add_option("--recording", o->recording, "a comocap recording (not available yet)");
  sub.add_option("--scenario", o->scenario, "handshake (simulated, tracked, retargeted) or reach (kinematic)");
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
