#include "lab/frame_source.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "render/pose.hpp"

namespace comocap::render {
namespace {

using avatar::HumanBone;

int bone(const avatar::Model& m, HumanBone b) { return m.humanoid[static_cast<size_t>(b)]; }

bool under(const avatar::Model& m, int node, int ancestor) {
  for (int guard = 0; node >= 0 && guard < 100000; node = m.nodes[node].parent, ++guard)
    if (node == ancestor) return true;
  return false;
}

Eigen::Matrix4f placement(const Eigen::Matrix3f& r, const Eigen::Vector3f& t) {
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.topLeftCorner<3, 3>() = r;
  m.topRightCorner<3, 1>() = t;
  return m;
}

struct AvatarTrack {
  const avatar::Model* model = nullptr;
  std::vector<Eigen::Matrix4f> rest_local, final_local;
  Eigen::Matrix3f facing = Eigen::Matrix3f::Identity();  // room from avatar rotation
  Eigen::Vector3f start = Eigen::Vector3f::Zero(), end = Eigen::Vector3f::Zero();
};

class ReachSource final : public FrameSource {
 public:
  size_t frame_count() const override { return frames_; }
  double frame_rate() const override { return rate_; }
  Status frame(size_t index, FrameData* out) override;

  std::vector<AvatarTrack> tracks_;
  size_t frames_ = 0;
  double rate_ = 30.0;
  Eigen::Vector3f contact_ = Eigen::Vector3f::Zero();
  std::vector<Eigen::Matrix4f> local_;  // scratch, sized once
};

// Smooth 0 -> 1.
float ease(float t) { return t * t * (3.0f - 2.0f * t); }

Status ReachSource::frame(size_t index, FrameData* out) {
  if (index >= frames_)
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "reach: frame " + std::to_string(index) + " of " + std::to_string(frames_));
  const float t = frames_ > 1 ? float(index) / float(frames_ - 1) : 1.0f;
  const float walk = ease(std::min(1.0f, t / 0.7f)), raise = ease(std::clamp((t - 0.2f) / 0.8f, 0.0f, 1.0f));
  out->time = index / rate_;
  out->skinning.resize(tracks_.size());
  out->node_world.resize(tracks_.size());
  out->room_from_avatar.resize(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i) {
    const AvatarTrack& a = tracks_[i];
    // Blend each node's local rotation from rest to the final reach (slerp), translations kept.
    local_ = a.rest_local;
    for (size_t n = 0; n < local_.size(); ++n) {
      const Eigen::Matrix3f r0 = a.rest_local[n].topLeftCorner<3, 3>(), r1 = a.final_local[n].topLeftCorner<3, 3>();
      if (r0.isApprox(r1, 1e-6f)) continue;
      // Rotation and scale apart (polar decomposition is overkill: glTF rest scales are axis scales).
      const Eigen::Vector3f s0(r0.col(0).norm(), r0.col(1).norm(), r0.col(2).norm());
      const Eigen::Quaternionf q0(Eigen::Matrix3f(r0 * s0.cwiseInverse().asDiagonal()));
      const Eigen::Quaternionf q1(Eigen::Matrix3f(r1 * s0.cwiseInverse().asDiagonal()));
      local_[n].topLeftCorner<3, 3>() = q0.slerp(raise, q1).toRotationMatrix() * s0.asDiagonal();
    }
    COMOCAP_RETURN_IF_ERROR(world_matrices(*a.model, local_, &out->node_world[i]));
    skinning_matrices(*a.model, out->node_world[i], &out->skinning[i]);
    out->room_from_avatar[i] = placement(a.facing, a.start + walk * (a.end - a.start));
  }
  // Illustrative overlays: transceivers at head and hands, four anchors, links of each kind.
  out->markers.clear();
  out->links.clear();
  const float sigma = 0.02f;
  for (size_t i = 0; i < tracks_.size(); ++i)
    for (HumanBone b : {HumanBone::Head, HumanBone::LeftHand, HumanBone::RightHand}) {
      const int node = bone(*tracks_[i].model, b);
      TransceiverMarker m;
      m.position = (out->room_from_avatar[i] * out->node_world[i][node]).topRightCorner<3, 1>();
      m.covariance = Eigen::Matrix3f::Identity() * sigma * sigma;
      m.user = static_cast<int>(i);
      out->markers.push_back(m);
    }
  const size_t body = out->markers.size();
  for (auto [x, z] : {std::pair{-2.0f, -2.0f}, std::pair{2.0f, -2.0f}, std::pair{2.0f, 2.0f}, std::pair{-2.0f, 2.0f}}) {
    TransceiverMarker m;
    m.position = Eigen::Vector3f(x, 2.4f, z);
    m.environment = true;
    out->markers.push_back(m);
  }
  for (size_t k = 0; k < body; ++k) {
    for (size_t e = body; e < out->markers.size(); ++e)
      out->links.push_back({out->markers[k].position, out->markers[e].position, LinkKind::Environment});
    for (size_t j = k + 1; j < body; ++j)
      out->links.push_back({out->markers[k].position, out->markers[j].position,
                            out->markers[k].user == out->markers[j].user ? LinkKind::IntraUser : LinkKind::InterUser});
  }
  const Eigen::Vector3f hand_a = out->markers[2].position, hand_b = out->markers[5].position;
  out->contact = 0.5f * (hand_a + hand_b);
  out->contact_extent = std::max(0.6f, (hand_a - hand_b).norm() + 0.4f);
  out->has_contact = true;
  out->contact_across = Eigen::Vector3f::UnitZ();
  // Frame both avatars: their horizontal span plus a margin, at least their height.
  const Eigen::Vector3f a = out->room_from_avatar[0].topRightCorner<3, 1>(), b = out->room_from_avatar[1].topRightCorner<3, 1>();
  out->focus = Eigen::Vector3f(0.5f * (a.x() + b.x()), 0.9f, 0.5f * (a.z() + b.z()));
  out->extent = std::max(2.2f, (a - b).norm() + 1.2f);
  return Status::ok();
}

}  // namespace

