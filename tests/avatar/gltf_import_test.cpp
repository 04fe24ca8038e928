// The glTF/VRM importer on the sample avatars, on small fixtures for each naming convention, and on
// every kind of bad input the issue lists (each a clear error, the output untouched).
#include "avatar/gltf_import.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "avatar/world.hpp"

namespace comocap::avatar {
namespace {

const std::string kAvatars = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars/";
const std::string kFixtures = std::string(COMOCAP_TEST_DATA_DIR) + "/avatar/";

int bone(const Model& m, HumanBone b) { return m.humanoid[static_cast<int>(b)]; }
std::string bone_name(const Model& m, HumanBone b) { return bone(m, b) >= 0 ? m.nodes[bone(m, b)].name : "<none>"; }

// A sentinel model: failed loads must leave it exactly as it was.
Model sentinel() {
  Model m;
  m.source = "sentinel";
  m.nodes.resize(1);
  m.nodes[0].name = "untouched";
  return m;
}
void expect_untouched(const Model& m) {
  EXPECT_EQ(m.source, "sentinel");
  ASSERT_EQ(m.nodes.size(), 1u);
  EXPECT_EQ(m.nodes[0].name, "untouched");
}

TEST(GltfImport, HumanMaleGlbUnrealNames) {
  Model m;
  Status st = load_avatar(kAvatars + "human-male.glb", &m);
  ASSERT_TRUE(st) << st.message();
  EXPECT_EQ(m.vrm_version, 0);
  ASSERT_EQ(m.skins.size(), 1u);
  EXPECT_EQ(m.skins[0].joints.size(), 66u);
  EXPECT_EQ(m.skins[0].inverse_bind.size(), 66u);
  EXPECT_EQ(bone_name(m, HumanBone::Hips), "pelvis");
  EXPECT_EQ(bone_name(m, HumanBone::Spine), "spine_01");
  EXPECT_EQ(bone_name(m, HumanBone::UpperChest), "spine_03");
  EXPECT_EQ(bone_name(m, HumanBone::LeftUpperArm), "upperarm_l");
  EXPECT_EQ(bone_name(m, HumanBone::RightHand), "hand_r");
  EXPECT_EQ(bone_name(m, HumanBone::LeftToes), "ball_l");
  size_t vertices = 0;
  for (const Mesh& mesh : m.meshes)
    for (const Primitive& p : mesh.primitives) {
      vertices += p.positions.size();
      EXPECT_EQ(p.joints.size(), p.positions.size());
      EXPECT_EQ(p.weights.size(), p.positions.size());
      EXPECT_EQ(p.indices.size() % 3, 0u);
    }
  EXPECT_EQ(vertices, 7399u);
  ASSERT_EQ(m.textures.size(), 1u);
  EXPECT_GT(m.textures[0].width, 0);
  EXPECT_EQ(m.textures[0].rgba.size(), size_t(m.textures[0].width) * m.textures[0].height * 4);
  bool textured = false;
  for (const Material& mat : m.materials) textured |= mat.base_color_texture == 0;
  EXPECT_TRUE(textured);

  // Rest pose: skinning matrices are identity (joint world x inverse bind), the head is ~1.6 m up.
  const Matrix4dVector world = rest_world_matrices(m);
  std::vector<Eigen::Matrix4f> skinning(m.skins[0].joints.size());
  skinning_matrices(m, 0, world, skinning.data());
  for (const Eigen::Matrix4f& s : skinning) EXPECT_TRUE(s.isApprox(Eigen::Matrix4f::Identity(), 1e-3f)) << s;
  const double head_y = world[bone(m, HumanBone::Head)](1, 3);
  EXPECT_GT(head_y, 1.4);
  EXPECT_LT(head_y, 1.85);
  EXPECT_GT(world[bone(m, HumanBone::LeftHand)](0, 3), 0.3);  // glTF faces +Z: the left hand is +X
}

TEST(GltfImport, CryptovoxelsVrm0Map) {
  Model m;
  Status st = load_avatar(kAvatars + "cryptovoxels_vrm0.vrm", &m);
  ASSERT_TRUE(st) << st.message();
  EXPECT_EQ(m.vrm_version, 1);
  ASSERT_EQ(m.skins.size(), 1u);
  EXPECT_EQ(m.skins[0].joints.size(), 57u);
  EXPECT_EQ(bone_name(m, HumanBone::RightHand), "Right wrist");
  EXPECT_EQ(bone_name(m, HumanBone::LeftLowerArm), "Left elbow");
  EXPECT_EQ(bone_name(m, HumanBone::Head), "Head");
  const Matrix4dVector world = rest_world_matrices(m);
  std::vector<Eigen::Matrix4f> skinning(m.skins[0].joints.size());
  skinning_matrices(m, 0, world, skinning.data());
  // This file's node rest pose is not exactly its bind pose (the legs are rotated a little), but the
  // hips (joint 0) are bound where they rest.
  EXPECT_TRUE(skinning[0].isApprox(Eigen::Matrix4f::Identity(), 1e-4f)) << skinning[0];
  // Left and right hands are (nearly) mirrored across x = 0; VRM 0.x faces -Z, so its left is -X.
  const double lx = world[bone(m, HumanBone::LeftHand)](0, 3), rx = world[bone(m, HumanBone::RightHand)](0, 3);
  EXPECT_NEAR(lx, -rx, 0.01);
  EXPECT_LT(lx, -0.3);
}

TEST(GltfImport, RobotVrm1RigidParts) {
  Model m;
  Status st = load_avatar(kAvatars + "VRMAddon_debug_robot_vrm1.vrm", &m);
  ASSERT_TRUE(st) << st.message();
  EXPECT_EQ(m.vrm_version, 2);
  EXPECT_TRUE(m.skins.empty());
  for (int b = 0; b < static_cast<int>(HumanBone::Count); ++b)
    if (human_bone_required(static_cast<HumanBone>(b))) {
      EXPECT_GE(m.humanoid[b], 0) << human_bone_name(static_cast<HumanBone>(b));
    }
  int meshes_on_bones = 0;
  for (const Node& n : m.nodes) meshes_on_bones += n.mesh >= 0 && n.parent >= 0;
  EXPECT_GT(meshes_on_bones, 5);
  EXPECT_EQ(m.textures.size(), 3u);
}

TEST(GltfImport, SkinnedMinVrm0Fixture) {
  Model m;
  Status st = load_avatar(kAvatars + "VRMAddon_skinned_min_vrm0.vrm", &m);
  ASSERT_TRUE(st) << st.message();
  EXPECT_EQ(m.skins.at(0).joints.size(), 17u);
  EXPECT_EQ(bone_name(m, HumanBone::LeftUpperArm), "upper_arm.L");
}

TEST(GltfImport, NamingConventions) {
  struct Case { const char* file; const char* hips; const char* left_upper_arm; const char* right_foot; const char* chest; };
  for (const Case& c : {Case{"mixamo_skeleton.gltf", "mixamorig:Hips", "mixamorig:LeftArm", "mixamorig:RightFoot", "mixamorig:Spine1"},
                        Case{"blender_skeleton.gltf", "hips", "upper_arm.L", "foot.R", "chest"},
                        Case{"cmu_skeleton.gltf", "Hips", "LeftArm", "RightFoot", "Spine"}}) {
    Model m;
    Status st = load_avatar(kFixtures + c.file, &m);
    ASSERT_TRUE(st) << c.file << ": " << st.message();
    EXPECT_EQ(bone_name(m, HumanBone::Hips), c.hips) << c.file;
    EXPECT_EQ(bone_name(m, HumanBone::LeftUpperArm), c.left_upper_arm) << c.file;
    EXPECT_EQ(bone_name(m, HumanBone::RightFoot), c.right_foot) << c.file;
    EXPECT_EQ(bone_name(m, HumanBone::Chest), c.chest) << c.file;
  }
}

TEST(GltfImport, BoneMapOverridesNames) {
  // Unnamed bones map only through a bone map.
  Model m = sentinel();
  Status st = load_avatar(kFixtures + "unnamed_skeleton.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_BONE_UNMAPPED);
  EXPECT_NE(st.message().find("'hips'"), std::string::npos) << st.message();
  expect_untouched(m);
  ImportOptions options;
  options.bone_map_path = kFixtures + "bone_map_unnamed.json";
  st = load_avatar(kFixtures + "unnamed_skeleton.gltf", options, &m);
  ASSERT_TRUE(st) << st.message();
  EXPECT_EQ(bone_name(m, HumanBone::LeftHand), "bone08");
  // Overriding a convention-found bone on human-male.
  Model h;
  options = ImportOptions();
  options.bone_map_json = R"({"humanoid": {"chest": "spine_03", "upperChest": null}})";
  st = load_avatar(kAvatars + "human-male.glb", options, &h);
  ASSERT_TRUE(st) << st.message();
  EXPECT_EQ(bone_name(h, HumanBone::Chest), "spine_03");
  EXPECT_EQ(bone(h, HumanBone::UpperChest), -1);
}

TEST(GltfImportBadInput, TruncatedGlb) {
  Model m = sentinel();
  Status st = load_avatar(kFixtures + "truncated.glb", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("truncated.glb"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("truncated at offset 4282"), std::string::npos) << st.message();
  expect_untouched(m);
}

TEST(GltfImportBadInput, CorruptGlb) {
  Model m = sentinel();
  Status st = load_avatar(kFixtures + "corrupt.glb", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("corrupt.glb"), std::string::npos) << st.message();
  expect_untouched(m);
}

TEST(GltfImportBadInput, NoSkin) {
  Model m = sentinel();
  Status st = load_avatar(kFixtures + "no_skin.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_NO_SKIN);
  EXPECT_NE(st.message().find("no skin"), std::string::npos) << st.message();
  expect_untouched(m);
}

TEST(GltfImportBadInput, SkinJointsNotInScene) {
  Model m = sentinel();
  Status st = load_avatar(kFixtures + "joints_not_in_scene.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("'orphan_a' is not in the scene"), std::string::npos) << st.message();
  expect_untouched(m);
}

TEST(GltfImportBadInput, NanInInverseBindMatrices) {
  Model m = sentinel();
  Status st = load_avatar(kFixtures + "nan_inverse_bind.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("inverse bind matrices"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("not finite"), std::string::npos) << st.message();
  expect_untouched(m);
}

TEST(GltfImportBadInput, BoneMapNamesMissingNode) {
  Model m = sentinel();
  ImportOptions options;
  options.bone_map_path = kFixtures + "bone_map_missing_node.json";
  Status st = load_avatar(kAvatars + "human-male.glb", options, &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_BONE_MAP);
  EXPECT_NE(st.message().find("'no_such_hand'"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("leftHand"), std::string::npos) << st.message();
  expect_untouched(m);
  // apply_bone_map on a loaded model changes nothing on failure either.
  Model h;
  ASSERT_TRUE(load_avatar(kAvatars + "human-male.glb", &h));
  const auto before = h.humanoid;
  st = apply_bone_map(R"({"humanoid": {"hips": "nope"}})", "inline", &h);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_BONE_MAP);
  EXPECT_EQ(h.humanoid, before);
  st = apply_bone_map(R"({"humanoid": {"tail": "pelvis"}})", "inline", &h);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_BONE_MAP);
  st = apply_bone_map("{not json", "inline", &h);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_PARSE);
  EXPECT_EQ(h.humanoid, before);
}

TEST(GltfImportBadInput, NoHumanoidMapping) {
  Model m = sentinel();
  Status st = load_avatar(kFixtures + "unnamed_skeleton.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_BONE_UNMAPPED);
  EXPECT_NE(st.message().find("required humanoid bone"), std::string::npos) << st.message();
  expect_untouched(m);
}

TEST(GltfImportBadInput, MissingFileAndEmptyMemory) {
  Model m = sentinel();
  EXPECT_EQ(load_avatar(kFixtures + "does_not_exist.glb", &m).code(), COMOCAP_ERROR_FILE_IO);
  EXPECT_EQ(load_avatar_from_memory(nullptr, 0, "empty", ImportOptions(), &m).code(), COMOCAP_ERROR_AVATAR_LOAD);
  const std::string junk = "glTF\x02\0\0\0\xff\xff\xff\xff";
  EXPECT_EQ(load_avatar_from_memory(reinterpret_cast<const uint8_t*>(junk.data()), junk.size(), "junk", ImportOptions(), &m).code(),
            COMOCAP_ERROR_AVATAR_LOAD);
  expect_untouched(m);
}

// Inputs the fuzzer kept (tests/fuzz/corpus/avatar/): each must load or fail cleanly.
TEST(GltfImportBadInput, FuzzCorpusReplays) {
  const std::filesystem::path corpus = std::filesystem::path(COMOCAP_SOURCE_DIR) / "tests/fuzz/corpus/avatar";
  ASSERT_TRUE(std::filesystem::is_directory(corpus));
  int replayed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(corpus)) {
    std::ifstream f(entry.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    Model m;
    Status st = load_avatar_from_memory(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(),
                                        entry.path().filename().string(), ImportOptions(), &m);
    if (!st) {
      EXPECT_FALSE(st.message().empty()) << entry.path();
    }
    ++replayed;
  }
  EXPECT_GT(replayed, 0);
}

}  // namespace
}  // namespace comocap::avatar
