#include "render/pose.hpp"

#include <string>
#include <tuple>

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

namespace {

int bone(const avatar::Model& model, avatar::HumanBone b) { return model.humanoid[static_cast<size_t>(b)]; }
Eigen::Vector3f origin(const std::vector<Eigen::Matrix4f>& world, int node) { return world[node].topRightCorner<3, 1>(); }
Eigen::Matrix3f turn(const Eigen::Vector3f& axis, float degrees) {
  return Eigen::AngleAxisf(degrees * float(M_PI) / 180.0f, axis.normalized()).toRotationMatrix();
}
Eigen::Vector3f horizontal(const Eigen::Vector3f& v) { return Eigen::Vector3f(v.x(), 0.0f, v.z()); }

}  // namespace

Status humanoid_forward(const avatar::Model& model, const std::vector<Eigen::Matrix4f>& world, Eigen::Vector3f* forward) {
  const int l = bone(model, avatar::HumanBone::LeftUpperArm), r = bone(model, avatar::HumanBone::RightUpperArm);
  if (l < 0 || r < 0 || world.size() != model.nodes.size())
    return Status(COMOCAP_ERROR_BONE_UNMAPPED, model.source + ": the humanoid map lacks the upper arms");
  const Eigen::Vector3f left = horizontal(origin(world, l) - origin(world, r));
  if (left.norm() < 1e-6f) return Status(COMOCAP_ERROR_BONE_UNMAPPED, model.source + ": the shoulders coincide");
  *forward = left.normalized().cross(Eigen::Vector3f::UnitY());
  return Status::ok();
}

Status bend_arms(const avatar::Model& model, const ArmBend& bend, std::vector<Eigen::Matrix4f>* local,
                 std::vector<Eigen::Matrix4f>* world) {
  Eigen::Vector3f forward;
  COMOCAP_RETURN_IF_ERROR(humanoid_forward(model, *world, &forward));
  for (auto [up_bone, lo_bone, hand_bone] :
       {std::tuple{avatar::HumanBone::LeftUpperArm, avatar::HumanBone::LeftLowerArm, avatar::HumanBone::LeftHand},
        std::tuple{avatar::HumanBone::RightUpperArm, avatar::HumanBone::RightLowerArm, avatar::HumanBone::RightHand}}) {
    const int up = bone(model, up_bone), lo = bone(model, lo_bone), hand = bone(model, hand_bone);
    if (up < 0 || lo < 0 || hand < 0)
      return Status(COMOCAP_ERROR_BONE_UNMAPPED, model.source + ": the humanoid map lacks an arm bone");
    const Eigen::Vector3f arm = horizontal(origin(*world, lo) - origin(*world, up));
    if (arm.norm() < 1e-6f) return Status(COMOCAP_ERROR_BONE_UNMAPPED, model.source + ": an upper arm points straight down");
    const Eigen::Vector3f d = arm.normalized();
    // Lower (about d x down), then swing forward (about d x forward, i.e. +-Y).
    const Eigen::Matrix3f r = turn(d.cross(forward), bend.forward_degrees) * turn(d.cross(-Eigen::Vector3f::UnitY()), bend.lower_degrees);
    COMOCAP_RETURN_IF_ERROR(rotate_node_in_avatar_frame(model, up, r, local, world));
    const Eigen::Vector3f fore = horizontal(origin(*world, hand) - origin(*world, lo));
    const Eigen::Vector3f axis = fore.norm() > 1e-6f ? fore.normalized().cross(forward) : d.cross(forward);
    if (axis.norm() > 1e-6f) COMOCAP_RETURN_IF_ERROR(rotate_node_in_avatar_frame(model, lo, turn(axis, bend.elbow_degrees), local, world));
  }
  return Status::ok();
}

Status aim_right_arm(const avatar::Model& model, const Eigen::Vector3f& target, std::vector<Eigen::Matrix4f>* local,
                     std::vector<Eigen::Matrix4f>* world) {
  const int up = bone(model, avatar::HumanBone::RightUpperArm), lo = bone(model, avatar::HumanBone::RightLowerArm),
            hand = bone(model, avatar::HumanBone::RightHand);
  if (up < 0 || lo < 0 || hand < 0)
    return Status(COMOCAP_ERROR_BONE_UNMAPPED, model.source + ": the humanoid map lacks a right arm bone");
  // First straighten the forearm along the upper arm, then turn the whole arm onto the target.
  const Eigen::Vector3f upper = origin(*world, lo) - origin(*world, up), fore = origin(*world, hand) - origin(*world, lo);
  COMOCAP_RETURN_IF_ERROR(rotate_node_in_avatar_frame(
      model, lo, Eigen::Quaternionf::FromTwoVectors(fore, upper).toRotationMatrix(), local, world));
  const Eigen::Vector3f arm = origin(*world, hand) - origin(*world, up), aim = target - origin(*world, up);
  if (aim.norm() < 1e-6f) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "aim_right_arm: the target is the shoulder");
  return rotate_node_in_avatar_frame(model, up, Eigen::Quaternionf::FromTwoVectors(arm, aim).toRotationMatrix(), local,
                                     world);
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
