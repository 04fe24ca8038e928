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
// the renderer's own kinematic sequence. --recording REC: the recording run through the filter one
// recorded step a frame, each user's transceivers matched to body sites by name, then the same.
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
#include "filter/tracker_sink.hpp"
#include "io/ingest.hpp"
#include "io/source.hpp"
#include "lab/frame_source.hpp"
#include "lab/handshake.hpp"
#include "motion/motion.hpp"
#include "motion/placement.hpp"
#include "render/context.hpp"
#include "render/image.hpp"
#include "render/renderer.hpp"
#include "retarget/bvh_reference.hpp"
#include "retarget/room.hpp"
#include "retarget/skeleton.hpp"
#include "sim/scenario.hpp"

namespace {

using namespace comocap;
using namespace comocap::render;

struct RenderOptions {
  std::vector<std::string> avatars;
  std::string recording, scenario, frames, size = "512x512", camera = "front", overlay, out;
  int reach_frames = 48;
};

// People tracked by the comocap filter and retargeted: what the handshake scenario and a
// recording share. A maker fills the filter's estimate of every site on every frame, each frame's
// ranged pairs and the room transceivers; finish() calibrates each person on [0.5 s, 1.5 s) of the
// estimates; frame() solves the people up to the frame and poses the avatars. Frames must be asked
// for in increasing order (the person solvers are sequential).
class TrackedSource final : public FrameSource {
 public:
  size_t frame_count() const override { return times_.size() - first_; }
  double frame_rate() const override { return rate_; }
  Status frame(size_t index, FrameData* out) override;
  Status finish(const std::vector<const avatar::Model*>& models, const std::string& what);

  static constexpr double kSettleS = 0.5, kCalibrationEndS = 1.5;
  size_t users_ = 0;
  std::vector<retarget::Site> sites_;
  std::vector<double> times_;                // per frame, s
  std::vector<retarget::Observation> obs_;   // frames x users x sites (filter estimates)
  std::vector<uint32_t> site_ids_;           // users x sites: the transceiver there (0: none)
  std::vector<Eigen::Vector3f> env_;         // room transceivers
  std::vector<uint32_t> env_ids_;
  std::vector<std::pair<uint32_t, uint32_t>> pairs_;  // every frame's ranged pairs, by frame
  std::vector<size_t> pair_offset_;          // frames + 1
  double rate_ = 120.0;

