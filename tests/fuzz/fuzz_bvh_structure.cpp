// libFuzzer, structure-aware: the bytes are a program for BvhGenerator (bvh_generator.hpp), which
// builds a BVH from them - deep nesting and thousands of siblings from a few bytes, duplicate
// names, absurd declared frame counts, odd channel lists, numbers at the edges. The parser must
// refuse or accept every one without crashing, within its limits, and what it accepts must be
// consistent. The corpus (tests/fuzz/corpus/bvh_structure/) is replayed by tests/motion/bvh_test.cpp.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "bvh_generator.hpp"
#include "core/limits.hpp"
#include "motion/bvh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text = comocap::fuzz::bvh_from_bytes(data, size);
  comocap::sim::BvhClip clip;
  const comocap::Status s = comocap::sim::parse_bvh(text, "gen", 1.0, &clip);
  if (!s.is_ok()) {
    if (s.message().rfind("gen", 0) != 0) std::abort();  // every refusal names its origin
    return 0;
  }
  if (clip.joints.empty() || clip.joints.size() > static_cast<size_t>(comocap::limits::kMaxBvhJoints)) std::abort();
  if (clip.frames < 0 || clip.frames > comocap::limits::kMaxBvhFrames) std::abort();
  if (clip.motion.size() != static_cast<size_t>(clip.frames) * static_cast<size_t>(clip.channel_count)) std::abort();
  int channels = 0;
  for (size_t i = 0; i < clip.joints.size(); ++i) {
    const auto& j = clip.joints[i];
    if (j.parent >= static_cast<int>(i) || (i > 0 && j.parent < 0)) std::abort();  // parents first
    if (j.channel_offset != channels) std::abort();
    channels += static_cast<int>(j.channels.size());
  }
  if (channels != clip.channel_count) std::abort();
  std::vector<Eigen::Vector3d> p;
  clip.world_positions(clip.frames > 0 ? clip.frames - 1 : 0, &p);
  if (p.size() != clip.joints.size()) std::abort();
  return 0;
}
