// Posing one avatar from a solved person: rotation transfer onto the avatar's own proportions,
// rest pose and facing, the root placed in the room, optional hand reaching (contacts), then node
// world matrices and skinning matrices. Allocation-free per frame after create().
//
// Transfer: for every humanoid bone the avatar maps, the rotation that takes its rest bone
// direction (to the next mapped bone) onto the person's rest bone direction is found once at bind
// time (Q). Each frame the bone's room rotation is R_person * Q * A_rest, where A_rest is its rest
// room rotation after the facing correction (a VRM 0.x model faces -Z: turned by 180 degrees about
// Y). Unmapped nodes (twist bones, fingers, the armature) keep their rest local transforms. Local
// translations keep the avatar's rest offsets (its own proportions); the hips go to the person's
// room position, their height scaled by the avatars' and the person's hip heights.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "avatar/model.hpp"
#include "core/status.hpp"
#include "retarget/skeleton.hpp"

namespace comocap::retarget {

class AvatarRetargeter {
 public:
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  // Keeps a copy of what it needs of the model (nodes, skins), not the meshes.
  static Status create(const avatar::Model& model, std::unique_ptr<AvatarRetargeter>* out);

  // Rest alignment against a person's (calibrated) shape; call again when the shape changes.
  void bind_shape(const Shape& person);
  // Rotation transfer and root placement from the person's world pose; then world matrices.
  void pose_from(const WorldPose& person);
  // Moves one hand (0 left, 1 right) towards `target` by `weight` in [0, 1] with two-bone IK on
  // the arm (upper and lower arm), keeping the hand's room rotation; updates world matrices.
  // Returns the distance left between the hand and the target (unreachable targets are clamped).
  double reach(int side, const Vec3& target, double weight);
  // Skinning matrices (joint world x inverse bind) of every skin, in skin joint order.
  void update_skinning();

  size_t node_count() const { return nodes_.size(); }
  const avatar::Node& node(size_t i) const { return nodes_[i]; }
  int humanoid_node(avatar::HumanBone b) const { return humanoid_[static_cast<int>(b)]; }
  const Quat& local_rotation(size_t node) const { return local_rotation_[node]; }
  const Vec3& local_translation(size_t node) const { return local_translation_[node]; }
  const Eigen::Matrix4d& world_matrix(size_t node) const { return world_[node]; }
  Vec3 world_position(size_t node) const { return world_[node].topRightCorner<3, 1>(); }
  // Hand position in the room (side 0 left, 1 right).
  Vec3 hand_position(int side) const;
  size_t skin_count() const { return skins_.size(); }
  const std::vector<Eigen::Matrix4f>& skinning(size_t skin) const { return skinning_[skin]; }
  const avatar::Skin& skin(size_t s) const { return skins_[s]; }
  // The avatar's yaw correction (rest facing to +Z) and hip-height ratio avatar / person.
  const Quat& facing() const { return facing_; }
  double height_ratio() const { return height_ratio_; }
  // Room rotation of a mapped bone after the last pose (identity if unmapped).
  Quat bone_world_rotation(avatar::HumanBone b) const;

 private:
  AvatarRetargeter() = default;
  void world_pass();

  std::vector<avatar::Node> nodes_;
  std::vector<avatar::Skin> skins_;
  std::array<int, static_cast<size_t>(avatar::HumanBone::Count)> humanoid_{};
  std::vector<int> order_;                 // parent-first
  std::vector<int> joint_of_node_;         // canonical joint driving a node, or -1
  std::array<Quat, kJointCount> rest_room_rotation_;  // A_rest per joint (facing applied)
  std::array<Quat, kJointCount> align_;               // Q per joint
  std::array<Vec3, kJointCount> rest_room_position_;  // mapped bones at rest (facing applied)
  Quat facing_ = Quat::Identity();
  double avatar_hip_height_ = 1.0, height_ratio_ = 1.0;
  int hips_node_ = -1;
  Vec3 hips_target_ = Vec3::Zero();
  // Per node, per frame.
  std::vector<Quat> desired_world_;        // for driven nodes
  std::vector<Quat> local_rotation_;
  std::vector<Vec3> local_translation_;
  std::vector<Quat> world_rotation_;
  std::vector<double> world_scale_;
  std::vector<Eigen::Matrix4d> world_;
  std::vector<std::vector<Eigen::Matrix4f>> skinning_;
};

}  // namespace comocap::retarget