 private:
  std::unique_ptr<retarget::Room> room_;
  size_t first_ = 0, next_ = 0;  // next_: the next frame the solvers have not seen
  std::vector<uint32_t> marker_ids_;  // per frame, reused
};

// Writes the filter's estimate of every site (ids: users x sites) as frame `frame` of obs_.
void record_estimates(const filter::Tracker& tracker, size_t frame, TrackedSource* src) {
  const size_t n = src->users_ * src->sites_.size();
  if (src->obs_.size() < (frame + 1) * n) src->obs_.resize((frame + 1) * n);
  for (size_t k = 0; k < n; ++k) {
    filter::TransceiverEstimate e;
    retarget::Observation& o = src->obs_[frame * n + k];
    o = retarget::Observation{};
    o.valid = src->site_ids_[k] != 0 && tracker.estimate(src->site_ids_[k], &e) && e.initialised;
    if (o.valid) {
      o.position = e.position;
      o.covariance = e.covariance;
    }
  }
}

// The simulator's handshake: subjects 18 and 19 of the CMU set, right wrists aligned to 0.12 m,
// 13 transceivers each, room4, 2 mm noise, at the motion's rate.
Status make_handshake_source(const std::vector<const avatar::Model*>& models, std::unique_ptr<FrameSource>* out) {
  if (models.size() != 2) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "the handshake scenario needs exactly two avatars");
  auto src = std::make_unique<TrackedSource>();
  const std::string dir = std::string(COMOCAP_SOURCE_DIR) + "/samples/data/mocap/cmu";
  const sim::Placement placement = sim::default_placement();
  sim::MotionSet motion;
  COMOCAP_RETURN_IF_ERROR(comocap::lab::cmu_handshake_motion(dir, placement, 0.12, &motion));
  sim::Layout layout;
  COMOCAP_RETURN_IF_ERROR(sim::make_layout("room4", &layout));
  COMOCAP_RETURN_IF_ERROR(retarget::sites_from_placement(placement, &src->sites_));
  const size_t S = src->sites_.size(), frames = motion.times.size();
  if (frames < 2) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "handshake: the motion has fewer than 2 frames");
  sim::ScenarioOptions so;
  so.rate_hz = src->rate_ = 1.0 / (motion.times[1] - motion.times[0]);
  so.noise_sigma_m = 0.002;
  std::unique_ptr<sim::Scenario> scenario;
  COMOCAP_RETURN_IF_ERROR(sim::Scenario::create(motion, layout, so, &scenario));
  for (const auto& e : scenario->rig().transceivers()) {
    if (!e.is_environment()) continue;
    src->env_.push_back(e.position.cast<float>());
    src->env_ids_.push_back(e.id);
  }
  src->users_ = 2;
  src->site_ids_.assign(2 * S, 0u);
  for (size_t b = 0; b < scenario->body_ids().size(); ++b) {
    const int u = scenario->body_user()[b];
    const size_t i = b - static_cast<size_t>(scenario->body_slot(u, 0));
    if (i < S) src->site_ids_[static_cast<size_t>(u) * S + i] = scenario->body_ids()[b];
  }
  std::unique_ptr<filter::Tracker> tracker;
  filter::TrackerConfig tc;
  tc.method = filter::Method::Comocap;
  COMOCAP_RETURN_IF_ERROR(filter::Tracker::create(scenario->rig(), tc, &tracker));
  src->times_ = motion.times;
  src->obs_.assign(frames * 2 * S, retarget::Observation{});
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> by_frame(frames);
  while (scenario->step()) {
    for (const auto& m : scenario->ranges()) (void)tracker->push_range(m);  // gating is the filter's business
    COMOCAP_RETURN_IF_ERROR(tracker->advance(scenario->time()));
    const long f = std::lround(scenario->time() * so.rate_hz);
    if (f < 0 || f >= static_cast<long>(frames)) continue;
    for (const auto& m : scenario->ranges()) by_frame[static_cast<size_t>(f)].push_back({m.from, m.to});
    record_estimates(*tracker, static_cast<size_t>(f), src.get());
  }
  src->pair_offset_.assign(1, 0);
  for (const auto& pairs : by_frame) {
    src->pairs_.insert(src->pairs_.end(), pairs.begin(), pairs.end());
    src->pair_offset_.push_back(src->pairs_.size());
  }
  COMOCAP_RETURN_IF_ERROR(src->finish(models, "handshake"));
  *out = std::move(src);
  return Status::ok();
}

// A comocap recording (docs/io.md), run through the filter as `comocap replay` does (stepped: the
// same file gives the same frames), one frame per recorded step. Each user's transceivers are
// matched to the 13 default sites by name: the part after the last '/' ("18_01/right_wrist", as
// `comocap sim --record` writes them) or the whole name. Needs one avatar per user, in rig order.
class FrameRecorder final : public io::RecordSink {
 public:
  FrameRecorder(filter::Tracker* tracker, TrackedSource* src) : sink_(tracker), tracker_(tracker), src_(src) {}
  comocap_result apply(const RangeMeasurement& m) override {
    const comocap_result r = sink_.apply(m);
    if (r == COMOCAP_SUCCESS) src_->pairs_.push_back({m.from, m.to});
    return r;
  }
  comocap_result advance(double time) override {
    const comocap_result r = sink_.advance(time);
    src_->times_.push_back(time);
    src_->pair_offset_.push_back(src_->pairs_.size());
    record_estimates(*tracker_, src_->times_.size() - 1, src_);
    return r;
  }

 private:
  filter::TrackerSink sink_;
  filter::Tracker* tracker_;
  TrackedSource* src_;
};

