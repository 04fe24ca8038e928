// The CMU handshake the benchmarks, `comocap render --scenario handshake` and the scenario's
// allocation test start from: subjects 18 and 19 of the CMU set (<dir>/18_01.bvh and
// <dir>/19_01.bvh, sim::kCmuUnitM) wearing `placement`, the second shifted so that the closest
// distance between their right wrists is `contact_m` (sim::align_pair). `comocap bench paper` and
// `bench retarget` take the files, wrists and contact from their options and build it themselves.
#pragma once

#include <string>

#include "core/status.hpp"
#include "motion/motion.hpp"
#include "motion/placement.hpp"

namespace comocap::lab {

Status cmu_handshake_motion(const std::string& dir, const sim::Placement& placement, double contact_m,
                            sim::MotionSet* out);

}  // namespace comocap::lab
