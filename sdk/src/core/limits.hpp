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
// The tracker refuses at creation what it could not hold (COMOCAP_ERROR_OUT_OF_MEMORY):
// the dense covariance of joint and of the aggregate structure, 6N x 6N doubles for N body
// transceivers (1024: 302 MB, and each scalar update touches all of it);
inline constexpr uint32_t kMaxDenseBodyTransceivers = 1024;
// everything a tracker allocates, estimated from the rig and the config before allocating
// (1,000 users x 13 transceivers in the decoupled structure take about 130 MB).
inline constexpr size_t kMaxTrackerBytes = size_t(2) << 30;
// Decoupled comocap: reference-term workspaces per worker thread, one per reference user a
// user's ranges of one step reach (13 transceivers: 36 KB each). Past this many distinct
// references in a step, that user's references are taken in batches of this many (same result,
// its inter-user ranges linearised once more per batch).
inline constexpr uint32_t kReferenceWorkspaces = 16;
// Initialisation: per uninitialised body transceiver, the latest range to at most this many
// known transceivers (the lowest rig indices heard within the window; multilateration uses 64).
inline constexpr uint32_t kInitialisationRanges = 64;


// ---- avatars (glTF 2.0 / VRM) -----------------------------------------------------------------
inline constexpr size_t kMaxAvatarFileBytes = size_t(512) << 20;  // .glb/.vrm/.gltf, and each external buffer/image
inline constexpr size_t kMaxGltfJsonBytes = size_t(64) << 20;     // the JSON (.gltf, or the JSON chunk of a .glb)
inline constexpr int kMaxJsonDepth = 64;  // nesting of arrays and objects (glTF JSON, bone maps, rigs, placements, layouts)
inline constexpr int kMaxGltfNodes = 65536;
inline constexpr int kMaxGltfMeshes = 16384;
inline constexpr int kMaxGltfSkins = 1024;
inline constexpr int kMaxGltfJointsPerSkin = 4096;
inline constexpr int kMaxGltfAccessors = 262144;
inline constexpr int kMaxGltfArrayEntries = 65536;         // any other top-level array (materials, images, ...)
inline constexpr size_t kMaxAccessorElements = size_t(1) << 24;  // elements of one accessor
inline constexpr size_t kMaxBoneMapBytes = size_t(1) << 20;     // a JSON bone map


// ---- transceiver I/O (recordings; datagram and chunk sizes are in io/wire.hpp) -----------------
// A recording is read whole (replay, file:// sources): one that large takes about twice its size
// in memory while it is decoded. About 12 minutes of two people at 120 Hz (429 ranges a frame).
inline constexpr size_t kMaxRecordingFileBytes = size_t(1) << 30;


// ---- motion files (BVH) and trajectories (CSV) -------------------------------------------------
inline constexpr size_t kMaxMotionFileBytes = size_t(1) << 30;  // a BVH, trajectory CSV or placement/layout JSON
inline constexpr int kMaxBvhJoints = 4096;                  // joints of one hierarchy, end sites included
inline constexpr long kMaxBvhFrames = 1000000;              // "Frames:" (2.3 h at 120 Hz)
inline constexpr uint64_t kMaxBvhValues = uint64_t(1) << 27;  // frames x channels (1 GiB of doubles)
inline constexpr double kMinBvhFrameTime = 1e-6;            // s, "Frame Time:"
inline constexpr double kMaxBvhFrameTime = 60.0;            // s
inline constexpr uint64_t kMaxMotionSamples = uint64_t(1) << 24;  // per person: samples x (joints + points)
inline constexpr size_t kMaxTrajectoryRows = size_t(1) << 25;      // sample rows of one trajectory CSV
inline constexpr uint64_t kMaxScenarioCycles = 1000000000;  // duration x rate (fits the C API's uint32 count)


// ---- handles (the C API) -----------------------------------------------------------------------
// Handles live at once in one copy of the library (libcomocap, libcomocap_render and the engine
// plugin each have their own table): past it a create call gives COMOCAP_ERROR_OUT_OF_MEMORY.
// The table (core/handles.hpp) is static storage of 24 bytes a slot, mapped as it is used.
inline constexpr uint32_t kMaxLiveHandles = 65536;


}  // namespace comocap::limits
