// The glTF/VRM importer on the sample avatars, on small fixtures for each naming convention, and on
// every kind of bad input the issue lists (each a clear error, the output untouched).
#include "avatar/gltf_import.hpp"

#include <gtest/gtest.h>

#include <pthread.h>

#include <cfloat>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>

#include "avatar/world.hpp"
#include "core/limits.hpp"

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

// ---- hostile structure: nesting, long chains, degenerate transforms ----------------------------

// A minimal humanoid (the 15 required bones, Blender names, a skin over them) below `links` chain
// nodes. The chain runs root-last: the scene root is link links-1, link k's child is link k-1,
// link 0's child is the hips (the worst order for a walk that propagates by index). `transform`
// gives each node's transform members (default: a translation); `root_extra` is appended to the
// root object (e.g. an "extras" member).
struct BoneSpec { const char* name; int parent; double x, y, z; };
const BoneSpec kBones[] = {
    {"hips", -1, 0, 1, 0},          {"spine", 0, 0, 0.2, 0},          {"head", 1, 0, 0.4, 0},
    {"upper_arm.L", 1, 0.2, 0.3, 0}, {"forearm.L", 3, 0.3, 0, 0},     {"hand.L", 4, 0.25, 0, 0},
    {"upper_arm.R", 1, -0.2, 0.3, 0}, {"forearm.R", 6, -0.3, 0, 0},   {"hand.R", 7, -0.25, 0, 0},
    {"thigh.L", 0, 0.1, -0.05, 0},   {"shin.L", 9, 0, -0.45, 0},      {"foot.L", 10, 0, -0.45, 0.05},
    {"thigh.R", 0, -0.1, -0.05, 0},  {"shin.R", 12, 0, -0.45, 0},     {"foot.R", 13, 0, -0.45, 0.05},
};
constexpr int kBoneNodes = sizeof(kBones) / sizeof(kBones[0]);

std::string humanoid_gltf(int links, const std::function<std::string(int)>& transform = nullptr,
                          const std::string& root_extra = "", bool hidden_leaf = false) {
  const int hips = links, total = links + kBoneNodes + (hidden_leaf ? 1 : 0);
  std::string j = R"({"asset":{"version":"2.0","generator":"gltf_import_test"},"scene":0,"scenes":[{"nodes":[)" +
                  std::to_string(links > 0 ? links - 1 : hips) + "]}],\"nodes\":[";
  auto tr = [&](int i, const std::string& def) { return transform ? transform(i) : def; };
  for (int k = 0; k < links; ++k) {
    j += "{\"name\":\"link" + std::to_string(k) + "\",\"children\":[" + std::to_string(k > 0 ? k - 1 : hips) + "]";
    const std::string t = tr(k, "\"translation\":[0,0.00001,0]");
    j += (t.empty() ? "" : "," + t) + "},";
  }
  for (int b = 0; b < kBoneNodes; ++b) {
    const int i = hips + b;
    j += "{\"name\":\"" + std::string(kBones[b].name) + "\"";
    std::string children;
    for (int c = 0; c < kBoneNodes; ++c)
      if (kBones[c].parent == b) children += (children.empty() ? "" : ",") + std::to_string(hips + c);
    if (hidden_leaf && b == 2) children += (children.empty() ? "" : ",") + std::to_string(total - 1);
    if (!children.empty()) j += ",\"children\":[" + children + "]";
    char t[128];
    std::snprintf(t, sizeof t, "\"translation\":[%g,%g,%g]", kBones[b].x, kBones[b].y, kBones[b].z);
    const std::string member = tr(i, t);
    j += (member.empty() ? "" : "," + member) + "}" + (i + 1 < total ? "," : "");
  }
  if (hidden_leaf) j += R"({"name":"hidden","scale":[0,0,0]})";
  j += "],\"skins\":[{\"joints\":[";
  for (int b = 0; b < kBoneNodes; ++b) j += (b ? "," : "") + std::to_string(hips + b);
  j += "]}]" + root_extra + "}";
  return j;
}

// The same JSON as a binary glTF (.glb): header, JSON chunk padded with spaces, no BIN chunk.
std::string glb(std::string json) {
  while (json.size() % 4) json += ' ';
  std::string out(20, '\0');
  auto put = [&](size_t at, uint32_t v) { for (int k = 0; k < 4; ++k) out[at + k] = static_cast<char>(v >> (8 * k)); };
  std::memcpy(&out[0], "glTF", 4);
  put(4, 2);
  put(8, static_cast<uint32_t>(20 + json.size()));
  put(12, static_cast<uint32_t>(json.size()));
  std::memcpy(&out[16], "JSON", 4);
  return out + json;
}

