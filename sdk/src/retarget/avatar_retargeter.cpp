#include "retarget/avatar_retargeter.hpp"

#include <algorithm>
#include <cmath>

#include "avatar/world.hpp"

namespace comocap::retarget {
namespace {

using HB = avatar::HumanBone;

Quat rotation_of(const Eigen::Matrix4d& m) {
  Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  for (int c = 0; c < 3; ++c) {
    const double n = r.col(c).norm();
    if (n > 0) r.col(c) /= n;
  }
  return Quat(r).normalized();
}

}  // namespace

Status AvatarRetargeter::create(const avatar::Model& model, std::unique_ptr<AvatarRetargeter>* out) {
  for (HB b : {HB::Hips, HB::LeftUpperArm, HB::RightUpperArm, HB::LeftUpperLeg, HB::RightUpperLeg, HB::LeftFoot, HB::RightFoot}) {
    const int n = model.humanoid[static_cast<int>(b)];
    if (n < 0 || n >= static_cast<int>(model.nodes.size()))
      return Status(COMOCAP_ERROR_BONE_UNMAPPED, model.source + ": retargeting needs the bone '" +
                                                     joint_info(joint_for_bone(b)).name + "' mapped");
  }
  std::unique_ptr<AvatarRetargeter> r(new AvatarRetargeter());
  r->nodes_ = model.nodes;
  r->skins_ = model.skins;
  r->humanoid_ = model.humanoid;
  r->order_ = avatar::parent_first_order(model);
  const size_t n = model.nodes.size();
  r->joint_of_node_.assign(n, -1);
  r->desired_world_.assign(n, Quat::Identity());
  r->local_rotation_.assign(n, Quat::Identity());
  r->local_translation_.assign(n, Vec3::Zero());
  r->world_rotation_.assign(n, Quat::Identity());
  r->world_scale_.assign(n, 1.0);
  r->world_.assign(n, Eigen::Matrix4d::Identity());
  for (const avatar::Skin& s : model.skins) r->skinning_.emplace_back(s.joints.size(), Eigen::Matrix4f::Identity());

  const avatar::Matrix4dVector rest = avatar::rest_world_matrices(model);
  auto rest_pos = [&](HB b) -> Vec3 { return rest[model.humanoid[static_cast<int>(b)]].topRightCorner<3, 1>(); };
  // Facing: the avatar's left (from its upper arms) turned onto +X about Y.
  Vec3 left = rest_pos(HB::LeftUpperArm) - rest_pos(HB::RightUpperArm);
  left.y() = 0;
  if (left.norm() < 1e-6) left = Vec3::UnitX();
  const double yaw = std::atan2(-left.z(), left.x());
  r->facing_ = Quat(Eigen::AngleAxisd(-yaw, Vec3::UnitY()));
  r->hips_node_ = model.humanoid[static_cast<int>(HB::Hips)];
  for (int j = 0; j < kJointCount; ++j) {
    const int node = model.humanoid[static_cast<int>(joint_info(j).bone)];
    r->rest_room_rotation_[j] = Quat::Identity();
    r->rest_room_position_[j] = Vec3::Zero();
    r->align_[j] = Quat::Identity();
    if (node < 0) continue;
    r->joint_of_node_[node] = j;
    r->rest_room_rotation_[j] = (r->facing_ * rotation_of(rest[node])).normalized();
    r->rest_room_position_[j] = r->facing_ * Vec3(rest[node].topRightCorner<3, 1>());
  }
  const double feet = 0.5 * (rest_pos(HB::LeftFoot).y() + rest_pos(HB::RightFoot).y());
  r->avatar_hip_height_ = std::max(1e-3, rest_pos(HB::Hips).y() - feet);
  r->bind_shape(template_shape(1.75));
  r->pose_from([] {
    WorldPose w;
    Pose p;
    forward_kinematics(template_shape(1.75), p, &w);
    return w;
  }());
  *out = std::move(r);
  return Status::ok();
}

void AvatarRetargeter::bind_shape(const Shape& person) {
  Pose rest;
  WorldPose pw;
  forward_kinematics(person, rest, &pw);
  const std::array<Vec3, kJointCount>& arest = rest_room_position_;
  for (int j = 0; j < kJointCount; ++j) {
    const int parent = joint_info(j).parent;
    align_[j] = parent >= 0 ? align_[parent] : Quat::Identity();
    if (humanoid_[static_cast<int>(joint_info(j).bone)] < 0) continue;
    // The next mapped joint down the chain gives the bone's direction on both bodies; a bone too
    // short to have a direction (a zero-length clavicle or neck) takes the next one further down.
    constexpr double kMinBone = 0.02;  // m
    int c = joint_info(j).child;
    while (c >= 0 && (humanoid_[static_cast<int>(joint_info(c).bone)] < 0 || (pw.position[c] - pw.position[j]).norm() < kMinBone ||
                      (arest[c] - arest[j]).norm() < kMinBone))
      c = joint_info(c).child;
    if (c < 0) continue;  // hands, head, toes: follow the parent's alignment
    const Vec3 da = arest[c] - arest[j];
    const Vec3 dp = pw.position[c] - pw.position[j];
    align_[j] = Quat::FromTwoVectors(da, dp);
  }
  const double person_hip = -0.5 * (person.bone[kLeftUpperLeg].y() + person.bone[kLeftLowerLeg].y() + person.bone[kLeftFoot].y() +
                                    person.bone[kRightUpperLeg].y() + person.bone[kRightLowerLeg].y() + person.bone[kRightFoot].y());
  height_ratio_ = person_hip > 1e-3 ? avatar_hip_height_ / person_hip : 1.0;
}

void AvatarRetargeter::pose_from(const WorldPose& person) {
  for (size_t n = 0; n < nodes_.size(); ++n) {
    const int j = joint_of_node_[n];
    if (j >= 0) desired_world_[n] = (person.rotation[j] * align_[j] * rest_room_rotation_[j]).normalized();
  }
  const Vec3& p = person.position[kHips];
  hips_target_ = Vec3(p.x(), height_ratio_ * p.y(), p.z());
  world_pass();
}

void AvatarRetargeter::world_pass() {
  Eigen::Matrix4d facing = Eigen::Matrix4d::Identity();
  facing.topLeftCorner<3, 3>() = facing_.toRotationMatrix();
  for (int n : order_) {
    const avatar::Node& node = nodes_[n];
    const int p = node.parent;
    const Quat& qp = p >= 0 ? world_rotation_[p] : facing_;
    const double sp = p >= 0 ? world_scale_[p] : 1.0;
    const Eigen::Matrix4d& wp = p >= 0 ? world_[p] : facing;
    local_rotation_[n] = joint_of_node_[n] >= 0 ? (qp.conjugate() * desired_world_[n]).normalized() : node.rotation;
    if (n == hips_node_) {
      local_translation_[n] = (qp.conjugate() * (hips_target_ - wp.topRightCorner<3, 1>())) / sp;
    } else {
      local_translation_[n] = node.translation;
    }
    world_rotation_[n] = qp * local_rotation_[n];
    world_scale_[n] = sp * node.scale.x();
    world_[n].noalias() = wp * avatar::local_matrix(local_translation_[n], local_rotation_[n], node.scale);
  }
}

Vec3 AvatarRetargeter::hand_position(int side) const {
  const int n = humanoid_[static_cast<int>(side == 0 ? HB::LeftHand : HB::RightHand)];
  return n >= 0 ? world_position(n) : Vec3::Zero();
}

Quat AvatarRetargeter::bone_world_rotation(avatar::HumanBone b) const {
  const int n = humanoid_[static_cast<int>(b)];
  return n >= 0 ? world_rotation_[n] : Quat::Identity();
}

double AvatarRetargeter::reach(int side, const Vec3& target_in, double weight) {
  const int u = humanoid_[static_cast<int>(side == 0 ? HB::LeftUpperArm : HB::RightUpperArm)];
  const int l = humanoid_[static_cast<int>(side == 0 ? HB::LeftLowerArm : HB::RightLowerArm)];
  const int h = humanoid_[static_cast<int>(side == 0 ? HB::LeftHand : HB::RightHand)];
  if (u < 0 || l < 0 || h < 0) return 0.0;
  weight = std::clamp(weight, 0.0, 1.0);
  const Vec3 T = world_position(h) + weight * (target_in - world_position(h));
  const double a = (world_position(l) - world_position(u)).norm(), b = (world_position(h) - world_position(l)).norm();
  // 0. Out of the arm's reach (a shorter avatar): lean in with the clavicle, then the chest, then
  //    the spine, each turned (at most a little) to bring the shoulder within reach. Children keep
  //    their room rotations, so the arms and head move with the chest but do not swing.
  const HB lean_bones[3] = {side == 0 ? HB::LeftShoulder : HB::RightShoulder, HB::Chest, HB::Spine};
  const double lean_limit[3] = {0.4, 0.35, 0.35};  // rad: clavicle, chest, spine
  for (int pass = 0; pass < 6; ++pass) {  // each bone's turn changes the others' best turn: repeat
    const int k = pass % 3;
    const int node = humanoid_[static_cast<int>(lean_bones[k])];
    const Vec3 S0 = world_position(u);
    const double reach = 0.99 * (a + b);
    if (node < 0 || (T - S0).norm() <= reach) continue;
    const Vec3 P = world_position(node);
    // Turn about the axis that moves the shoulder straight towards the target, by the angle that
    // closes the gap to first order (gap / lever), at most half this bone's limit per pass.
    const Vec3 towards = (T - S0).normalized();
    const Vec3 axis = (S0 - P).cross(towards);
    const double lever = axis.norm();
    if (lever < 1e-4) continue;
    const double gap = (T - S0).norm() - reach;
    Eigen::AngleAxisd turn(std::min(gap / lever, lean_limit[k] / 2), axis / lever);  // two passes: half the limit each
    desired_world_[node] = (Quat(turn) * world_rotation_[node]).normalized();
    for (size_t m = 0; m < nodes_.size(); ++m)  // mapped descendants keep their room rotations
      if (joint_of_node_[m] >= 0 && static_cast<int>(m) != node) desired_world_[m] = world_rotation_[m];
    world_pass();
  }
  const Vec3 S = world_position(u), E = world_position(l), W = world_position(h);
  if (a < 1e-6 || b < 1e-6) return (W - T).norm();
  const double dist = std::clamp((T - S).norm(), std::abs(a - b) + 1e-6, a + b - 1e-6);
  // 1. Elbow: open or close it until the shoulder-to-hand distance is right.
  const Vec3 ue = (S - E) / a, ve = (W - E) / b;
  Vec3 axis = ue.cross(ve);
  if (axis.norm() < 1e-9) {  // straight arm: bend in the plane towards the target, else any
    axis = ue.cross(T - S);
    if (axis.norm() < 1e-9) axis = ue.unitOrthogonal();
  }
  axis.normalize();
  const double current = std::atan2(ue.cross(ve).norm(), ue.dot(ve));
  const double wanted = std::acos(std::clamp((a * a + b * b - dist * dist) / (2 * a * b), -1.0, 1.0));
  const Quat re(Eigen::AngleAxisd(wanted - current, axis));
  const Vec3 W1 = E + re * (W - E);
  // 2. Shoulder: swing the arm so the hand lies on the line to the target.
  const Quat rs = Quat::FromTwoVectors(W1 - S, T - S);
  const Quat hand_world = world_rotation_[h];
  desired_world_[u] = (rs * world_rotation_[u]).normalized();
  desired_world_[l] = (rs * re * world_rotation_[l]).normalized();
  desired_world_[h] = hand_world;
  world_pass();
  return (world_position(h) - target_in).norm();
}

void AvatarRetargeter::update_skinning() {
  for (size_t s = 0; s < skins_.size(); ++s) {
    const avatar::Skin& skin = skins_[s];
    for (size_t j = 0; j < skin.joints.size(); ++j)
      skinning_[s][j].noalias() = world_[skin.joints[j]].cast<float>() * skin.inverse_bind[j];
  }
}

}  // namespace comocap::retarget
