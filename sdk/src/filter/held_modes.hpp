// The held modes (docs/filter.md, "Honest covariance when the room frame is lost"): while the
// observability monitor finds a user's group weakly anchored, the uncertainty the motion model
// adds along the weak rigid modes since they became weak, which no measurement can take away.
// Per user: the rank of its group's weak twist subspace about the room origin, the PV model's
// noise density within it, and the covariance of [twist; twist rate] (12 x 12) that the model
// gives the group's rigid motion.
// The filter's own covariance is not inflated (along a curved null mode, metres of linear
// covariance would break the linearisation of millimetre ranges); Tracker::estimate() adds
// position_covariance() to it.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/types.hpp"
#include "filter/filter_state.hpp"
#include "filter/observability.hpp"

namespace comocap::filter {

class HeldModes {
 public:
  // rigid_users: the method ties each user's transceivers together (all but env-only); otherwise
  // nothing is held. Allocates.
  void reset(size_t users, bool rigid_users);
  // Before a step at `now`: the weak modes the monitor finds, and the held covariance kept within
  // them. No allocation.
  void find(ObservabilityMonitor& monitor, const FilterState& state, double now);
  // The prediction over dt (q: the PV model's noise density).
  void grow(double dt, double q);
  // What the held modes add to a body transceiver's position covariance.
  Mat3 position_covariance(const FilterState& state, int body) const;

 private:
  bool rigid_ = true;
  std::vector<WeakModes> weak_;
  std::vector<Vec3> weak_centroid_;
  std::vector<Eigen::Matrix<double, 6, 6>> held_noise_;  // W (W^T A^-1 W) W^T per user
  std::vector<Eigen::Matrix<double, 12, 12>> held_;
  std::vector<int> held_rank_;
};

}  // namespace comocap::filter
