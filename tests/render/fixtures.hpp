// Procedural skinned avatars for the renderer's tests: a two-bone skinned capsule and a small
// humanoid whose head, hands and feet are spheres centred on known points of their joints, so that
// where they must appear in an image follows from the pose alone.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "avatar/model.hpp"
#include "render/context.hpp"
#include "render/pose.hpp"

namespace comocap::render::testing {

using avatar::HumanBone;
using avatar::Model;

inline int add_node(Model* m, const std::string& name, int parent, const Eigen::Vector3d& t) {
  avatar::Node n;
  n.name = name;
  n.parent = parent;
  n.translation = t;
  m->nodes.push_back(n);
  return static_cast<int>(m->nodes.size()) - 1;
}

// Appends a sphere (radius r, centre c in the avatar frame at rest) weighted fully to skin joint j.
inline void add_sphere(avatar::Primitive* p, const Eigen::Vector3f& c, float r, uint16_t j, int rings = 10, int segs = 16) {
  const uint32_t base = static_cast<uint32_t>(p->positions.size());
  for (int a = 0; a <= rings; ++a) {
    const float phi = float(M_PI) * a / rings;
    for (int b = 0; b <= segs; ++b) {
      const float th = 2.0f * float(M_PI) * b / segs;
      const Eigen::Vector3f n(std::sin(phi) * std::cos(th), std::cos(phi), std::sin(phi) * std::sin(th));
      p->positions.push_back(c + r * n);
      p->normals.push_back(n);
      p->uvs.push_back({float(b) / segs, float(a) / rings});
      p->joints.push_back({j, 0, 0, 0});
      p->weights.push_back({1, 0, 0, 0});
    }
  }
  for (int a = 0; a < rings; ++a)
    for (int b = 0; b < segs; ++b) {
      const uint32_t i0 = base + a * (segs + 1) + b, i1 = i0 + segs + 1;
      // Counter-clockwise seen from outside.
      p->indices.insert(p->indices.end(), {i0, i0 + 1, i1, i0 + 1, i1 + 1, i1});
    }
}

// Appends a tube from a to b (rest, avatar frame) of radius r. Weights go from joint ja to jb over
// the last `blend` fraction of the length (linear-blend skinning around the joint at b).
inline void add_tube(avatar::Primitive* p, const Eigen::Vector3f& a, const Eigen::Vector3f& b, float r, uint16_t ja,
                     uint16_t jb, float blend, int rings = 12, int segs = 14) {
  const Eigen::Vector3f axis = (b - a).normalized();
  const Eigen::Vector3f helper = std::abs(axis.y()) < 0.9f ? Eigen::Vector3f::UnitY() : Eigen::Vector3f::UnitX();
  const Eigen::Vector3f u = axis.cross(helper).normalized(), v = axis.cross(u);
  const uint32_t base = static_cast<uint32_t>(p->positions.size());
  for (int k = 0; k <= rings; ++k) {
    const float s = float(k) / rings;
    const float w = blend > 0 ? std::clamp((s - (1.0f - blend)) / blend, 0.0f, 1.0f) * 0.5f : 0.0f;
    for (int q = 0; q <= segs; ++q) {
      const float th = 2.0f * float(M_PI) * q / segs;
      const Eigen::Vector3f n = std::cos(th) * u + std::sin(th) * v;
      p->positions.push_back(a + s * (b - a) + r * n);
      p->normals.push_back(n);
      p->uvs.push_back({float(q) / segs, s});
      p->joints.push_back({ja, jb, 0, 0});
      p->weights.push_back({1.0f - w, w, 0, 0});
    }
  }
  for (int k = 0; k < rings; ++k)
    for (int q = 0; q < segs; ++q) {
      const uint32_t i0 = base + k * (segs + 1) + q, i1 = i0 + segs + 1;
      // Counter-clockwise seen from outside (axis x dtheta points outwards).
      p->indices.insert(p->indices.end(), {i0, i0 + 1, i1, i0 + 1, i1 + 1, i1});
    }
}

// Inverse bind matrices of a skin whose joints have only translations at rest.
inline void finish_skin(Model* m, int mesh_node) {
  std::vector<Eigen::Matrix4f> local, world;
  rest_local_matrices(*m, &local);
  (void)world_matrices(*m, local, &world);
  avatar::Skin& skin = m->skins[0];
  skin.inverse_bind.clear();
  for (int j : skin.joints) {
    Eigen::Matrix4f ib = Eigen::Matrix4f::Identity();
    ib.topRightCorner<3, 1>() = -world[j].topRightCorner<3, 1>();
    skin.inverse_bind.push_back(ib);
  }
  m->nodes[mesh_node].mesh = 0;
  m->nodes[mesh_node].skin = 0;
}

// Two bones along +X from (0, 1, 0): upper (0.4 m) and lower (0.4 m), one tube skinned across the
// elbow, and a sphere at the tip.
inline Model two_bone_capsule() {
  Model m;
  m.source = "two-bone capsule";
  const int root = add_node(&m, "root", -1, {0, 1, 0});
  const int elbow = add_node(&m, "elbow", root, {0.4, 0, 0});
  const int tip = add_node(&m, "tip", elbow, {0.4, 0, 0});
  const int mesh_node = add_node(&m, "mesh", -1, {0, 0, 0});
  m.skins.push_back({{root, elbow, tip}, {}});
  avatar::Mesh mesh;
  mesh.name = "capsule";
  avatar::Primitive p;
  add_tube(&p, {0, 1, 0}, {0.4f, 1, 0}, 0.07f, 0, 1, 0.25f);
  add_tube(&p, {0.4f, 1, 0}, {0.8f, 1, 0}, 0.07f, 1, 2, 0.0f);
  add_sphere(&p, {0.8f, 1, 0}, 0.09f, 2);
  add_sphere(&p, {0.0f, 1, 0}, 0.07f, 0);
  add_sphere(&p, {0.4f, 1, 0}, 0.07f, 1);
  p.material = 0;
  mesh.primitives.push_back(p);
  m.meshes.push_back(mesh);
  m.materials.push_back({Eigen::Vector4f(0.85f, 0.55f, 0.30f, 1.0f), -1});
  finish_skin(&m, mesh_node);
  return m;
}

// Where the sphere of each end part sits, relative to its joint, in that joint's frame.
struct EndPart {
  HumanBone bone;
  Eigen::Vector3f offset;  // sphere centre from the joint origin (rest orientation = avatar frame)
  float radius;
};
inline std::vector<EndPart> humanoid_end_parts() {
  return {{HumanBone::Head, {0, 0.11f, 0}, 0.11f},
          {HumanBone::LeftHand, {0.06f, 0, 0}, 0.055f},
          {HumanBone::RightHand, {-0.06f, 0, 0}, 0.055f},
          {HumanBone::LeftFoot, {0, -0.03f, 0.05f}, 0.06f},
          {HumanBone::RightFoot, {0, -0.03f, 0.05f}, 0.06f}};
}

// A 1.7 m humanoid in T-pose facing +Z (its left hand towards +X), feet on y = 0. One textured
// torso (checker), tubes for limbs, spheres for head, hands and feet.
inline Model stick_humanoid(const Eigen::Vector4f& color = Eigen::Vector4f(0.55f, 0.75f, 0.95f, 1.0f)) {
  Model m;
  m.source = "stick humanoid";
  m.vrm_version = 0;
  auto hb = [&](HumanBone b, int node) { m.humanoid[static_cast<size_t>(b)] = node; };
  const int hips = add_node(&m, "hips", -1, {0, 0.95, 0});
  const int chest = add_node(&m, "chest", hips, {0, 0.35, 0});
  const int neck = add_node(&m, "neck", chest, {0, 0.17, 0});
  const int head = add_node(&m, "head", neck, {0, 0.08, 0});
  const int l_up = add_node(&m, "upperarm_l", chest, {0.18, 0.12, 0});
  const int l_lo = add_node(&m, "lowerarm_l", l_up, {0.28, 0, 0});
  const int l_hand = add_node(&m, "hand_l", l_lo, {0.25, 0, 0});
  const int r_up = add_node(&m, "upperarm_r", chest, {-0.18, 0.12, 0});
  const int r_lo = add_node(&m, "lowerarm_r", r_up, {-0.28, 0, 0});
  const int r_hand = add_node(&m, "hand_r", r_lo, {-0.25, 0, 0});
  const int l_thigh = add_node(&m, "thigh_l", hips, {0.1, -0.05, 0});
  const int l_calf = add_node(&m, "calf_l", l_thigh, {0, -0.42, 0});
  const int l_foot = add_node(&m, "foot_l", l_calf, {0, -0.39, 0});
  const int r_thigh = add_node(&m, "thigh_r", hips, {-0.1, -0.05, 0});
  const int r_calf = add_node(&m, "calf_r", r_thigh, {0, -0.42, 0});
  const int r_foot = add_node(&m, "foot_r", r_calf, {0, -0.39, 0});
  const int mesh_node = add_node(&m, "body", -1, {0, 0, 0});
  hb(HumanBone::Hips, hips), hb(HumanBone::Chest, chest), hb(HumanBone::Neck, neck), hb(HumanBone::Head, head);
  hb(HumanBone::LeftUpperArm, l_up), hb(HumanBone::LeftLowerArm, l_lo), hb(HumanBone::LeftHand, l_hand);
  hb(HumanBone::RightUpperArm, r_up), hb(HumanBone::RightLowerArm, r_lo), hb(HumanBone::RightHand, r_hand);
  hb(HumanBone::LeftUpperLeg, l_thigh), hb(HumanBone::LeftLowerLeg, l_calf), hb(HumanBone::LeftFoot, l_foot);
  hb(HumanBone::RightUpperLeg, r_thigh), hb(HumanBone::RightLowerLeg, r_calf), hb(HumanBone::RightFoot, r_foot);
  // Skin joint order = node order of the joints above.
  std::vector<int> joints = {hips, chest, neck, head, l_up, l_lo, l_hand, r_up, r_lo, r_hand,
                             l_thigh, l_calf, l_foot, r_thigh, r_calf, r_foot};
  m.skins.push_back({joints, {}});
  auto j = [&](int node) {
    for (size_t k = 0; k < joints.size(); ++k)
      if (joints[k] == node) return static_cast<uint16_t>(k);
    return uint16_t(0);
  };
  std::vector<Eigen::Matrix4f> local, world;
  rest_local_matrices(m, &local);
  (void)world_matrices(m, local, &world);
  auto at = [&](int node) { return Eigen::Vector3f(world[node].topRightCorner<3, 1>()); };

  avatar::Mesh mesh;
  mesh.name = "body";
  avatar::Primitive torso, limbs;
  add_tube(&torso, at(hips) + Eigen::Vector3f(0, -0.05f, 0), at(chest), 0.14f, j(hips), j(chest), 0.3f);
  add_tube(&torso, at(chest), at(neck), 0.16f, j(chest), j(neck), 0.2f);
  torso.material = 1;
  add_tube(&limbs, at(neck), at(head), 0.05f, j(neck), j(head), 0.0f);
  for (auto [a, b, c] : {std::tuple{l_up, l_lo, l_hand}, std::tuple{r_up, r_lo, r_hand}}) {
    add_tube(&limbs, at(a), at(b), 0.045f, j(a), j(b), 0.2f);
    add_tube(&limbs, at(b), at(c), 0.04f, j(b), j(c), 0.0f);
  }
  for (auto [a, b, c] : {std::tuple{l_thigh, l_calf, l_foot}, std::tuple{r_thigh, r_calf, r_foot}}) {
    add_tube(&limbs, at(a), at(b), 0.065f, j(a), j(b), 0.2f);
    add_tube(&limbs, at(b), at(c), 0.05f, j(b), j(c), 0.0f);
  }
  for (const EndPart& e : humanoid_end_parts()) {
    const int node = m.humanoid[static_cast<size_t>(e.bone)];
    add_sphere(&limbs, at(node) + e.offset, e.radius, j(node));
  }
  limbs.material = 0;
  mesh.primitives = {torso, limbs};
  m.meshes.push_back(mesh);
  m.materials.push_back({color, -1});
  m.materials.push_back({Eigen::Vector4f(1, 1, 1, 1), 0});
  // An 8x8 checker texture for the torso.
  avatar::Texture checker;
  checker.width = checker.height = 8;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      const bool dark = (x + y) % 2;
      checker.rgba.insert(checker.rgba.end(), {uint8_t(dark ? 60 : 230), uint8_t(dark ? 90 : 200), uint8_t(dark ? 160 : 120), 255});
    }
  m.textures.push_back(checker);
  finish_skin(&m, mesh_node);
  return m;
}

