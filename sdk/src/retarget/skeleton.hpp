// The tracked person's skeleton: a fixed humanoid joint tree (the VRM humanoid bones without
// upperChest), its shape (one rest bone vector per joint) and the transceiver sites on it.
//
// Conventions: room frame, metres, Y up. The rest pose is a T-pose facing +Z with the person's left
// along +X (as glTF and the CMU BVH files), and every joint frame is aligned with the room axes at
// rest, so a joint's world rotation is its rotation away from the T-pose.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "avatar/model.hpp"
#include "core/types.hpp"

namespace comocap::retarget {

using Quat = Eigen::Quaterniond;

enum Joint : int {
  kHips, kSpine, kChest, kNeck, kHead,
  kLeftShoulder, kLeftUpperArm, kLeftLowerArm, kLeftHand,
  kRightShoulder, kRightUpperArm, kRightLowerArm, kRightHand,
  kLeftUpperLeg, kLeftLowerLeg, kLeftFoot, kLeftToes,
  kRightUpperLeg, kRightLowerLeg, kRightFoot, kRightToes,
  kJointCount
};

struct JointInfo {
  const char* name;          // VRM humanoid name
  int parent;                // -1 for the hips; parents come first
  avatar::HumanBone bone;    // the avatar bone it drives
  int child;                 // the joint whose bone vector gives this joint's direction, -1: none
  int mirror;                // the other side's joint (itself on the midline)
  double limit_rad;          // soft bound on the local rotation angle (hinges: on the flexion)
  int hinge_axis;            // -1: ball joint; 0/1/2: flexion about local x/y/z
  double hinge_sign;         // flexion is +angle (1) or -angle (-1) about that axis
  double rest_sigma;         // rad: how far it usually turns from the T-pose; 0 = solver default
};
const JointInfo& joint_info(int joint);
// The 17 joints of the standard MPJPE set (Human3.6M style): all but the clavicles and the toes,
// which no body transceiver observes and whose placement is a matter of convention.
bool is_mpjpe_joint(int joint);
// Joint for a VRM humanoid bone, or -1 (upperChest).
int joint_for_bone(avatar::HumanBone bone);

// Shape: bone[j] is joint j's rest offset from its parent (parent frame = room axes at rest).
struct Shape {
  std::array<Vec3, kJointCount> bone;
  Shape() { for (auto& b : bone) b.setZero(); }
};
// A generic adult T-pose of the given standing height (head top), feet on y = 0.
Shape template_shape(double height_m);
// Hips height above the feet at rest (the legs' vertical extent).
double rest_hip_height(const Shape& shape);

// A transceiver's place on the body: on `joint`'s frame at `offset` (rest frame, metres).
struct Site {
  std::string name;
  int joint = kHips;
  Vec3 offset = Vec3::Zero();
  double offset_sigma = 0.02;  // prior on the offset, refined by calibration
};
// The 13 default sites: the simulator's placement of the paper's Figure 2 (sim::default_placement:
// head, chest, pelvis, shoulders, elbows, wrists, knees, ankles, each on the body surface).
std::vector<Site> default_sites();
// The same 13 with the limb transceivers over the joint centres (a reference placement: every
// instrumented joint's position is then observed directly).
std::vector<Site> joint_centred_sites();
// The index of a site by name in `sites`, or -1.
int site_index(const std::vector<Site>& sites, const std::string& name);

// A pose: root (hips) position and every joint's local rotation (its parent frame).
struct Pose {
  Vec3 root = Vec3::Zero();
  std::array<Quat, kJointCount> local;
  Pose() { for (auto& q : local) q.setIdentity(); }
};

// World rotations and positions of every joint.
struct WorldPose {
  std::array<Quat, kJointCount> rotation;
  std::array<Vec3, kJointCount> position;
};
void forward_kinematics(const Shape& shape, const Pose& pose, WorldPose* out);
inline Vec3 site_position(const Site& s, const WorldPose& w) { return w.position[s.joint] + w.rotation[s.joint] * s.offset; }

// The rotation vector (axis * angle, |angle| <= pi) of a unit quaternion.
Vec3 log_map(const Quat& q);
Quat exp_map(const Vec3& v);

}  // namespace comocap::retarget
