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
  // Depth of each node, each found once: walk up to a node of known depth (or a root), then set
  // the walk's depths on the way back. Nodes on or under a cycle (or with a parent out of range)
  // get none and are left out, as nothing valid can precede them. O(n).
  constexpr int kUnknown = -1, kOnWalk = -2, kNone = -3;
  std::vector<int> depth(n, kUnknown);
  std::vector<int> walk;
  int max_depth = -1;
  for (int i = 0; i < n; ++i) {
    walk.clear();
    int p = i;
    while (p >= 0 && p < n && depth[p] == kUnknown) {
      depth[p] = kOnWalk;
      walk.push_back(p);
      p = model.nodes[p].parent;
    }
    int d = p == -1 ? -1 : (p >= 0 && p < n && depth[p] >= 0 ? depth[p] : kNone);
    for (auto it = walk.rbegin(); it != walk.rend(); ++it) {
      if (d != kNone) ++d;
      depth[*it] = d;
    }
    if (d > max_depth) max_depth = d;
  }
  // Stable counting sort by depth: the order a sort by (depth, index) gives.
  std::vector<int> start(static_cast<size_t>(max_depth) + 2, 0);
  for (int i = 0; i < n; ++i)
    if (depth[i] >= 0) ++start[depth[i] + 1];
  for (size_t d = 1; d < start.size(); ++d) start[d] += start[d - 1];
  std::vector<int> order(static_cast<size_t>(start.back()));
  for (int i = 0; i < n; ++i)
    if (depth[i] >= 0) order[start[depth[i]]++] = i;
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
