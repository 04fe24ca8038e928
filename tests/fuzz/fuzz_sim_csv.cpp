// libFuzzer: the simulator's trajectory CSV parser must refuse malformed text, never crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "motion/motion.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  comocap::sim::MotionSet m;
  if (comocap::sim::parse_trajectory_csv(text, "fuzz", &m).is_ok()) {
    for (size_t u = 0; u < m.users.size(); ++u) m.point_at(static_cast<int>(u), 0, 0.5 * m.duration());
  }
  return 0;
}