Status make_recording_source(const std::vector<const avatar::Model*>& models, const std::string& path,
                             std::unique_ptr<FrameSource>* out) {
  std::unique_ptr<io::Source> source;
  COMOCAP_RETURN_IF_ERROR(io::Source::create("file://" + path, io::SourceConfig(), &source));
  const io::Recording& rec = *source->recording();
  const Rig& rig = rec.rig;
  auto src = std::make_unique<TrackedSource>();
  src->sites_ = retarget::default_sites();
  const size_t S = src->sites_.size();
  src->users_ = rig.users().size();
  if (src->users_ == 0) return Status(COMOCAP_ERROR_RIG_INVALID, path + ": the recording's rig has no user");
  if (models.size() != src->users_) {
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, path + ": the recording has " + std::to_string(src->users_) +
                                                      " users; give one avatar per user, in rig order (got " +
                                                      std::to_string(models.size()) + ")");
  }
  src->site_ids_.assign(src->users_ * S, 0u);
  std::vector<int> matched(src->users_, 0);
  for (const auto& t : rig.transceivers()) {
    if (t.is_environment()) {
      src->env_.push_back(t.position.cast<float>());
      src->env_ids_.push_back(t.id);
      continue;
    }
    const int u = rig.user_index(t.user);
    const size_t slash = t.name.rfind('/');
    const int i = retarget::site_index(src->sites_, slash == std::string::npos ? t.name : t.name.substr(slash + 1));
    if (u < 0 || i < 0) continue;  // tracked, but not at a site the solver knows
    src->site_ids_[static_cast<size_t>(u) * S + static_cast<size_t>(i)] = t.id;
    ++matched[static_cast<size_t>(u)];
  }
  for (size_t u = 0; u < src->users_; ++u) {
    if (matched[u] == 0) {
      std::string names;
      for (const auto& site : src->sites_) names += (names.empty() ? "" : ", ") + site.name;
      return Status(COMOCAP_ERROR_RIG_INVALID, path + ": no transceiver of user " + std::to_string(rig.users()[u].id) +
                                                   " is named after a body site (" + names + ")");
    }
  }
  std::unique_ptr<filter::Tracker> tracker;
  COMOCAP_RETURN_IF_ERROR(filter::Tracker::create(rig, filter::TrackerConfig(), &tracker));
  src->pair_offset_.push_back(0);
  FrameRecorder recorder(tracker.get(), src.get());
  while (source->drain(&recorder, 0, nullptr) != COMOCAP_END_OF_STREAM) {
  }
  const size_t frames = src->times_.size();
  if (frames < 2 || !(src->times_.back() > src->times_.front())) {
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, path + ": fewer than two steps of ranges to draw");
  }
  src->rate_ = static_cast<double>(frames - 1) / (src->times_.back() - src->times_.front());
  COMOCAP_RETURN_IF_ERROR(src->finish(models, path));
  *out = std::move(src);
  return Status::ok();
}

Status TrackedSource::finish(const std::vector<const avatar::Model*>& models, const std::string& what) {
  room_ = std::make_unique<retarget::Room>();
  for (size_t u = 0; u < users_; ++u) room_->add_person(sites_);
  for (size_t u = 0; u < users_; ++u) {
    std::unique_ptr<retarget::AvatarRetargeter> r;
    COMOCAP_RETURN_IF_ERROR(retarget::AvatarRetargeter::create(*models[u], &r));
    room_->add_avatar(static_cast<int>(u), std::move(r));
  }
  // Calibrate each person on [0.5 s, 1.5 s) of the filter's estimates, then solve from 0.5 s.
  const size_t S = sites_.size(), frames = times_.size();
  const double t0 = times_.front();
  while (first_ < frames && times_[first_] - t0 < kSettleS - 1e-9) ++first_;
  if (first_ >= frames || times_.back() - t0 < kCalibrationEndS) {
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, what + ": " + std::to_string(times_.back() - t0) +
                                                      " s of tracking; calibrating the bodies needs at least " +
                                                      std::to_string(kCalibrationEndS) + " s");
  }
  for (size_t u = 0; u < users_; ++u) {
    std::vector<retarget::Observation> window;
    int n = 0;
    for (size_t f = first_; f < frames && times_[f] - t0 < kCalibrationEndS; f += 4, ++n)
      window.insert(window.end(), obs_.begin() + static_cast<std::ptrdiff_t>((f * users_ + u) * S),
                    obs_.begin() + static_cast<std::ptrdiff_t>((f * users_ + u + 1) * S));
    COMOCAP_RETURN_IF_ERROR(room_->person(static_cast<int>(u)).calibrate(window, n));
    room_->person(static_cast<int>(u)).set_pose(room_->person(static_cast<int>(u)).pose());
  }
  next_ = first_;
  return Status::ok();
}

