// The cooperative EKF (paper section 3) and its variants: the facade over the filter's parts.
//
// State: every body transceiver's [p, v] (6 numbers), users' blocks contiguous in rig order, so
// the aggregate state of eq 3 is x (filter_state.hpp). The methods differ in which measurements
// they use and which covariance blocks they keep:
//   joint     - every block (the exact EKF over all users);
//   comocap   - per step each user is the target in turn; while user T is the target, blocks
//               (T, *) and (*, T) and each user's own block are kept, reference-reference blocks
//               are dropped (eqs 3-5: "we do not maintain error covariances between the reference
//               user filters");
//   ms-comocap- comocap with measurement selection (section 3.3);
//   env-only  - environment ranges and position fixes only.
// Aggregate structure (and joint): updates are scalar (one range at a time), in the symmetric
// rank-one form of the Joseph update; position fixes are whitened into three scalar rows.
// Decoupled structure: one EKF per user; the ranges of a step are linearised at the prediction,
// their information summed per user (O(1) per range), then applied in one square-root update
// per user: P+ = L (I + L^T Lambda L)^-1 L^T with P- = L L^T (docs/filter.md).
//
// Within a step (measurements sharing one time, or one group window), comocap and ms-comocap take
// the users as target in turn, starting with user (step number mod users) and going up; in the
// aggregate structure a target's ranges are those with an end on it not used earlier in the step.
//
// The parts (docs/filter.md, "Code structure"): the measurement queue and stepper
// (measurement_queue.*), the covariance structures as strategies behind CovarianceStructure
// (aggregate_filter.*, decoupled_filter.*), the methods as policies (method_policy.*: the one
// place that describes a method), initialisation and lost-lock reacquisition (initialisation.*),
// the held modes (held_modes.*) and the observability monitor (observability.*). Tracker owns
// them, runs a step through them in order and answers the queries.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/rig.hpp"
#include "core/status.hpp"
#include "core/types.hpp"
#include "filter/covariance_structure.hpp"
#include "filter/filter_state.hpp"
#include "filter/held_modes.hpp"
#include "filter/initialisation.hpp"
#include "filter/measurement_queue.hpp"
#include "filter/method_policy.hpp"
#include "filter/observability.hpp"
#include "filter/tracker_config.hpp"

namespace comocap::filter {

class Tracker {
 public:
  static Status create(const Rig& rig, const TrackerConfig& config, std::unique_ptr<Tracker>* out);
  ~Tracker();
  // The parts keep pointers to each other and to the tracker's members: a tracker stays where
  // create() put it.
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  // Validation alone (no state change); push_* call it.
  Status check_range(const RangeMeasurement& m) const;
  Status check_fix(const PositionFix& f) const;
  Status push_range(const RangeMeasurement& m);
  Status push_fix(const PositionFix& f);
  Status set_initial_state(uint32_t id, const Vec3& p, const Vec3& v, double p_sigma, double v_sigma);
  Status advance(double t);

  double time() const { return time_; }
  const TrackerConfig& config() const { return config_; }
  const Rig& rig() const { return rig_; }
  // Estimates; false for an unknown id. Environment transceivers report their fixed position.
  bool estimate(uint32_t id, TransceiverEstimate* out) const;
  // position(b) - position(a) and its covariance; false for unknown ids or uninitialised ones.
  bool relative(uint32_t a, uint32_t b, Vec3* offset, Mat3* covariance) const;
  // Prediction to a display time t >= time() (the C API's comocap_tracker_locate): the estimate
  // carried forward by the PV model without touching the filter, [p; v] <- A [p; v] and
  // Cov([p; v]) <- A Cov A^T + Q(t - time()) (eqs 4-5), plus the held modes' term as in
  // estimate(). Environment transceivers do not move. false for an unknown id; at t = time() the
  // same as estimate() / relative().
  bool locate(uint32_t id, double t, TransceiverEstimate* out) const;
  bool locate_relative(uint32_t a, uint32_t b, double t, Vec3* offset, Mat3* covariance) const;
  const StepDiagnostics& diagnostics() const { return diag_; }
  UserStatus user_status(uint32_t user_id) const;

  // For tests and benchmarks: the aggregate state and covariance, body transceivers in rig order.
  // In the decoupled structure the covariance is assembled from the users' blocks (allocates a
  // dense 6N x 6N matrix: small rigs only).
  const Eigen::VectorXd& state() const { return state_.x; }
  Eigen::MatrixXd covariance() const;
  // The covariance as the filter keeps it, without assembling it (no allocation, any rig size):
  // f(offset, block) with each user's block in the decoupled structure, or once with the whole
  // dense matrix at offset 0; offsets index state().
  template <class F>
  void for_each_covariance_block(F&& f) const {
    const size_t n = filter_->block_count();
    for (size_t i = 0; i < n; ++i) {
      Eigen::Index offset = 0;
      const Eigen::MatrixXd& P = filter_->block(i, &offset);
      f(offset, P);
    }
  }
  bool decoupled() const { return policy_->decoupled(config_.structure); }
  int body_index(uint32_t id) const;  // index among body transceivers, or -1
  size_t body_count() const { return state_.body.size(); }
  size_t pending() const { return queue_.pending(); }

 private:
  Tracker(const Rig& rig, const TrackerConfig& config);
  // What init_storage would allocate (bytes), from the rig and the config alone.
  double storage_estimate(size_t reference_slots) const;
  Status init_storage();
  void predict_to(double t);
  void process_step(const StepSpan& s, double t);
  bool try_initialise(int body, double t);
  void init_body(int body, const Vec3& p, const Vec3& v, double p_sigma, double v_sigma);

  Rig rig_;
  TrackerConfig config_;
  const MethodPolicy* policy_;
  double time_;  // NaN before the first advance
  FilterState state_;
  MeasurementQueue queue_;
  Initialisation init_;
  ObservabilityMonitor monitor_;
  HeldModes held_;
  StepDiagnostics diag_;
  std::unique_ptr<CovarianceStructure> filter_;
  uint64_t steps_ = 0;
  double gate_chi2_3_ = 0.0;
};

}  // namespace comocap::filter
