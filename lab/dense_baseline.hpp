// The baselines of `comocap bench filter`: for each covariance structure filter::Tracker offers,
// the same structure and the same method written as a competent user writes an EKF with dense
// matrices, so that a speed-up measured against it is the tracker's implementation and nothing
// else. What every baseline does:
//   - the prediction per 6x6 transceiver block in place (filter::predict_in_place), never a dense
//     A or Q;
//   - diagonal R: every range is a scalar row, applied in the symmetric rank-one form of the Joseph
//     update, P -= f f^T / s with f = P H^T (P kept in its lower triangle, symmetric products);
//   - dense rows: H is a dense row vector, f a dense symmetric matrix-vector product; the few
//     non-zeros of a range row are used only to build it and for the one number that ranks or
//     gates a candidate before any update (H P H^T of that row, from the blocks it touches, the
//     diagonal of the paper's S ./ R: nothing else of S is formed);
//   - nothing computed and thrown away (no eigendecomposition, no dense A, Q or R).
// The structures:
//   joint     - one EKF over every body transceiver; ranges in time order, each linearised at
//               the current estimate (a sequential EKF, like the tracker's);
//   aggregate - the same state, the paper's target/reference scheme: each user is the target in
//               turn (starting with step mod users), its ranges not used earlier in the step,
//               reference-reference blocks zeroed before the target's ranges and after each of
//               their updates; ms-comocap ranks the target's candidates by H P H^T / R;
//   decoupled - one EKF per user; the step's ranges linearised at the prediction (velocity terms
//               for a range off the step time, q |d|^3 / 3 in its noise); each reference user's
//               transceiver positions appended to the user's state as consider states with that
//               user's prior position covariance (no cross-covariance); every row gated on its
//               prior NIS and, for ms-comocap, the top fraction per kind kept by its prior
//               H P H^T / R; then the rows applied one by one to that linear model (exactly the
//               batch update at the prediction), inter-user rows with the tracker's weight; the
//               user's part of the result kept.
// Requires every body transceiver to be started with set_initial_state before the first advance
// (as the benchmark scenes do); no position fixes.
#pragma once

#include <Eigen/Core>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/rig.hpp"
#include "core/types.hpp"
#include "filter/tracker.hpp"

namespace comocap::bench {

struct DenseBaselineConfig {
  filter::Method method = filter::Method::Comocap;
  filter::Structure structure = filter::Structure::Decoupled;  // not used by joint
  double process_noise_q = 10.0;
  double gate_chi2 = 16.0;  // on the 1-dof NIS, 0 = off
  double default_range_sigma = 0.002;  // for ranges flagged kRangeFlagDefaultSigma
  double selection_fraction = 2.0 / 3.0;
  double group_window = 0.0;
  uint32_t max_reference_users = 3;  // ms-comocap, decoupled; 0 = all
  // Decoupled: the share of an inter-user range's information each of the two users' filters
  // takes (the tracker's; the agreement test fails when the two differ).
  double inter_weight = filter::kDecoupledInterShare;
  // The fields the baseline shares with a tracker's configuration.
  static DenseBaselineConfig like(const filter::TrackerConfig& c);
};

// "joint", "aggregate" or "decoupled": the structure a tracker of this method and structure keeps.
const char* structure_name(filter::Method method, filter::Structure structure);

class DenseBaseline {
 public:
  DenseBaseline(const Rig& rig, const DenseBaselineConfig& config);

  void set_initial_state(uint32_t id, const Vec3& p, const Vec3& v, double p_sigma, double v_sigma);
  void push_range(const RangeMeasurement& m);
  // As filter::Tracker::advance: the steps due by t (time order; one per distinct time, or per
  // group window), then the prediction to t. Ranges later than t wait for the next advance.
  void advance(double t);

  // The aggregate state and covariance, body transceivers in rig order (as the tracker's).
  const Eigen::VectorXd& state() const { return x_; }
  Eigen::MatrixXd covariance() const;
  const char* structure() const;
  // The last advance's ranges, counted as filter::StepDiagnostics counts them.
  struct Counts {
    uint64_t used = 0, gated = 0, deselected = 0;
  };
  const Counts& counts() const { return counts_; }
  // What the baseline computes, in a sentence (for the benchmark's JSON).
  std::string description() const;

 private:
  struct Node {
    int body = -1;  // body index, or -1 for an environment transceiver
    Vec3 env_position = Vec3::Zero();
    double env_variance = 0.0;
  };
  struct Pending {
    RangeMeasurement m;
    uint64_t seq;
    const Node* a;
    const Node* b;
  };
  bool decoupled() const;
  void predict_to(double t);
  void step(size_t begin, size_t end, double t);
  // joint and aggregate
  void step_dense(size_t begin, size_t end);
  void apply_range(size_t index, int target);
  void zero_reference_blocks(int target);
  // decoupled
  void step_decoupled(size_t begin, size_t end, double t);
  void update_user(int user, double t, const std::vector<Eigen::Index>& sides);
  Vec3 position(const Node& n) const;

  DenseBaselineConfig config_;
  int users_ = 0;
  std::vector<int> user_first_, user_count_, body_user_;
  std::unordered_map<uint32_t, Node> nodes_;
  std::vector<unsigned char> started_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;                   // joint, aggregate: lower triangle valid within a step
  std::vector<Eigen::MatrixXd> Pu_;     // decoupled: each user's (full, between steps)
  std::vector<Pending> pending_;
  uint64_t seq_ = 0, steps_ = 0;
  double time_;
  // Scratch (reused across steps).
  Eigen::VectorXd h_, f_;
  Eigen::MatrixXd H_, Pa_;
  Eigen::VectorXd x_prior_, dx_;
  std::vector<Eigen::MatrixXd> Pu_prior_;
  std::vector<std::vector<Eigen::Index>> user_sides_;  // decoupled: per user, 2 * range + side
  std::vector<unsigned char> done_;
  std::vector<unsigned char> flags_;  // per range of the step: used, gated, deselected
  size_t flag_base_ = 0;
  Counts counts_;
  std::vector<int> allowed_;  // ms-comocap decoupled: per user, its reference users (sorted)
};

}  // namespace comocap::bench