Status TrackedSource::frame(size_t index, FrameData* out) {
  const size_t f = first_ + index, frames = times_.size();
  if (f >= frames) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "frame " + std::to_string(index) + " out of range");
  if (f + 1 < next_) return Status(COMOCAP_ERROR_CALL_ORDER, "frames must be asked for in increasing order");
  const size_t S = sites_.size(), A = users_;
  for (; next_ <= f; ++next_) {
    for (size_t u = 0; u < A; ++u)
      COMOCAP_RETURN_IF_ERROR(room_->person(static_cast<int>(u)).solve(&obs_[(next_ * A + u) * S]));
    room_->pose_avatars();
  }
  out->time = times_[f];
  out->skinning.resize(A), out->node_world.resize(A), out->room_from_avatar.assign(A, Eigen::Matrix4f::Identity());
  for (size_t a = 0; a < A; ++a) {
    const retarget::AvatarRetargeter& r = room_->avatar(static_cast<int>(a));
    out->skinning[a].clear();
    for (size_t k = 0; k < r.skin_count(); ++k) out->skinning[a].insert(out->skinning[a].end(), r.skinning(k).begin(), r.skinning(k).end());
    out->node_world[a].resize(r.node_count());
    for (size_t n = 0; n < r.node_count(); ++n) out->node_world[a][n] = r.world_matrix(n).cast<float>();
  }
  // Overlays: the filter's estimates with covariances, the room transceivers, this frame's ranges.
  out->markers.clear();
  std::vector<uint32_t>& ids = marker_ids_;
  ids.clear();
  for (size_t u = 0; u < A; ++u)
    for (size_t i = 0; i < S; ++i) {
      const retarget::Observation& o = obs_[(f * A + u) * S + i];
      if (!o.valid) continue;
      TransceiverMarker m;
      m.position = o.position.cast<float>();
      m.covariance = (0.5 * (o.covariance + o.covariance.transpose())).cast<float>();
      m.user = static_cast<int>(u);
      out->markers.push_back(m);
      ids.push_back(site_ids_[u * S + i]);
    }
  for (size_t e = 0; e < env_.size(); ++e) {
    TransceiverMarker m;
    m.position = env_[e];
    m.environment = true;
    out->markers.push_back(m);
    ids.push_back(env_ids_[e]);
  }
  out->links.clear();
  auto find = [&](uint32_t id) -> int {
    for (size_t k = 0; k < ids.size(); ++k)
      if (ids[k] == id) return static_cast<int>(k);
    return -1;
  };
  for (size_t k = pair_offset_[f]; k < pair_offset_[f + 1]; ++k) {
    const int a = find(pairs_[k].first), b = find(pairs_[k].second);
    if (a < 0 || b < 0) continue;  // a transceiver the filter has not initialised yet, or no site
    const TransceiverMarker &ma = out->markers[a], &mb = out->markers[b];
    const LinkKind kind = ma.environment || mb.environment ? LinkKind::Environment
                          : ma.user == mb.user            ? LinkKind::IntraUser
                                                          : LinkKind::InterUser;
    out->links.push_back({ma.position, mb.position, kind});
  }
  // Cameras: everyone in view; the contact camera on the first two people's right hands' midpoint
  // (the tracked contact when there is one), looking across the line between them.
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = -lo;
  for (size_t u = 0; u < A; ++u) {
    const Eigen::Vector3f hips = room_->person(static_cast<int>(u)).world().position[retarget::kHips].cast<float>();
    lo = lo.cwiseMin(hips), hi = hi.cwiseMax(hips);
  }
  out->focus = Eigen::Vector3f(0.5f * (lo.x() + hi.x()), 0.9f, 0.5f * (lo.z() + hi.z()));
  out->extent = std::max(2.2f, Eigen::Vector2f(hi.x() - lo.x(), hi.z() - lo.z()).norm() + 1.2f);
  out->has_contact = A >= 2;
  if (!out->has_contact) return Status::ok();
  const Eigen::Vector3f hips0 = room_->person(0).world().position[retarget::kHips].cast<float>();
  const Eigen::Vector3f hips1 = room_->person(1).world().position[retarget::kHips].cast<float>();
  const Eigen::Vector3f between(hips1.x() - hips0.x(), 0.0f, hips1.z() - hips0.z());
  out->contact_across = between.norm() > 1e-3f ? Eigen::Vector3f(-between.z(), 0.0f, between.x()).normalized() : Eigen::Vector3f::UnitZ();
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
  if (o.recording.empty() && o.scenario != "reach" && o.scenario != "handshake")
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
  if (!o.recording.empty())
    s = make_recording_source(model_ptrs, o.recording, &source);
  else if (o.scenario == "reach")
    s = make_reach_source(model_ptrs, static_cast<size_t>(o.reach_frames), 30.0, &source);
  else
    s = make_handshake_source(model_ptrs, &source);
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
  sub.add_option("--recording", o->recording, "a comocap recording, tracked and retargeted (one avatar per user)");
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
