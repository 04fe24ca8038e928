// Ground truth from a BVH clip (CMU naming) in the person solver's terms: which BVH joint each
// canonical joint is, the clip's joint positions per frame, the exact rest shape, and where a set
// of sites would be (each on its canonical joint's BVH frame at its offset). Used by tests and the
// retarget benchmark.
#pragma once

#include <array>
#include <vector>

#include "core/status.hpp"
#include "motion/bvh.hpp"
#include "motion/placement.hpp"
#include "retarget/skeleton.hpp"

namespace comocap::retarget {

// The CMU BVH joint name of a canonical joint, and the canonical joint of a CMU name (-1: none).
const char* cmu_joint_name(int joint);
int joint_from_cmu_name(const std::string& name);

// Sites from a simulator placement (CMU joint names), with the given offset prior. Errors name the
// placement's origin and the joint that is not a humanoid joint.
Status sites_from_placement(const sim::Placement& placement, std::vector<Site>* out, double offset_sigma = 0.005);

class BvhReference {
 public:
  static Status create(const sim::BvhClip& clip, BvhReference* out);

  int bvh_joint(int joint) const { return bvh_joint_[joint]; }
  // The skeleton at the clip's rest (all rotations zero, which is a T-pose in the CMU files).
  Shape rest_shape() const;
  // Per frame (no allocation after the first call).
  void joint_positions(int frame, std::array<Vec3, kJointCount>* out);
  void site_positions(int frame, const std::vector<Site>& sites, std::vector<Vec3>* out);
  // World rotation of a canonical joint's BVH frame (room axes at rest).
  Quat joint_rotation(int frame, int joint);

 private:
  const sim::BvhClip* clip_ = nullptr;
  std::array<int, kJointCount> bvh_joint_{};
  std::vector<Eigen::Isometry3d> scratch_;
  int scratch_frame_ = -1;
  void transforms(int frame);
};

}  // namespace comocap::retarget