Status load_bytes(const std::string& bytes, const std::string& name, Model* m, const ImportOptions& options = ImportOptions()) {
  return load_avatar_from_memory(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), name, options, m);
}

// Runs the load on a thread with a 256 KB stack: a parser that recursed per nesting level would
// overflow it (and crash the test) long before 10,000 levels.
Status load_on_small_stack(const std::string& bytes, const std::string& name, const ImportOptions& options = ImportOptions()) {
  struct Job { const std::string* bytes; const std::string* name; const ImportOptions* options; Status st; Model m; };
  Job job{&bytes, &name, &options, Status::ok(), Model()};
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  EXPECT_EQ(pthread_attr_setstacksize(&attr, 256 * 1024), 0);
  pthread_t thread;
  const int rc = pthread_create(&thread, &attr, [](void* p) -> void* {
    Job* j = static_cast<Job*>(p);
    j->st = load_bytes(*j->bytes, *j->name, &j->m, *j->options);
    return nullptr;
  }, &job);
  pthread_attr_destroy(&attr);
  EXPECT_EQ(rc, 0);
  if (rc == 0) pthread_join(thread, nullptr);
  return job.st;
}

std::string nested_arrays(int depth) { return std::string(depth, '[') + std::string(depth, ']'); }

TEST(GltfImportHostile, DeepNestingRefusedWithoutRecursion) {
  const std::string prefix = R"({"asset":{"version":"2.0"},"extras":)";
  for (int depth : {10000, 100000}) {
    const std::string json = prefix + nested_arrays(depth) + "}";
    // The root object is level 1, "extras" level 2: level kMaxJsonDepth + 1 is the
    // kMaxJsonDepth-th '['.
    const size_t at = prefix.size() + limits::kMaxJsonDepth - 1;
    for (bool binary : {false, true}) {
      const std::string name = std::string("deep") + std::to_string(depth) + (binary ? ".glb" : ".gltf");
      const Status st = load_on_small_stack(binary ? glb(json) : json, name);
      EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD) << name;
      EXPECT_NE(st.message().find(name), std::string::npos) << st.message();
      EXPECT_NE(st.message().find("byte offset " + std::to_string(at + (binary ? 20 : 0))), std::string::npos) << st.message();
      EXPECT_NE(st.message().find("deeper than 64 levels"), std::string::npos) << st.message();
      EXPECT_NE(st.message().find("limits::kMaxJsonDepth"), std::string::npos) << st.message();
    }
  }
  // A bone map is JSON too.
  ImportOptions options;
  options.bone_map_json = "{\"humanoid\":" + nested_arrays(100000) + "}";
  const Status st = load_on_small_stack(humanoid_gltf(0), "mapped.gltf", options);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_PARSE);
  EXPECT_NE(st.message().find("limits::kMaxJsonDepth"), std::string::npos) << st.message();
}

TEST(GltfImportHostile, NestingAtTheLimitLoadsOnASmallStack) {
  // Root level 1, "extras" 2: 63 arrays reach level 64 exactly.
  for (bool binary : {false, true}) {
    const std::string json = humanoid_gltf(2, nullptr, ",\"extras\":" + nested_arrays(limits::kMaxJsonDepth - 1));
    Status st = load_on_small_stack(binary ? glb(json) : json, "at_limit");
    EXPECT_TRUE(st) << st.message();
    const std::string over = humanoid_gltf(2, nullptr, ",\"extras\":" + nested_arrays(limits::kMaxJsonDepth));
    st = load_on_small_stack(binary ? glb(over) : over, "over_limit");
    EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
    EXPECT_NE(st.message().find("limits::kMaxJsonDepth"), std::string::npos) << st.message();
  }
}

TEST(GltfImportHostile, BracketsInsideStringsDoNotCount) {
  // An escaped quote keeps the brackets inside the string: loads.
  std::string json = humanoid_gltf(0);
  const std::string gen = "\"generator\":\"gltf_import_test\"";
  std::string inside = "\"generator\":\"x\\\"" + std::string(200, '[') + "\\\\\\\"{{{\"";
  json.replace(json.find(gen), gen.size(), inside);
  Model m;
  Status st = load_bytes(json, "strings.gltf", &m);
  EXPECT_TRUE(st) << st.message();
  // An escaped backslash ends the string: the brackets after it nest for real.
  const std::string after = humanoid_gltf(0, nullptr, ",\"x\":\"a\\\\\"," + std::string("\"extras\":") + nested_arrays(100));
  st = load_on_small_stack(after, "escaped_backslash.gltf");
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("limits::kMaxJsonDepth"), std::string::npos) << st.message();
}

