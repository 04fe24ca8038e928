// The decoupled structure: one EKF per user (its block of the state), batched square-root
// information updates; the ranges of a step are linearised at the prediction, their information
// summed per user (O(1) per range), then applied in one square-root update per user:
// P+ = L (I + L^T Lambda L)^-1 L^T with P- = L L^T (docs/filter.md). An inter-user range updates
// both users' filters, each with kDecoupledInterShare of its information, the other user's
// position error marginalised as a consider state (reference slots). Users are independent within
// each phase of a step, so the per-user work may run on worker threads with the same result.
// Which sides a user takes (env-only: environment ones), the ms-comocap selection and the
// reference users allowed come from the method's policy (method_policy.hpp).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "filter/covariance_structure.hpp"
#include "filter/method_policy.hpp"

namespace comocap::filter {

class WorkerPool;

class DecoupledFilter final : public CovarianceStructure {
 public:
  // One user's filter (allocated at creation).
  struct UserBlock {
    Eigen::Index offset = 0, size = 0;  // into x
    Eigen::MatrixXd P, info;
    Eigen::VectorXd g, tmp;
    std::vector<Eigen::Index> coords;   // local coordinates of initialised transceivers
    bool touched = false;
    bool update_failed = false;
    // Some range or fix of this step was taken away from the step time, so its H has velocity
    // terms; otherwise Lambda touches positions only and the update takes the short path.
    bool velocity_info = false;
    double nis_sum = 0.0;  // this step's accepted NIS
  };
  // One side of a range, in its user's list for the step.
  struct RangeSide {
    uint32_t index;      // into the queue's ranges
    unsigned char side;  // 0: the 'from' end is the user's, 1: the 'to' end
    unsigned char kind;  // 0 environment, 1 intra-user, 2 inter-user
  };
  // A side ranked by ms-comocap (method_policy.hpp).
  using Candidate = SelectionCandidate;
  // What one user's ranges to another user (a reference) say about that reference's position
  // error, kept to be marginalised out at the end of the step (a consider / Schmidt treatment).
  // A workspace of a worker thread, bound to one reference user while a user's step is
  // accumulated; its buffers are sized at creation for the largest users and viewed with the
  // bound pair's dimensions.
  struct ReferenceSlot {
    Eigen::VectorXd cross_buf, ee_buf, ge_buf;
    int user = -1;                 // the reference user bound, -1: free
    Eigen::Index rows = 0, m = 0;  // the target's state size, 3 x the reference's transceivers
    Eigen::Map<Eigen::MatrixXd> cross() { return {cross_buf.data(), rows, m}; }  // Lambda_{T,e}
    Eigen::Map<Eigen::MatrixXd> ee() { return {ee_buf.data(), m, m}; }           // Lambda_{e,e}
    Eigen::Map<Eigen::VectorXd> ge() { return {ge_buf.data(), m}; }
  };
  // A worker thread's workspaces for the step (allocated at creation): reference terms and the
  // matrices of a marginalisation and of an update. Every use writes what it reads.
  struct Workspace {
    std::vector<ReferenceSlot> slots;
    std::vector<int> bound;  // slots in use, in order of first contact
    std::vector<int> batch;  // past the slots: the reference users of the current batch, ascending
    bool overflow = false;   // a reference found no free slot in this user's step
    Eigen::VectorXd L, M, W, info_pp, Le, Me, Xe, G, tmp;
    std::vector<Eigen::Index> coords;  // reference position coordinates in use
  };

  // Reference slots per workspace for this rig and config (at least one).
  static size_t reference_slots(const TrackerConfig& config, size_t users);

  // Allocates the blocks, the workspaces (one per thread taking part, each with `slots` reference
  // slots) and the step's lists; starts the worker threads.
  DecoupledFilter(const FilterContext& c, size_t slots);
  ~DecoupledFilter() override;

  void start_body(int body, double p_sigma, double v_sigma) override;
  void predict(double dt) override;
  void step(const StepSpan& s, double t, uint64_t step) override;
  Mat3 position_covariance(int body) const override;
  Mat3 position_cross_covariance(int a, int b) const override;
  Eigen::Matrix<double, 6, 6> state_cross_covariance(int a, int b) const override;
  Eigen::MatrixXd covariance() const override;
  size_t block_count() const override { return blocks_.size(); }
  const Eigen::MatrixXd& block(size_t i, Eigen::Index* offset) const override {
    *offset = blocks_[i].offset;
    return blocks_[i].P;
  }

 private:
  Eigen::Index local_offset(int body) const;
  // Linearises one side of a range at the prediction; false when it cannot be used.
  bool linearise_side(const QueuedRange& q, int side, double t_step, Eigen::Matrix<double, 12, 1>* h,
                      int* body_self, int* body_other_same_user, double* innovation,
                      double* variance, double* prior_variance) const;
  void accumulate_side(const QueuedRange& q, int side, double t_step, Workspace& ws);
  void accumulate_fix(const QueuedFix& q);
  void accumulate_user(size_t user, double t, Workspace& ws);  // its sides, then its references
  void batch_update(UserBlock& b, Workspace& ws);
  void batch_update_positions(UserBlock& b, Workspace& ws);
  void clear_information(UserBlock& b);  // after a step, whether it was applied or not
  void abandon_step(UserBlock& b);       // a factorisation failed: the step's information is dropped
  // The slot bound to ref_user for this user's step, binding a free one; null when none is free.
  ReferenceSlot* reference_slot(Workspace& ws, int ref_user, Eigen::Index rows);
  void add_reference_terms(ReferenceSlot& slot, Eigen::Index la, Eigen::Index le,
                           const Eigen::Matrix<double, 12, 1>& h, double w, double y);
  // Marginalises the user's references in ascending user order, then frees the slots; past the
  // slots, in batches of references, their ranges linearised again (inter_* name the user's
  // inter-user sides in the order they were accumulated).
  void marginalise_references(size_t user, double t, Workspace& ws, const RangeSide* inter_sides,
                              const Candidate* inter_candidates, size_t inter_count);
  void marginalise_reference(UserBlock& b, Workspace& ws, ReferenceSlot& slot);
  void release_slot(ReferenceSlot& slot);

  FilterContext c_;
  const TrackerConfig& config_;
  const MethodPolicy& policy_;
  FilterState& s_;
  // The shared state and queue under the names the step's code uses.
  const std::vector<FilterState::Body>& body_;
  const std::vector<FilterState::Node>& node_;
  const std::vector<int>& user_first_;
  const std::vector<int>& user_count_;
  Eigen::VectorXd& x_;
  const std::vector<unsigned char>& initialised_;
  const std::vector<QueuedRange>& ranges_;
  const std::vector<QueuedFix>& fixes_;
  ObservabilityMonitor& monitor_;
  StepDiagnostics& diag_;
  Initialisation& init_;

  std::vector<unsigned char> done_;                  // flags per range in a step
  std::vector<RangeSide> sides_;                     // sides by user
  std::vector<uint32_t> side_start_, side_fill_;     // [users + 1]: each user's part of sides_
  std::vector<unsigned char> side_done_;             // flags per range side (2 per range)
  std::vector<Candidate> candidates_;                // ms-comocap: aligned with sides_
  double step_time_ = 0.0;                           // the step's time, for workers
  std::vector<UserBlock> blocks_;
  std::vector<Workspace> workspaces_;                // one per thread taking part
  ReferenceUsers refs_;                              // ms-comocap: the references allowed
  std::unique_ptr<WorkerPool> pool_;
};

}  // namespace comocap::filter
