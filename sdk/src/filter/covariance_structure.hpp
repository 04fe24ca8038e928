// The covariance structures as filter strategies behind one interface: the tracker predicts them
// and hands them each step; they own the covariance and the step's measurement updates.
//   AggregateFilter (aggregate_filter.*): the dense covariance of eq 3 (the aggregate structure,
//     and joint), scalar updates;
//   DecoupledFilter (decoupled_filter.*): one filter per user, batched square-root updates.
// The interface is virtual: it is called once per step and per query, never per measurement, so
// its cost is not measurable next to a step's work (the per-measurement loops are the
// strategies' own, non-virtual code).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>

#include "core/types.hpp"
#include "filter/filter_state.hpp"
#include "filter/measurement_queue.hpp"
#include "filter/method_policy.hpp"
#include "filter/tracker_config.hpp"

namespace comocap::filter {

class Initialisation;
class ObservabilityMonitor;

// What a strategy works with, owned by the tracker.
struct FilterContext {
  const TrackerConfig* config = nullptr;
  const MethodPolicy* policy = nullptr;
  FilterState* state = nullptr;
  const MeasurementQueue* queue = nullptr;
  Initialisation* init = nullptr;         // the gate's verdicts, for lost-lock detection
  ObservabilityMonitor* monitor = nullptr;
  StepDiagnostics* diag = nullptr;
  double gate_chi2_3 = 0.0;               // the 3-dof gate of position fixes
};

class CovarianceStructure {
 public:
  virtual ~CovarianceStructure() = default;
  // A body transceiver gets an estimate: its covariance rows and columns start over (x is set).
  virtual void start_body(int body, double p_sigma, double v_sigma) = 0;
  // The time update of the state and covariance over dt > 0 (eqs 4-5).
  virtual void predict(double dt) = 0;
  // The measurement updates of one step at time t (the state predicted to t); `step` counts the
  // steps from 1.
  virtual void step(const StepSpan& s, double t, uint64_t step) = 0;
  virtual Mat3 position_covariance(int body) const = 0;
  virtual Mat3 position_cross_covariance(int a, int b) const = 0;
  // The covariance of body a's [p; v] with body b's (6 x 6; a == b: its own), as the structure
  // keeps it (zero between users the structure keeps apart).
  virtual Eigen::Matrix<double, 6, 6> state_cross_covariance(int a, int b) const = 0;
  // The aggregate covariance (assembled, in the decoupled structure: allocates).
  virtual Eigen::MatrixXd covariance() const = 0;
  // The covariance as it is kept: block i of block_count(), at `offset` into the state.
  virtual size_t block_count() const = 0;
  virtual const Eigen::MatrixXd& block(size_t i, Eigen::Index* offset) const = 0;
};

}  // namespace comocap::filter
