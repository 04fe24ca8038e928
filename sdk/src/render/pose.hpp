// Node and skinning matrices of an avatar model, for poses computed outside the retargeting layer
// (rest pose, test poses) and for checking the renderer's GPU skinning on the CPU.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "avatar/model.hpp"
#include "core/status.hpp"

namespace comocap::render {

// Local TRS of every node at rest, as matrices.
void rest_local_matrices(const avatar::Model& model, std::vector<Eigen::Matrix4f>* local);
// World (avatar frame) matrices from local ones. COMOCAP_ERROR_INVALID_ARGUMENT for a parent out of
// range or a cycle.
Status world_matrices(const avatar::Model& model, const std::vector<Eigen::Matrix4f>& local,
                      std::vector<Eigen::Matrix4f>* world);
// Skinning matrices (joint world x inverse bind) of every skin, concatenated in Model::skins order:
// the layout Renderer expects in AvatarInstance::skin_matrices.
size_t skin_matrix_count(const avatar::Model& model);
void skinning_matrices(const avatar::Model& model, const std::vector<Eigen::Matrix4f>& world,
                       std::vector<Eigen::Matrix4f>* skinning);
// Offset of skin `skin` in that concatenation.
size_t skin_matrix_offset(const avatar::Model& model, int skin);

// Turns node `node` by `rotation` (given in the avatar frame, about the node's own origin) and
// updates local and world matrices of the node and its descendants.
Status rotate_node_in_avatar_frame(const avatar::Model& model, int node, const Eigen::Matrix3f& rotation,
                                   std::vector<Eigen::Matrix4f>* local, std::vector<Eigen::Matrix4f>* world);

// Demonstration and test poses for humanoids (a humanoid map is needed), computed from the model's
// own rest pose, whatever its facing (glTF avatars face +Z, VRM 0.x ones -Z).
// The horizontal direction the avatar faces in its frame: (left shoulder - right shoulder) x up.
Status humanoid_forward(const avatar::Model& model, const std::vector<Eigen::Matrix4f>& world, Eigen::Vector3f* forward);
struct ArmBend {
  float lower_degrees = 50.0f;    // upper arms down from the T-pose
  float forward_degrees = 35.0f;  // then swung towards the front
  float elbow_degrees = 70.0f;    // forearms bent towards the front
};
Status bend_arms(const avatar::Model& model, const ArmBend& bend, std::vector<Eigen::Matrix4f>* local,
                 std::vector<Eigen::Matrix4f>* world);
// Turns the right upper arm so that the straight arm points from the shoulder at `target` (avatar
// frame); the lower arm and hand are aligned with it.
Status aim_right_arm(const avatar::Model& model, const Eigen::Vector3f& target, std::vector<Eigen::Matrix4f>* local,
                     std::vector<Eigen::Matrix4f>* world);

// The node a vertex belongs to for the ID pass: the joint with the largest weight, or `mesh_node`
// for a rigid primitive. Ties go to the lower influence slot.
int dominant_node(const avatar::Model& model, const avatar::Primitive& primitive, int skin, int mesh_node,
                  size_t vertex);
// Where a vertex lands in the avatar frame (linear-blend skinning on the CPU; the renderer does the
// same on the GPU).
Eigen::Vector3f skinned_position(const avatar::Primitive& primitive, size_t vertex,
                                 const Eigen::Matrix4f* skin_matrices, const Eigen::Matrix4f& rigid_world,
                                 bool skinned);

}  // namespace comocap::render
