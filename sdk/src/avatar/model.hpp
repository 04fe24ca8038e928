// The avatar model: what the glTF/VRM importer (avatar/gltf_import.cpp, the only file that sees
// tinygltf) produces, and what retargeting poses and the renderer draws. Plain data, glTF
// conventions: metres, Y up, right-handed, column vectors, quaternions (w, x, y, z) in Eigen.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

namespace comocap::avatar {

// A node of the glTF scene graph (joints are nodes too).
struct Node {
  std::string name;
  int parent = -1;                         // index into Model::nodes, -1 for a root
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // rest (bind-time) local TRS
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  int mesh = -1;                           // index into Model::meshes drawn at this node
  int skin = -1;                           // index into Model::skins for a skinned mesh
};

struct Skin {
  std::vector<int> joints;                          // node indices, in the skin's joint order
  std::vector<Eigen::Matrix4f> inverse_bind;        // one per joint
};

// One drawable primitive: triangles with optional skinning attributes (4 influences).
struct Primitive {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;             // empty: the renderer computes flat ones
  std::vector<Eigen::Vector2f> uvs;                 // empty: untextured
  std::vector<std::array<uint16_t, 4>> joints;      // skin joint indices; empty: rigid
  std::vector<Eigen::Vector4f> weights;
  std::vector<uint32_t> indices;                    // triangles
  int material = -1;                                // index into Model::materials
};

struct Mesh {
  std::string name;
  std::vector<Primitive> primitives;
};

struct Texture {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;                        // width * height * 4, top row first
};

struct Material {
  Eigen::Vector4f base_color = Eigen::Vector4f::Ones();
  int base_color_texture = -1;                      // index into Model::textures
};

// The VRM humanoid bone set (VRM 1.0 names; VRM 0.x names map onto these).
enum class HumanBone : int {
  Hips, Spine, Chest, UpperChest, Neck, Head,
  LeftShoulder, LeftUpperArm, LeftLowerArm, LeftHand,
  RightShoulder, RightUpperArm, RightLowerArm, RightHand,
  LeftUpperLeg, LeftLowerLeg, LeftFoot, LeftToes,
  RightUpperLeg, RightLowerLeg, RightFoot, RightToes,
  Count
};

struct Model {
  std::string source;                               // file path, for messages
  std::vector<Node> nodes;
  std::vector<Mesh> meshes;
  std::vector<Skin> skins;
  std::vector<Material> materials;
  std::vector<Texture> textures;
  // Humanoid map: node index per HumanBone, -1 when the avatar lacks that (optional) bone.
  std::array<int, static_cast<size_t>(HumanBone::Count)> humanoid;
  int vrm_version = 0;                              // 0 = plain glTF, 1 = VRM 0.x, 2 = VRM 1.0
  Model() { humanoid.fill(-1); }
};

}  // namespace comocap::avatar
