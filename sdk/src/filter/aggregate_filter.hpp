// The aggregate structure (and joint): the dense covariance P of the aggregate state (eq 3),
// allocated once. Updates are scalar (one range at a time), in the symmetric rank-one form of the
// Joseph update; position fixes are whitened into three scalar rows. What the method keeps:
//   joint, env-only - every block;
//   comocap, ms-comocap - per step each user is the target in turn; while user T is the target,
//       blocks (T, *) and (*, T) and each user's own block are kept, reference-reference blocks
//       are dropped (eqs 3-5: "we do not maintain error covariances between the reference user
//       filters"); a target's ranges are those with an end on it not used earlier in the step,
//       and ms-comocap keeps the top selection_fraction of them by H P H^T / R (section 3.3).
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "filter/covariance_structure.hpp"

namespace comocap::filter {

class AggregateFilter final : public CovarianceStructure {
 public:
  explicit AggregateFilter(const FilterContext& c);  // allocates P (6N x 6N) and the scratch

  void start_body(int body, double p_sigma, double v_sigma) override;
  void predict(double dt) override;
  void step(const StepSpan& s, double t, uint64_t step) override;
  Mat3 position_covariance(int body) const override { return P_.block<3, 3>(6 * body, 6 * body); }
  Mat3 position_cross_covariance(int a, int b) const override { return P_.block<3, 3>(6 * a, 6 * b); }
  Eigen::Matrix<double, 6, 6> state_cross_covariance(int a, int b) const override {
    return P_.block<6, 6>(6 * a, 6 * b);
  }
  Eigen::MatrixXd covariance() const override { return P_; }
  size_t block_count() const override { return 1; }
  const Eigen::MatrixXd& block(size_t, Eigen::Index* offset) const override {
    *offset = 0;
    return P_;
  }

 private:
  void process_range(const QueuedRange& q, int target_user);
  void process_fix(const QueuedFix& q, int target_user);
  // A scalar update with H = c1 on body b1's position and c2 on b2's (b2 < 0: none).
  // Returns false when gated.
  bool scalar_update(int b1, const Vec3& c1, int b2, const Vec3& c2, double innovation,
                     double variance, int target_user, double gate, double* nis);
  void drop_reference_blocks(int target_user);
  double selection_score(const QueuedRange& q) const;

  FilterContext c_;
  const TrackerConfig& config_;
  const MethodPolicy& policy_;
  FilterState& s_;
  Eigen::MatrixXd P_;
  Eigen::VectorXd h_;                                // scratch: P H^T
  std::vector<unsigned char> done_;                  // scratch per range in a step
  std::vector<std::pair<double, uint32_t>> scores_;  // scratch for selection
};

}  // namespace comocap::filter