TEST(GltfImportHostile, GlbChunkTableCheckedAgainstTheSize) {
  const std::string good = glb(humanoid_gltf(0));
  Model m = sentinel();
  ASSERT_TRUE(load_bytes(good, "good.glb", &m));
  // A second chunk whose length runs past the end.
  std::string bad = good;
  const uint32_t total = static_cast<uint32_t>(bad.size() + 12);
  bad += std::string("\xff\xff\x00\x00" "BIN\0" "abcd", 12);
  for (int k = 0; k < 4; ++k) bad[8 + k] = static_cast<char>(total >> (8 * k));
  m = sentinel();
  Status st = load_bytes(bad, "chunks.glb", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("chunk 1 at byte offset " + std::to_string(good.size())), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("runs past the end"), std::string::npos) << st.message();
  expect_untouched(m);
  // The first chunk not JSON.
  bad = good;
  std::memcpy(&bad[16], "BIN\0", 4);
  st = load_bytes(bad, "first.glb", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("byte offset 16"), std::string::npos) << st.message();
}

TEST(GltfImportHostile, CountsRefusedBeforeAllocation) {
  // More top-level nodes than kMaxGltfNodes: the pre-scan stops at the first one over.
  std::string json = R"({"asset":{"version":"2.0"},"nodes":[)";
  for (int i = 0; i <= limits::kMaxGltfNodes; ++i) json += i ? ",{}" : "{}";
  json += "]}";
  Model m = sentinel();
  Status st = load_bytes(json, "many.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("\"nodes\" has more than 65536 entries (limits::kMaxGltfNodes)"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("byte offset " + std::to_string(json.size() - 4)), std::string::npos) << st.message();
  // The key written with an escape gets past the scan, not past the count tinygltf returns.
  std::string escaped = json;
  escaped.replace(escaped.find("\"nodes\""), 7, "\"nod\\u0065s\"");
  st = load_bytes(escaped, "escaped.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("65537 nodes, more than the limit of 65536 (limits::kMaxGltfNodes)"), std::string::npos) << st.message();
  // Joints of one skin.
  std::string joints = R"({"asset":{"version":"2.0"},"nodes":[{"name":"a"}],"skins":[{"joints":[0)";
  for (int i = 0; i < limits::kMaxGltfJointsPerSkin; ++i) joints += ",0";
  joints += "]}]}";
  st = load_bytes(joints, "joints.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("skin 0: 4097 joints, more than the limit of 4096 (limits::kMaxGltfJointsPerSkin)"), std::string::npos)
      << st.message();
  expect_untouched(m);
}

TEST(GltfImportHostile, FileSizeCheckedBeforeReading) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "comocap_gltf_import_huge.glb";
  {
    std::ofstream f(path, std::ios::binary);
    f << "glTF";
  }
  std::filesystem::resize_file(path, limits::kMaxAvatarFileBytes + 1);  // sparse: nothing is written
  Model m = sentinel();
  const Status st = load_avatar(path.string(), &m);
  std::filesystem::remove(path);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find(path.string()), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("limits::kMaxAvatarFileBytes"), std::string::npos) << st.message();
  expect_untouched(m);
}

TEST(GltfImportHostile, LongParentChainLoads) {
  // 50,000 links above the humanoid, listed root-last. Quadratic walks took minutes here.
  const int links = 50000;
  Model m;
  const Status st = load_bytes(humanoid_gltf(links), "chain.gltf", &m);
  ASSERT_TRUE(st) << st.message();
  ASSERT_EQ(m.nodes.size(), size_t(links + kBoneNodes));
  EXPECT_EQ(m.nodes[0].parent, 1);
  EXPECT_EQ(m.nodes[links - 1].parent, -1);
  const std::vector<int> order = parent_first_order(m);
  ASSERT_EQ(order.size(), m.nodes.size());
  std::vector<char> placed(m.nodes.size(), 0);
  for (int i : order) {
    if (m.nodes[i].parent >= 0) {
      ASSERT_TRUE(placed[m.nodes[i].parent]) << i;
    }
    placed[i] = 1;
  }
  EXPECT_EQ(order.front(), links - 1);
  // The hips sit 50,000 x 0.00001 m above the chain's root, plus their own 1 m.
  const Matrix4dVector world = rest_world_matrices(m);
  EXPECT_NEAR(world[bone(m, HumanBone::Hips)](1, 3), 1.5, 1e-6);
  // Over the node limit: refused by it.
  Model over = sentinel();
  const Status st_over = load_bytes(humanoid_gltf(limits::kMaxGltfNodes), "long.gltf", &over);
  EXPECT_EQ(st_over.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st_over.message().find("limits::kMaxGltfNodes"), std::string::npos) << st_over.message();
  expect_untouched(over);
}

