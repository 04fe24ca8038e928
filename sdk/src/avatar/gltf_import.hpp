// glTF 2.0 / VRM importer: the only module that sees tinygltf. Fills avatar::Model (nodes, skins,
// meshes, materials with decoded RGBA8 textures) and its humanoid map, from, in order of priority:
//   1. a JSON bone map {"humanoid": {"hips": "node name", ...}} given by the user (overrides),
//   2. the VRM 0.x `VRM` or VRM 1.0 `VRMC_vrm` extension,
//   3. common naming conventions (Unreal/Mesh2Motion, Mixamo, CMU/BVH, Blender/Rigify).
// Every failure names the file and the problem and leaves *out untouched.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "avatar/model.hpp"
#include "core/status.hpp"

namespace comocap::avatar {

// The VRM 1.0 name of a bone ("leftUpperArm"), or nullptr for Count.
const char* human_bone_name(HumanBone bone);
// false for a name that is not one of Model's humanoid bones.
bool human_bone_from_name(const std::string& name, HumanBone* out);
// The bones every avatar must map (VRM 1.0's required set).
bool human_bone_required(HumanBone bone);

struct ImportOptions {
  std::string bone_map_path;  // empty: none
  std::string bone_map_json;  // used when bone_map_path is empty and this is not
};

// Loads .glb/.vrm (binary) or .gltf (JSON) from a file.
Status load_avatar(const std::string& path, Model* out);
Status load_avatar(const std::string& path, const ImportOptions& options, Model* out);
// The same from memory (binary glTF, or JSON glTF whose buffers are embedded); `name` is used in
// messages. This is what the fuzzer drives.
Status load_avatar_from_memory(const uint8_t* data, size_t size, const std::string& name,
                               const ImportOptions& options, Model* out);

// The checks made on the raw bytes before tinygltf (whose JSON parser recurses) sees them: the
// size (limits::kMaxAvatarFileBytes), for binary glTF the header and the chunk table against the
// byte count, then an iterative scan of the JSON (the .gltf text or the GLB's JSON chunk) for its
// size (kMaxGltfJsonBytes), its nesting (kMaxJsonDepth; brackets inside strings do not count) and
// the entries of its top-level arrays (kMaxGltfNodes, kMaxGltfMeshes, kMaxGltfSkins,
// kMaxGltfAccessors, kMaxGltfArrayEntries). COMOCAP_ERROR_AVATAR_LOAD naming `name`, the byte
// offset and the limit. load_avatar* call it first; anything else that hands glTF bytes to a JSON
// parser must call it too.
Status check_gltf_bytes(const uint8_t* data, size_t size, const std::string& name);

// The nesting scan alone, for other JSON parsed by a recursive parser (bone maps): `offset` is
// added to the byte offsets in messages, `code` is the result code of a refusal.
Status check_json_nesting(const char* text, size_t size, size_t offset, const std::string& name, comocap_result code);

// Applies a JSON bone map to an already loaded model (overriding its map), then checks the
// required bones. On error the model is unchanged.
Status apply_bone_map(const std::string& json_text, const std::string& source, Model* model);

}  // namespace comocap::avatar
