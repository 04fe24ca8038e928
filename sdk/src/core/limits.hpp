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
inline constexpr size_t kMaxAvatarFileBytes = size_t(512) << 20;
inline constexpr int kMaxJsonDepth = 64;                   // nesting of arrays and objects
inline constexpr int kMaxGltfNodes = 65536;


// ---- motion files (BVH) and trajectories (CSV) -------------------------------------------------
inline constexpr size_t kMaxMotionFileBytes = size_t(1) << 30;  // a BVH, trajectory CSV or placement/layout JSON
inline constexpr int kMaxBvhJoints = 4096;                  // joints of one hierarchy, end sites included
inline constexpr long kMaxBvhFrames = 1000000;              // "Frames:" (2.3 h at 120 Hz)
inline constexpr uint64_t kMaxBvhValues = uint64_t(1) << 27;  // frames x channels (1 GiB of doubles)
inline constexpr double kMinBvhFrameTime = 1e-6;            // s, "Frame Time:"
inline constexpr double kMaxBvhFrameTime = 60.0;            // s
inline constexpr uint64_t kMaxMotionSamples = uint64_t(1) << 24;  // per person: samples x (joints + points)
inline constexpr size_t kMaxTrajectoryRows = size_t(1) << 25;      // sample rows of one trajectory CSV
inline constexpr int kMaxJsonDepthSim = 32;                 // nesting of a placement or layout JSON
inline constexpr uint64_t kMaxScenarioCycles = 1000000000;  // duration x rate (fits the C API's uint32 count)


}  // namespace comocap::limits