void right_hand_points(const avatar::Model& model, const std::vector<Eigen::Matrix4f>& skinning,
                       const std::vector<Eigen::Matrix4f>& world, const Eigen::Matrix4f& room_from_avatar,
                       std::vector<Eigen::Vector3f>* out) {
  out->clear();
  const int hand = bone(model, HumanBone::RightHand);
  if (hand < 0) return;
  for (size_t n = 0; n < model.nodes.size(); ++n) {
    if (model.nodes[n].mesh < 0) continue;
    const int skin = model.nodes[n].skin;
    for (const avatar::Primitive& p : model.meshes[model.nodes[n].mesh].primitives) {
      const bool skinned = skin >= 0 && !p.joints.empty();
      const Eigen::Matrix4f* m = skinned ? &skinning[skin_matrix_offset(model, skin)] : nullptr;
      for (size_t v = 0; v < p.positions.size(); ++v)
        if (under(model, dominant_node(model, p, skinned ? skin : -1, int(n), v), hand))
          out->push_back((room_from_avatar * skinned_position(p, v, m, world[n], skinned).homogeneous()).head<3>());
    }
  }
}

Status make_reach_source(const std::vector<const avatar::Model*>& models, size_t frames, double frame_rate,
                         std::unique_ptr<FrameSource>* out) {
  if (models.size() != 2 || !models[0] || !models[1])
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "the reach scenario needs exactly two avatars");
  if (frames < 1 || frames > 100000 || !(frame_rate > 0))
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "the reach scenario needs 1..100000 frames and a positive rate");
  auto src = std::make_unique<ReachSource>();
  src->frames_ = frames, src->rate_ = frame_rate;
  const Eigen::Vector3f meet(0.0f, 1.0f, 0.0f);
  std::vector<std::vector<Eigen::Matrix4f>> world(2), skin(2);
  std::vector<Eigen::Matrix4f> place(2);
  for (int side = 0; side < 2; ++side) {
    const avatar::Model& m = *models[side];
    AvatarTrack a;
    a.model = &m;
    rest_local_matrices(m, &a.rest_local);
    COMOCAP_RETURN_IF_ERROR(world_matrices(m, a.rest_local, &world[side]));
    Eigen::Vector3f forward;
    COMOCAP_RETURN_IF_ERROR(humanoid_forward(m, world[side], &forward));
    if (bone(m, HumanBone::RightHand) < 0 || bone(m, HumanBone::Head) < 0 || bone(m, HumanBone::LeftHand) < 0)
      return Status(COMOCAP_ERROR_BONE_UNMAPPED, m.source + ": the reach scenario needs head and hands mapped");
    const Eigen::Vector3f facing(side == 0 ? 1.0f : -1.0f, 0.0f, 0.0f);
    a.facing = Eigen::Quaternionf::FromTwoVectors(forward, facing).toRotationMatrix();
    a.end = Eigen::Vector3f(side == 0 ? -0.75f : 0.75f, 0.0f, 0.0f);
    a.final_local = a.rest_local;
    const Eigen::Vector3f target = a.facing.transpose() * (meet - a.end);
    COMOCAP_RETURN_IF_ERROR(aim_right_arm(m, target, &a.final_local, &world[side]));
    skinning_matrices(m, world[side], &skin[side]);
    place[side] = placement(a.facing, a.end);
    src->tracks_.push_back(a);
  }
  // Step the two towards each other along their hands' closest separation until they touch.
  std::vector<Eigen::Vector3f> ha, hb;
  for (int step = 0; step < 40; ++step) {
    right_hand_points(*models[0], skin[0], world[0], place[0], &ha);
    right_hand_points(*models[1], skin[1], world[1], place[1], &hb);
    if (ha.empty() || hb.empty()) return Status(COMOCAP_ERROR_BONE_UNMAPPED, "reach: a right hand has no vertices");
    float best = std::numeric_limits<float>::infinity();
    Eigen::Vector3f gap = Eigen::Vector3f::Zero();
    for (const auto& x : ha)
      for (const auto& y : hb)
        if ((y - x).squaredNorm() < best) best = (y - x).squaredNorm(), gap = y - x;
    if (std::sqrt(best) < 0.003f) break;
    const Eigen::Vector3f h(gap.x(), 0.0f, gap.z());
    if (h.norm() < 1e-6f) break;
    const Eigen::Vector3f move = 0.4f * std::sqrt(best) * h.normalized();
    place[0].topRightCorner<3, 1>() += move;
    place[1].topRightCorner<3, 1>() -= move;
  }
  for (int side = 0; side < 2; ++side) {
    AvatarTrack& a = src->tracks_[side];
    a.end = place[side].topRightCorner<3, 1>();
    a.start = a.end + Eigen::Vector3f(side == 0 ? -0.6f : 0.6f, 0.0f, 0.0f);
  }
  src->local_.reserve(std::max(models[0]->nodes.size(), models[1]->nodes.size()));
  *out = std::move(src);
  return Status::ok();
}

}  // namespace comocap::render
