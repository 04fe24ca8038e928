#include "retarget/skeleton.hpp"

#include "motion/placement.hpp"
#include "retarget/bvh_reference.hpp"

#include <cmath>

namespace comocap::retarget {
namespace {

using HB = avatar::HumanBone;
constexpr double kPi = 3.14159265358979323846;

// Limits are soft (see person_solver.cpp); hinge flexion ranges are [-0.1, limit].
const JointInfo kJoints[kJointCount] = {
    {"hips", -1, HB::Hips, kSpine, kHips, kPi, -1, 1, 0},
    {"spine", kHips, HB::Spine, kChest, kSpine, 0.7, -1, 1, 0.15},
    {"chest", kSpine, HB::Chest, kNeck, kChest, 0.6, -1, 1, 0.15},
    {"neck", kChest, HB::Neck, kHead, kNeck, 0.8, -1, 1, 0.3},
    {"head", kNeck, HB::Head, -1, kHead, 0.8, -1, 1, 0.8},
    {"leftShoulder", kChest, HB::LeftShoulder, kLeftUpperArm, kRightShoulder, 0.5, -1, 1, 0.15},
    {"leftUpperArm", kLeftShoulder, HB::LeftUpperArm, kLeftLowerArm, kRightUpperArm, kPi, -1, 1, 1.2},
    {"leftLowerArm", kLeftUpperArm, HB::LeftLowerArm, kLeftHand, kRightLowerArm, 2.6, 1, -1, 1.2},
    {"leftHand", kLeftLowerArm, HB::LeftHand, -1, kRightHand, 1.4, -1, 1, 0.1},
    {"rightShoulder", kChest, HB::RightShoulder, kRightUpperArm, kLeftShoulder, 0.5, -1, 1, 0.15},
    {"rightUpperArm", kRightShoulder, HB::RightUpperArm, kRightLowerArm, kLeftUpperArm, kPi, -1, 1, 1.2},
    {"rightLowerArm", kRightUpperArm, HB::RightLowerArm, kRightHand, kLeftLowerArm, 2.6, 1, 1, 1.2},
    {"rightHand", kRightLowerArm, HB::RightHand, -1, kLeftHand, 1.4, -1, 1, 0.1},
    {"leftUpperLeg", kHips, HB::LeftUpperLeg, kLeftLowerLeg, kRightUpperLeg, 2.4, -1, 1, 0.6},
    {"leftLowerLeg", kLeftUpperLeg, HB::LeftLowerLeg, kLeftFoot, kRightLowerLeg, 2.6, 0, 1, 1.0},
    {"leftFoot", kLeftLowerLeg, HB::LeftFoot, kLeftToes, kRightFoot, 1.0, -1, 1, 0.1},
    {"leftToes", kLeftFoot, HB::LeftToes, -1, kRightToes, 0.8, -1, 1, 0.2},
    {"rightUpperLeg", kHips, HB::RightUpperLeg, kRightLowerLeg, kLeftUpperLeg, 2.4, -1, 1, 0.6},
    {"rightLowerLeg", kRightUpperLeg, HB::RightLowerLeg, kRightFoot, kLeftLowerLeg, 2.6, 0, 1, 1.0},
    {"rightFoot", kRightLowerLeg, HB::RightFoot, kRightToes, kLeftFoot, 1.0, -1, 1, 0.1},
    {"rightToes", kRightFoot, HB::RightToes, -1, kLeftToes, 0.8, -1, 1, 0.2},
};

}  // namespace

const JointInfo& joint_info(int joint) { return kJoints[joint]; }

bool is_mpjpe_joint(int joint) {
  return joint != kLeftShoulder && joint != kRightShoulder && joint != kLeftToes && joint != kRightToes;
}

int joint_for_bone(avatar::HumanBone bone) {
  for (int j = 0; j < kJointCount; ++j)
    if (kJoints[j].bone == bone) return j;
  return -1;
}

Shape template_shape(double height_m) {
  // A 1.75 m adult in the joint conventions of common optical mocap skeletons (the CMU/BVH
  // hierarchy): the clavicles and the neck start at the top of the chest, the hips joint sits
  // above and behind the hip joint centres. Segment lengths follow anthropometric proportions.
  const double s = height_m / 1.75;
  Shape shape;
  auto set = [&](int j, double x, double y, double z) { shape.bone[j] = s * Vec3(x, y, z); };
  set(kSpine, 0, 0.125, -0.01);
  set(kChest, 0, 0.125, 0);
  set(kNeck, 0, 0, 0);
  set(kHead, 0, 0.175, 0);
  set(kLeftShoulder, 0, 0, 0);
  set(kLeftUpperArm, 0.19, 0.04, -0.03);
  set(kLeftLowerArm, 0.29, 0, 0);
  set(kLeftHand, 0.24, 0, 0);
  set(kLeftUpperLeg, 0.08, -0.10, 0.05);
  set(kLeftLowerLeg, 0, -0.42, 0);
  set(kLeftFoot, 0, -0.41, 0);
  set(kLeftToes, 0, -0.04, 0.12);
  for (int j : {kLeftShoulder, kLeftUpperArm, kLeftLowerArm, kLeftHand, kLeftUpperLeg, kLeftLowerLeg, kLeftFoot, kLeftToes}) {
    const int m = kJoints[j].mirror;
    shape.bone[m] = Vec3(-shape.bone[j].x(), shape.bone[j].y(), shape.bone[j].z());
  }
  return shape;
}

double rest_hip_height(const Shape& shape) {
  // Hips down to the ankle, plus the ankle's height above the sole (about the toes' drop).
  const double left = -(shape.bone[kLeftUpperLeg].y() + shape.bone[kLeftLowerLeg].y() + shape.bone[kLeftFoot].y() + shape.bone[kLeftToes].y());
  const double right = -(shape.bone[kRightUpperLeg].y() + shape.bone[kRightLowerLeg].y() + shape.bone[kRightFoot].y() + shape.bone[kRightToes].y());
  return 0.5 * (left + right);
}

std::vector<Site> default_sites() {
  std::vector<Site> sites;
  const Status st = sites_from_placement(sim::default_placement(), &sites);
  (void)st;  // the built-in placement names CMU joints only (tested)
  return sites;
}

std::vector<Site> joint_centred_sites() {
  // Limb transceivers sit over the joint centres (a strap on the wrist, elbow, knee, ankle and the
  // top of the shoulder); the head tag on the crown, the chest tag on the sternum, the pelvis tag
  // on the sacrum. Offsets are refined by calibration within offset_sigma.
  return {
      {"head", kHead, Vec3(0, 0.10, 0), 0.005},
      {"chest", kChest, Vec3(0, 0.0, 0.08), 0.005},
      {"pelvis", kHips, Vec3(0, 0.0, -0.08), 0.005},
      {"left_shoulder", kLeftUpperArm, Vec3(0, 0.0, 0), 0.005},
      {"right_shoulder", kRightUpperArm, Vec3(0, 0.0, 0), 0.005},
      {"left_elbow", kLeftLowerArm, Vec3(0, 0, 0), 0.005},
      {"right_elbow", kRightLowerArm, Vec3(0, 0, 0), 0.005},
      {"left_wrist", kLeftHand, Vec3(0, 0, 0), 0.005},
      {"right_wrist", kRightHand, Vec3(0, 0, 0), 0.005},
      {"left_knee", kLeftLowerLeg, Vec3(0, 0, 0), 0.005},
      {"right_knee", kRightLowerLeg, Vec3(0, 0, 0), 0.005},
      {"left_ankle", kLeftFoot, Vec3(0, 0, 0), 0.005},
      {"right_ankle", kRightFoot, Vec3(0, 0, 0), 0.005},
  };
}

int site_index(const std::vector<Site>& sites, const std::string& name) {
  for (size_t i = 0; i < sites.size(); ++i)
    if (sites[i].name == name) return static_cast<int>(i);
  return -1;
}

void forward_kinematics(const Shape& shape, const Pose& pose, WorldPose* out) {
  out->rotation[kHips] = pose.local[kHips];
  out->position[kHips] = pose.root;
  for (int j = 1; j < kJointCount; ++j) {
    const int p = kJoints[j].parent;
    out->rotation[j] = out->rotation[p] * pose.local[j];
    out->position[j] = out->position[p] + out->rotation[p] * shape.bone[j];
  }
}

Vec3 log_map(const Quat& q_in) {
  Quat q = q_in;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Vec3 v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;
  const double angle = 2.0 * std::atan2(s, q.w());
  return v * (angle / s);
}

Quat exp_map(const Vec3& v) {
  const double angle = v.norm();
  if (angle < 1e-12) return Quat(1, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  const double h = 0.5 * angle;
  const Vec3 axis = v / angle;
  const double s = std::sin(h);
  return Quat(std::cos(h), axis.x() * s, axis.y() * s, axis.z() * s);
}

}  // namespace comocap::retarget