// A posed instance: local/world/skinning matrices of one model.
struct Pose {
  std::vector<Eigen::Matrix4f> local, world, skinning;
};

inline Pose rest_pose(const Model& m) {
  Pose p;
  rest_local_matrices(m, &p.local);
  (void)world_matrices(m, p.local, &p.world);
  skinning_matrices(m, p.world, &p.skinning);
  return p;
}

inline Eigen::Matrix3f rotation_about(const Eigen::Vector3f& axis, float degrees) {
  return Eigen::AngleAxisf(degrees * float(M_PI) / 180.0f, axis.normalized()).toRotationMatrix();
}

// Bent arms (render/pose.hpp: bend_arms) from the rest pose.
inline Pose bent_arm_pose(const Model& m, float lower = 50.0f, float forward = 35.0f, float elbow = 70.0f) {
  Pose p = rest_pose(m);
  const Status s = bend_arms(m, ArmBend{lower, forward, elbow}, &p.local, &p.world);
  if (!s) ADD_FAILURE() << s.message();
  skinning_matrices(m, p.world, &p.skinning);
  return p;
}

inline Eigen::Matrix4f translation(float x, float y, float z) {
  Eigen::Matrix4f t = Eigen::Matrix4f::Identity();
  t.topRightCorner<3, 1>() = Eigen::Vector3f(x, y, z);
  return t;
}

inline Eigen::Matrix4f yaw(float degrees) {
  Eigen::Matrix4f t = Eigen::Matrix4f::Identity();
  t.topLeftCorner<3, 3>() = rotation_about(Eigen::Vector3f::UnitY(), degrees);
  return t;
}

}  // namespace comocap::render::testing