TEST(GltfImportHostile, CyclesAndSecondParentsNamed) {
  Model m = sentinel();
  Status st = load_bytes(R"({"asset":{"version":"2.0"},"nodes":[{"name":"a","children":[1]},{"name":"b","children":[2]},{"name":"c","children":[0]}]})",
                         "cycle.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("node 0 'a' is in a cycle"), std::string::npos) << st.message();
  st = load_bytes(R"({"asset":{"version":"2.0"},"nodes":[{"name":"a","children":[2]},{"name":"b","children":[2]},{"name":"c"}]})",
                  "two_parents.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("node 2 'c' has more than one parent"), std::string::npos) << st.message();
  expect_untouched(m);
}

std::string diagonal_matrix(double d) {
  char b[256];
  std::snprintf(b, sizeof b, "\"matrix\":[%.17g,0,0,0, 0,%.17g,0,0, 0,0,%.17g,0, 0,0.1,0,1]", d, d, d);
  return b;
}

TEST(GltfImportHostile, HugeMatricesRefusedNamingTheNode) {
  // Hips and spine each finite (1e200) in double, their product is not, and neither fits the
  // single precision the renderer and the skinning matrices use: refused at the hips.
  Model m = sentinel();
  Status st = load_bytes(humanoid_gltf(0, [](int i) { return i <= 1 ? diagonal_matrix(1e200) : "\"translation\":[0,0.1,0]"; }),
                         "huge.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("huge.gltf: node 0 'hips': rest local matrix is not finite"), std::string::npos) << st.message();
  // Entries at DBL_MAX in one node.
  st = load_bytes(humanoid_gltf(0, [](int i) { return i == 0 ? diagonal_matrix(DBL_MAX) : "\"translation\":[0,0.1,0]"; }),
                  "dblmax.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("node 0 'hips'"), std::string::npos) << st.message();
  // Finite in double (1e40 at link1), not in single precision.
  st = load_bytes(humanoid_gltf(3, [](int i) { return i < 3 ? "\"scale\":[1e20,1e20,1e20]" : "\"translation\":[0,0.1,0]"; }),
                  "float.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("node 1 'link1': rest world matrix is not finite"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("single precision"), std::string::npos) << st.message();
  expect_untouched(m);
}

TEST(GltfImportHostile, ZeroScaleChainsRefusedNamingTheNode) {
  // Every link of the chain above the humanoid scaled to nothing: refused at the chain's root.
  Model m = sentinel();
  Status st = load_bytes(humanoid_gltf(20, [](int i) { return i < 20 ? "\"scale\":[0,0,0]" : "\"translation\":[0,0.1,0]"; }),
                         "zero_chain.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("node 19 'link19': a humanoid bone or its ancestor has a zero"), std::string::npos) << st.message();
  // A zero scale on one bone (the spine); one so small that the renderer's column norm (a sum of
  // squares in single precision) underflows; a flattening one (a singular world matrix).
  st = load_bytes(humanoid_gltf(0, [](int i) { return i == 1 ? "\"scale\":[1,0,1]" : "\"translation\":[0,0.1,0]"; }),
                  "zero_spine.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("node 1 'spine'"), std::string::npos) << st.message();
  st = load_bytes(humanoid_gltf(0, [](int i) { return i == 5 ? "\"scale\":[1e-30,1,1]" : "\"translation\":[0,0.1,0]"; }),
                  "tiny_hand.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("node 5 'hand.L': a humanoid bone or its ancestor has a zero (or vanishing) scale"), std::string::npos)
      << st.message();
  st = load_bytes(humanoid_gltf(0, [](int i) { return i == 0 ? "\"scale\":[1,1e-12,1]" : "\"translation\":[0,0.1,0]"; }),
                  "flat_hips.gltf", &m);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_AVATAR_LOAD);
  EXPECT_NE(st.message().find("node 0 'hips': a humanoid bone or its ancestor has a singular"), std::string::npos) << st.message();
  expect_untouched(m);
  // A zero-scaled leaf that is no bone's ancestor (a hidden part) still loads.
  Model ok;
  st = load_bytes(humanoid_gltf(0, nullptr, "", true), "hidden_leaf.gltf", &ok);
  EXPECT_TRUE(st) << st.message();
}

// Inputs the fuzzers kept (tests/fuzz/corpus/avatar/ and .../gltf_structure/): each must load or
// fail cleanly.
TEST(GltfImportBadInput, FuzzCorpusReplays) {
  int replayed = 0;
  for (const char* name : {"avatar", "gltf_structure"}) {
    const std::filesystem::path corpus = std::filesystem::path(COMOCAP_SOURCE_DIR) / "tests/fuzz/corpus" / name;
    ASSERT_TRUE(std::filesystem::is_directory(corpus)) << corpus;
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
  }
  EXPECT_GT(replayed, 0);
}

}  // namespace
}  // namespace comocap::avatar
