#include "retarget/bvh_reference.hpp"

namespace comocap::retarget {
namespace {

// CMU BVH joint for each canonical joint. The CMU hierarchy has extra zero-length joints
// (LHipJoint, LowerBack, Neck, ...); the canonical joint is the one that starts its bone.
const char* const kCmuNames[kJointCount] = {
    "Hips", "Spine", "Spine1", "Neck", "Head",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand",
    "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase",
    "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase"};

}  // namespace

const char* cmu_joint_name(int joint) { return (joint >= 0 && joint < kJointCount) ? kCmuNames[joint] : nullptr; }

int joint_from_cmu_name(const std::string& name) {
  for (int j = 0; j < kJointCount; ++j)
    if (name == kCmuNames[j]) return j;
  return -1;
}

Status sites_from_placement(const sim::Placement& placement, std::vector<Site>* out, double offset_sigma) {
  std::vector<Site> sites;
  for (const auto& ps : placement.sites) {
    Site site;
    site.name = ps.name;
    site.joint = joint_from_cmu_name(ps.joint);
    site.offset = ps.offset;
    site.offset_sigma = offset_sigma;
    if (site.joint < 0)
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, placement.origin + ": site '" + ps.name + "' is on joint '" + ps.joint +
                                                        "', which is not one of the humanoid joints");
    sites.push_back(site);
  }
  *out = std::move(sites);
  return Status::ok();
}

Status BvhReference::create(const sim::BvhClip& clip, BvhReference* out) {
  BvhReference r;
  r.clip_ = &clip;
  for (int j = 0; j < kJointCount; ++j) {
    r.bvh_joint_[j] = clip.joint_index(kCmuNames[j]);
    if (r.bvh_joint_[j] < 0)
      return Status(COMOCAP_ERROR_BONE_UNMAPPED, std::string("BVH clip has no joint '") + kCmuNames[j] + "' for '" +
                                                     joint_info(j).name + "'");
  }
  if (clip.frames < 1) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "BVH clip has no frames");
  *out = std::move(r);
  return Status::ok();
}

Shape BvhReference::rest_shape() const {
  // Rest positions: offsets summed down the hierarchy (rotations zero).
  std::vector<Vec3> rest(clip_->joints.size(), Vec3::Zero());
  for (size_t i = 0; i < clip_->joints.size(); ++i) {
    const sim::BvhJoint& j = clip_->joints[i];
    rest[i] = (j.parent >= 0 ? rest[j.parent] : Vec3::Zero()) + j.offset * clip_->unit_m;
  }
  Shape s;
  for (int j = 1; j < kJointCount; ++j) s.bone[j] = rest[bvh_joint_[j]] - rest[bvh_joint_[joint_info(j).parent]];
  return s;
}

void BvhReference::transforms(int frame) {
  if (frame == scratch_frame_ && !scratch_.empty()) return;
  clip_->world_transforms(frame, &scratch_);
  scratch_frame_ = frame;
}

void BvhReference::joint_positions(int frame, std::array<Vec3, kJointCount>* out) {
  transforms(frame);
  for (int j = 0; j < kJointCount; ++j) (*out)[j] = scratch_[bvh_joint_[j]].translation();
}

void BvhReference::site_positions(int frame, const std::vector<Site>& sites, std::vector<Vec3>* out) {
  transforms(frame);
  out->resize(sites.size());
  for (size_t i = 0; i < sites.size(); ++i) (*out)[i] = scratch_[bvh_joint_[sites[i].joint]] * sites[i].offset;
}

Quat BvhReference::joint_rotation(int frame, int joint) {
  transforms(frame);
  return Quat(scratch_[bvh_joint_[joint]].rotation());
}

}  // namespace comocap::retarget
