// Cramér-Rao bounds on the body transceivers' position error for a simulated scenario.
//
// Snapshot CRLB: the Fisher information of one cycle's measurements alone about all body
// positions (3 per transceiver), J = sum h h^T / sigma^2 with h the range's gradient at the
// truth. Where J is singular (ranges cannot fix a rigid motion of the group, e.g. the rotation
// about the line through two environment transceivers), the bound is taken with those null modes
// held fixed: the pseudo-inverse over the eigenvectors whose eigenvalue exceeds 1e-9 of the
// largest, and the number of null modes is reported.
//
// Posterior CRLB (Tichavsky et al. 1998): for the filter's own PV motion model with density q, the
// recursion J_k+1 = (Q + F J_k^-1 F^T)^-1 + H^T R^-1 H with H at the truth. It is run here in
// covariance form with sequential scalar updates (no inverse is formed), starting from the
// tracker's initial covariance; with a prior it is never singular.
#pragma once

#include <Eigen/Core>
#include <unordered_map>
#include <vector>

#include "core/types.hpp"
#include "sim/scenario.hpp"

namespace comocap::sim {

struct SnapshotBound {
  double rms_m = 0.0;   // sqrt(mean over body transceivers of trace of the 3x3 bound)
  int null_modes = 0;   // eigenvalues of J treated as zero
};

class BoundCalculator {
 public:
  explicit BoundCalculator(const Scenario& scenario);

  // One cycle's measurements at the positions `truth` (body transceivers in rig order).
  SnapshotBound snapshot(const std::vector<RangeMeasurement>& ranges,
                         const std::vector<PositionFix>& fixes, const std::vector<Vec3>& truth);

  // Posterior bound: reset with the prior, then one step per cycle (predict to t, then update).
  void pcrlb_reset(double q, double position_sigma, double velocity_sigma);
  void pcrlb_step(double t, const std::vector<RangeMeasurement>& ranges,
                  const std::vector<PositionFix>& fixes, const std::vector<Vec3>& truth);
  double pcrlb_rms_m() const;  // sqrt(mean trace of the body position blocks)
  const Eigen::MatrixXd& pcrlb_covariance() const { return P_; }

 private:
  int slot(uint32_t id) const;  // body slot, or -1 - env index
  std::unordered_map<uint32_t, int> slot_;
  std::vector<Vec3> env_;
  size_t body_ = 0;
  Eigen::MatrixXd J_, P_;
  Eigen::VectorXd g_, x_;  // x_: a zero state (the bound needs only the covariance)
  std::vector<unsigned char> active_;
  double q_ = 10.0, t_ = 0.0;
  bool started_ = false;
};

}  // namespace comocap::sim
