#include "lab/handshake.hpp"

namespace comocap::lab {

Status cmu_handshake_motion(const std::string& dir, const sim::Placement& placement, double contact_m,
                            sim::MotionSet* out) {
  COMOCAP_RETURN_IF_ERROR(sim::motion_from_bvh_pair(dir + "/18_01.bvh", dir + "/19_01.bvh", sim::kCmuUnitM, placement, out));
  return sim::align_pair(out, "right_wrist", contact_m);
}

}  // namespace comocap::lab
