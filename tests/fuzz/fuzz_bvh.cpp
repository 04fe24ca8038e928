// libFuzzer: the BVH parser must refuse any malformed text with an error, never crash, and give
// forward kinematics on whatever it accepts.
#include <cstddef>
#include <cstdint>
#include <string>

#include "motion/bvh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  comocap::sim::BvhClip clip;
  if (comocap::sim::parse_bvh(text, "fuzz", 1.0, &clip).is_ok() && clip.frames > 0) {
    std::vector<Eigen::Vector3d> p;
    clip.world_positions(clip.frames - 1, &p);
  }
  return 0;
}
