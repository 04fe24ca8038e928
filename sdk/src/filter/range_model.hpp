// The range measurement model, eqs 12-15: h(X1, X2) = |p1 - p2|, and its Jacobian, which has six
// non-zeros per row: +u on the first transceiver's position and -u on the second's, where
// u = (p1 - p2) / |p1 - p2|. Velocities do not enter.
#pragma once

#include "core/types.hpp"

namespace comocap::filter {

struct RangePrediction {
  double range = 0.0;        // eq 12
  Vec3 unit = Vec3::Zero();  // dh/dp1 = unit, dh/dp2 = -unit (eqs 14-15)
  bool valid = false;        // false when the two points coincide (no direction)
};

inline RangePrediction predict_range(const Vec3& p1, const Vec3& p2) {
  RangePrediction out;
  const Vec3 d = p1 - p2;
  out.range = d.norm();
  if (out.range > 1e-9) {
    out.unit = d / out.range;
    out.valid = true;
  }
  return out;
}

}  // namespace comocap::filter
