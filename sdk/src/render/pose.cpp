#include "render/pose.hpp"

#include <string>

namespace comocap::render {

void rest_local_matrices(const avatar::Model& model, std::vector<Eigen::Matrix4f>* local) {
  local->resize(model.nodes.size());
  for (size_t i = 0; i < model.nodes.size(); ++i) {
    const avatar::Node& n = model.nodes[i];
    Eigen::Affine3d t = Eigen::Translation3d(n.translation) * n.rotation.normalized() * Eigen::Scaling(n.scale);
    (*local)[i] = t.matrix().cast<float>();
  }
}

Status world_matrices(const avatar::Model& model, const std::vector<Eigen::Matrix4f>& local,
                      std::vector<Eigen::Matrix4f>* world) {
  const size_t n = model.nodes.size();
  if (local.size() != n)
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, model.source + ": " + std::to_string(local.size()) +
                                                      " local matrices for " + std::to_string(n) + " nodes");
  world->resize(n);
  // 0 = not done, 1 = in progress (a second visit is a cycle), 2 = done.
  std::vector<uint8_t> state(n, 0);
  std::vector<int> chain;
  for (size_t start = 0; start < n; ++start) {
    chain.clear();
    int i = static_cast<int>(start);
    while (i >= 0 && state[i] == 0) {
      state[i] = 1;
      chain.push_back(i);
      const int p = model.nodes[i].parent;
      if (p >= static_cast<int>(n) || p < -1)
        return Status(COMOCAP_ERROR_INVALID_ARGUMENT, model.source + ": node " + std::to_string(i) +
                                                          " has parent " + std::to_string(p) + " out of range");
      i = p;
    }
    if (i >= 0 && state[i] == 1)
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, model.source + ": the node hierarchy has a cycle at node " +
                                                        std::to_string(i));
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      const int p = model.nodes[*it].parent;
      (*world)[*it] = p < 0 ? local[*it] : Eigen::Matrix4f((*world)[p] * local[*it]);
      state[*it] = 2;
    }
  }
  return Status::ok();
}

size_t skin_matrix_count(const avatar::Model& model) {
  size_t count = 0;
  for (const auto& s : model.skins) count += s.joints.size();
  return count;
}

size_t skin_matrix_offset(const avatar::Model& model, int skin) {
  size_t offset = 0;
  for (int s = 0; s < skin; ++s) offset += model.skins[s].joints.size();
  return offset;
}

void skinning_matrices(const avatar::Model& model, const std::vector<Eigen::Matrix4f>& world,
                       std::vector<Eigen::Matrix4f>* skinning) {
  skinning->resize(skin_matrix_count(model));
  size_t k = 0;
  for (const auto& s : model.skins)
    for (size_t j = 0; j < s.joints.size(); ++j, ++k) {
      const Eigen::Matrix4f inverse_bind = j < s.inverse_bind.size() ? s.inverse_bind[j] : Eigen::Matrix4f::Identity();
      (*skinning)[k] = world[s.joints[j]] * inverse_bind;
    }
}

Status rotate_node_in_avatar_frame(const avatar::Model& model, int node, const Eigen::Matrix3f& rotation,
                                   std::vector<Eigen::Matrix4f>* local, std::vector<Eigen::Matrix4f>* world) {
  if (node < 0 || node >= static_cast<int>(model.nodes.size()) || local->size() != model.nodes.size() ||
      world->size() != model.nodes.size())
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, model.source + ": cannot rotate node " + std::to_string(node));
  // New world W' = R W about the node's origin: L' = P^-1 R P L in the linear part, solved (not
  // inverted) against the parent's linear part P.
  const int parent = model.nodes[node].parent;
  const Eigen::Matrix3f p = parent < 0 ? Eigen::Matrix3f::Identity() : Eigen::Matrix3f((*world)[parent].topLeftCorner<3, 3>());
  Eigen::Matrix4f& l = (*local)[node];
  const Eigen::Matrix3f target = rotation * p * l.topLeftCorner<3, 3>();
  l.topLeftCorner<3, 3>() = p.colPivHouseholderQr().solve(target);
  return world_matrices(model, *local, world);
}

int dominant_node(const avatar::Model& model, const avatar::Primitive& primitive, int skin, int mesh_node,
                  size_t vertex) {
  if (skin < 0 || primitive.joints.empty() || primitive.weights.empty()) return mesh_node;
  int best = 0;
  for (int k = 1; k < 4; ++k)
    if (primitive.weights[vertex][k] > primitive.weights[vertex][best]) best = k;
  return model.skins[skin].joints[primitive.joints[vertex][best]];
}

Eigen::Vector3f skinned_position(const avatar::Primitive& primitive, size_t vertex,
                                 const Eigen::Matrix4f* skin_matrices, const Eigen::Matrix4f& rigid_world,
                                 bool skinned) {
  const Eigen::Vector4f p = primitive.positions[vertex].homogeneous();
  if (!skinned) return (rigid_world * p).head<3>();
  const Eigen::Vector4f w = primitive.weights[vertex];
  const float sum = w.sum();
  Eigen::Matrix4f m = Eigen::Matrix4f::Zero();
  for (int k = 0; k < 4; ++k) m += (sum > 0 ? w[k] / sum : (k == 0 ? 1.0f : 0.0f)) * skin_matrices[primitive.joints[vertex][k]];
  return (m * p).head<3>();
}

}  // namespace comocap::render
