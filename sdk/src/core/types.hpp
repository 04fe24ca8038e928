// Plain types shared by every layer: vectors, measurement records and ids.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>

namespace comocap {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

inline constexpr uint32_t kEnvironmentUser = std::numeric_limits<uint32_t>::max();

// One range between two transceivers, as a sensor reports it.
struct RangeMeasurement {
  double time = 0.0;   // s, when the range was measured
  uint32_t from = 0;   // transceiver ids
  uint32_t to = 0;
  double range = 0.0;  // m
  double sigma = 0.0;  // m; ignored with kRangeFlagDefaultSigma
  uint32_t flags = 0;  // kRangeFlag*
};
inline constexpr uint32_t kRangeFlagNlosSuspected = 0x1u;
inline constexpr uint32_t kRangeFlagDefaultSigma = 0x2u;

// A body transceiver's position in the room frame from another tracking system (a headset).
struct PositionFix {
  double time = 0.0;
  uint32_t transceiver = 0;
  Vec3 position = Vec3::Zero();
  Mat3 covariance = Mat3::Identity();
};

}  // namespace comocap
