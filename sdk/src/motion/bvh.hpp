// BVH (Biovision hierarchy) motion files: skeleton, channels and frames, and forward kinematics.
//
// Rotation order per joint follows its channel list: "Zrotation Yrotation Xrotation" gives
// R = Rz * Ry * Rx (the CMU convention). Position channels add to the joint's offset. Output is
// in metres (unit_m per file unit), Y up, as the file's own axes.
// The CMU conversions' frame 0 is a T-pose added by the converter, not part of the capture.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace comocap::sim {

enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

struct BvhJoint {
  std::string name;  // end sites: the parent's name + "_end"
  int parent = -1;   // index into BvhClip::joints; parents come before children
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // file units
  std::vector<BvhChannel> channels;
  int channel_offset = 0;  // first column of this joint's channels in a motion row
  bool end_site = false;
};

struct BvhClip {
  std::vector<BvhJoint> joints;
  int frames = 0;
  double frame_time = 0;
  std::vector<double> motion;  // frames x total channels, row-major, raw file units / degrees
  double unit_m = 1.0;         // metres per file unit
  int channel_count = 0;       // total channels per frame

  int joint_index(const std::string& name) const;  // -1 if absent
  // Per joint, metres, Y up. `out` is resized once to joints.size(); no allocation afterwards.
  void world_transforms(int frame, std::vector<Eigen::Isometry3d>* out) const;
  void world_positions(int frame, std::vector<Eigen::Vector3d>* out) const;
};

// Loads a BVH file. Errors (file, line and problem in the message): FILE_IO, PARSE (unknown
// keyword or channel, a non-numeric value, a frame with the wrong number of values, more frames
// than "Frames:" says), TRUNCATED (the file ends inside the hierarchy or before the last frame).
// `out` is untouched on error.
Status load_bvh(const std::string& path, double unit_m, BvhClip* out);
// The same from text already in memory; `origin` names it in errors.
Status parse_bvh(const std::string& text, const std::string& origin, double unit_m, BvhClip* out);

inline constexpr double kCmuUnitM = 0.0254 / 0.45;  // 1 unit = (1/0.45) inch

}  // namespace comocap::sim
