// World-space helpers over avatar::Model: local and world rest matrices, a parent-first node
// order, and skinning matrices (joint world matrix times inverse bind matrix).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "avatar/model.hpp"

namespace comocap::avatar {

using Matrix4dVector = std::vector<Eigen::Matrix4d>;  // C++17 aligned new: no Eigen allocator needed

// T * R * S of a node's rest transform.
Eigen::Matrix4d local_matrix(const Eigen::Vector3d& t, const Eigen::Quaterniond& r,
                             const Eigen::Vector3d& s);
inline Eigen::Matrix4d local_matrix(const Node& n) { return local_matrix(n.translation, n.rotation, n.scale); }

// Node indices with every parent before its children: by depth, then index; O(n), no recursion.
// Nodes on or below a cycle are left out (the importer refuses cycles).
std::vector<int> parent_first_order(const Model& model);

// World matrices of the rest pose, one per node. `order` from parent_first_order.
void rest_world_matrices(const Model& model, const std::vector<int>& order, Matrix4dVector* world);
Matrix4dVector rest_world_matrices(const Model& model);

// Skinning matrices of one skin from node world matrices; out must hold skin.joints.size().
void skinning_matrices(const Model& model, int skin, const Matrix4dVector& world, Eigen::Matrix4f* out);

}  // namespace comocap::avatar
