// The SDK's limits on what it accepts from outside (files, datagrams, API calls): one place, so
// that every size read from input is checked against a stated number before anything is
// allocated. docs/limits.md lists each with the result code it gives when exceeded; keep the two
// in step.
#pragma once

#include <cstddef>
#include <cstdint>

namespace comocap::limits {

// ---- rigs and trackers (core, filter) ---------------------------------------------------------
inline constexpr uint32_t kMaxUsers = 4096;                // users in one rig
inline constexpr uint32_t kMaxTransceiversPerUser = 256;   // body transceivers of one user
inline constexpr uint32_t kMaxTransceivers = 65536;        // every transceiver of a rig
inline constexpr size_t kMaxRigFileBytes = size_t(64) << 20;


// ---- avatars (glTF 2.0 / VRM) -----------------------------------------------------------------
inline constexpr size_t kMaxAvatarFileBytes = size_t(512) << 20;  // .glb/.vrm/.gltf, and each external buffer/image
inline constexpr size_t kMaxGltfJsonBytes = size_t(64) << 20;     // the JSON (.gltf, or the JSON chunk of a .glb)
inline constexpr int kMaxJsonDepth = 64;                   // nesting of arrays and objects (glTF JSON, bone maps)
inline constexpr int kMaxGltfNodes = 65536;
inline constexpr int kMaxGltfMeshes = 16384;
inline constexpr int kMaxGltfSkins = 1024;
inline constexpr int kMaxGltfJointsPerSkin = 4096;
inline constexpr int kMaxGltfAccessors = 262144;
inline constexpr int kMaxGltfArrayEntries = 65536;         // any other top-level array (materials, images, ...)
inline constexpr size_t kMaxAccessorElements = size_t(1) << 24;  // elements of one accessor
inline constexpr size_t kMaxBoneMapBytes = size_t(1) << 20;     // a JSON bone map


// ---- motion files (BVH) and trajectories (CSV) -------------------------------------------------
inline constexpr size_t kMaxMotionFileBytes = size_t(1) << 30;
inline constexpr int kMaxBvhJoints = 4096;


}  // namespace comocap::limits
