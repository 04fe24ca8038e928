#include "avatar/world.hpp"

namespace comocap::avatar {

Eigen::Matrix4d local_matrix(const Eigen::Vector3d& t, const Eigen::Quaterniond& r, const Eigen::Vector3d& s) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = r.toRotationMatrix() * s.asDiagonal();
  m.topRightCorner<3, 1>() = t;
  return m;
}

std::vector<int> parent_first_order(const Model& model) {
  const int n = static_cast<int>(model.nodes.size());
  std::vector<int> order;
  order.reserve(n);
  // Depth of each node (acyclic by construction), then a stable sort by depth.
  std::vector<int> depth(n, 0);
  for (int i = 0; i < n; ++i) {
    int d = 0;
    for (int p = model.nodes[i].parent; p >= 0 && d <= n; p = model.nodes[p].parent) ++d;
    depth[i] = d;
  }
  for (int d = 0; static_cast<int>(order.size()) < n && d <= n; ++d)
    for (int i = 0; i < n; ++i)
      if (depth[i] == d) order.push_back(i);
  return order;
}

void rest_world_matrices(const Model& model, const std::vector<int>& order, Matrix4dVector* world) {
  world->resize(model.nodes.size());
  for (int i : order) {
    const Node& n = model.nodes[i];
    (*world)[i] = n.parent >= 0 ? Eigen::Matrix4d((*world)[n.parent] * local_matrix(n)) : local_matrix(n);
  }
}

Matrix4dVector rest_world_matrices(const Model& model) {
  Matrix4dVector world;
  rest_world_matrices(model, parent_first_order(model), &world);
  return world;
}

void skinning_matrices(const Model& model, int skin, const Matrix4dVector& world, Eigen::Matrix4f* out) {
  const Skin& s = model.skins[skin];
  for (size_t j = 0; j < s.joints.size(); ++j)
    out[j] = world[s.joints[j]].cast<float>() * s.inverse_bind[j];
}

}  // namespace comocap::avatar
