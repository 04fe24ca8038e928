// The cooperative EKF (paper section 3) and its variants, behind one class.
//
// State: every body transceiver's [p, v] (6 numbers), users' blocks contiguous in rig order, so
// the aggregate state of eq 3 is x and its covariance P (dense, allocated once). The methods differ
// in which measurements they use and which covariance blocks they keep:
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
#pragma once

#include <cmath>
#include <Eigen/Core>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/rig.hpp"
#include "core/status.hpp"
#include "core/types.hpp"
#include "filter/observability.hpp"

namespace comocap::filter {

enum class Method { Comocap = 0, MsComocap = 1, EnvOnly = 2, Joint = 3 };
// Covariance structure of comocap, ms-comocap and env-only (joint keeps everything): see
// comocap_structure in comocap.h and docs/filter.md.
enum class Structure { Decoupled = 0, Aggregate = 1 };
// Decoupled: an inter-user range updates both users' filters, which keep no cross-correlation.
// Each takes this share of the range's information, so that the two together count it once
// (docs/filter.md, "Inter-user ranges in the decoupled structure": what it approximates).
inline constexpr double kDecoupledInterShare = 0.5;
// ms-comocap ranks candidates by H P H^T / R. Scores that differ only by rounding (every candidate
// of a kind at the first step, with an isotropic covariance; builds that contract to FMA or
// vectorise differently) would otherwise be ordered by the rounding: the score is kept to 2^-24
// relative (about 6e-8, far above rounding, far below any difference that means something), and
// equal keys are ordered by queue position. Negative scores (no valid row) are kept as they are.
inline double selection_key(double score) {
  if (!(score > 0.0)) return score;
  int e = 0;
  const double m = std::frexp(score, &e);  // score = m 2^e, m in [0.5, 1)
  return std::ldexp(std::round(std::ldexp(m, 24)), e - 24);
}
const char* method_name(Method m);
bool method_from_name(const std::string& name, Method* out);

struct TrackerConfig {
  Method method = Method::Comocap;
  double process_noise_q = 10.0;      // m^2/s^3
  double default_range_sigma = 0.002; // m
  double gate_chi2 = 16.0;            // 1-dof NIS gate, 0 = off
  double selection_fraction = 2.0 / 3.0;
  double max_range = 100.0;           // m
  double time_tolerance = 0.05;       // s
  double group_window = 0.0;          // s
  uint32_t max_pending = 65536;
  double initial_position_sigma = 0.05;
  double initial_velocity_sigma = 0.5;
  Structure structure = Structure::Decoupled;
  uint32_t threads = 0;
  uint32_t max_reference_users = 3;  // ms-comocap, decoupled; 0 = all
  // Decoupled: reference-term workspaces per worker thread; 0 = limits::kReferenceWorkspaces
  // (fewer only to test the batching past that many references; the result is the same).
  uint32_t reference_workspaces = 0;
  // Lost lock: a body transceiver of which the gate refuses half or more of the ranges offered,
  // step after step, for this long (s) is put back by multilateration from the ranges it heard
  // meanwhile (as at the start: four or more known transceivers, not coplanar, residual under
  // 0.25 m); 0 = never. Longer than a capture glitch or a burst of NLOS ranges should last.
  double reacquire_after = 0.2;
  Status validate() const;
};

struct TransceiverEstimate {
  uint32_t id = 0;
  uint32_t user = kEnvironmentUser;
  bool initialised = false;
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  Mat3 covariance = Mat3::Zero();
};

struct StepDiagnostics {
  uint64_t offered = 0, used = 0, gated = 0, deselected = 0, deferred = 0, refused_invalid = 0;
  double nis_sum = 0.0;
  uint64_t total_used = 0, total_gated = 0;
  uint64_t total_reacquired = 0;  // transceivers put back by multilateration after a lost lock
  double nis_mean() const { return used ? nis_sum / static_cast<double>(used) : 0.0; }
};

class Tracker {
 public:
  static Status create(const Rig& rig, const TrackerConfig& config, std::unique_ptr<Tracker>* out);
  ~Tracker();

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
  const StepDiagnostics& diagnostics() const { return diag_; }
  UserStatus user_status(uint32_t user_id) const;

  // For tests and benchmarks: the aggregate state and covariance, body transceivers in rig order.
  // In the decoupled structure the covariance is assembled from the users' blocks (allocates a
  // dense 6N x 6N matrix: small rigs only).
  const Eigen::VectorXd& state() const { return x_; }
  Eigen::MatrixXd covariance() const;
  // The covariance as the filter keeps it, without assembling it (no allocation, any rig size):
  // f(offset, block) with each user's block in the decoupled structure, or once with the whole
  // dense matrix at offset 0; offsets index state().
  template <class F>
  void for_each_covariance_block(F&& f) const {
    if (decoupled()) {
      for (const auto& b : blocks_) f(b.offset, b.P);
    } else {
      f(Eigen::Index(0), P_);
    }
  }
  bool decoupled() const {
    return config_.method != Method::Joint && config_.structure == Structure::Decoupled;
  }
  int body_index(uint32_t id) const;  // index among body transceivers, or -1
  size_t body_count() const { return body_.size(); }
  size_t pending() const { return ranges_.size() + fixes_.size(); }

 private:
  struct Body {
    uint32_t id;
    int user;  // user index
    int rig_index;
  };
  struct Node {  // any transceiver: body (body >= 0) or environment
    int body = -1;
    Vec3 env_position = Vec3::Zero();
    double env_variance = 0.0;
  };
  struct QueuedRange {
    RangeMeasurement m;
    uint64_t seq;
    int a, b;  // node indices
  };
  struct QueuedFix {
    PositionFix f;
    uint64_t seq;
    int body;
  };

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
  // A worker thread's workspaces for the decoupled step (allocated at creation): reference terms
  // and the matrices of a marginalisation and of an update. Every use writes what it reads.
  struct Workspace {
    std::vector<ReferenceSlot> slots;
    std::vector<int> bound;  // slots in use, in order of first contact
    std::vector<int> batch;  // past the slots: the reference users of the current batch, ascending
    bool overflow = false;   // a reference found no free slot in this user's step
    Eigen::VectorXd L, M, W, info_pp, Le, Me, Xe, G, tmp;
    std::vector<Eigen::Index> coords;  // reference position coordinates in use
  };
  // One user's filter in the decoupled structure (allocated at creation).
  struct UserBlock {
    Eigen::Index offset = 0, size = 0;  // into x_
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
  // One side of a range, in its user's list for the decoupled step.
  struct RangeSide {
    uint32_t index;      // into ranges_
    unsigned char side;  // 0: the 'from' end is the user's, 1: the 'to' end
    unsigned char kind;  // 0 environment, 1 intra-user, 2 inter-user
  };
  // A side ranked by ms-comocap.
  struct Candidate {
    int kind;
    double score;
    uint32_t index;
    int side;
  };

  Tracker(const Rig& rig, const TrackerConfig& config);
  void sort_ranges_by_time(size_t from);  // ranges_[from..) in time order
  // check_range, also giving the rig indices of both ends (valid when it succeeds).
  Status check_range(const RangeMeasurement& m, int* node_from, int* node_to) const;
  void process_step_decoupled(size_t r_begin, size_t r_end, size_t f_begin, size_t f_end, double t);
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
  bool reference_allowed(size_t user, size_t ref) const;
  void choose_reference_users();
  // What init_storage would allocate (bytes), from the rig and the config alone.
  double storage_estimate() const;
  void record_init_range(int body, int node, double range, double time, double t_step);
  Mat3 position_covariance(int body) const;
  Mat3 position_cross_covariance(int a, int b) const;
  Eigen::Index local_offset(int body) const;
  Status init_storage();
  void predict_to(double t);
  void process_step(size_t r_begin, size_t r_end, size_t f_begin, size_t f_end, double t);
  void process_range(const QueuedRange& q, int target_user);
  void process_fix(const QueuedFix& q, int target_user);
  // A scalar update with H = c1 on body b1's position and c2 on b2's (b2 < 0: none).
  // Returns false when gated.
  bool scalar_update(int b1, const Vec3& c1, int b2, const Vec3& c2, double innovation,
                     double variance, int target_user, double gate, double* nis);
  void drop_reference_blocks(int target_user);
  double selection_score(const QueuedRange& q) const;
  bool try_initialise(int body, double t);
  void init_body(int body, const Vec3& p, const Vec3& v, double p_sigma, double v_sigma);
  Vec3 node_position(int node) const;
  bool node_known(int node) const;

  Rig rig_;
  TrackerConfig config_;
  double time_;  // NaN before the first advance
  std::vector<Body> body_;
  std::vector<Node> node_;                 // by rig transceiver index
  std::vector<int> user_first_, user_count_;  // body range per user index
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;
  std::vector<unsigned char> initialised_;
  Eigen::VectorXd h_;  // scratch: P H^T
  std::vector<QueuedRange> ranges_;
  std::vector<QueuedFix> fixes_;
  std::vector<unsigned char> done_;         // scratch per range in a step
  std::vector<std::pair<double, uint32_t>> scores_;  // scratch for selection
  std::vector<RangeSide> sides_;                     // decoupled step: sides by user
  std::vector<uint32_t> side_start_, side_fill_;     // [users + 1]: each user's part of sides_
  std::vector<unsigned char> side_done_;             // flags per range side (2 per range)
  std::vector<Candidate> candidates_;                // ms-comocap: aligned with sides_
  double step_time_ = 0.0;                           // the decoupled step's time, for workers
  std::vector<UserBlock> blocks_;                    // decoupled structure only
  std::vector<Workspace> workspaces_;                // decoupled: one per thread taking part
  size_t reference_slots_ = 0;                       // per workspace
  // ms-comocap: each user's nearest max_reference_users users, ascending ([users x k]), unless
  // every user may be a reference (all_references_).
  std::vector<int> allowed_refs_;
  bool all_references_ = true;
  std::vector<std::pair<double, int>> user_distance_;  // scratch
  std::vector<Vec3> user_centre_;                    // scratch
  std::unique_ptr<class WorkerPool> pool_;
  // Initialisation: per uninitialised body, and per body whose lock is in doubt, the latest range
  // to each known node heard (at most limits::kInitialisationRanges, ascending node index;
  // [body x that]).
  struct InitRange {
    int node;
    double range, time;
  };
  std::vector<InitRange> init_ranges_;
  std::vector<uint16_t> init_count_;
  size_t uninitialised_ = 0;
  // Lost lock, per body: the range sides offered to the gate and refused by it in this step
  // (written by the body's user's worker), and since when more than half were refused (NaN: not).
  struct Lock {
    uint32_t offered = 0, gated = 0;
    double doubt_since = std::numeric_limits<double>::quiet_NaN();
  };
  std::vector<Lock> lock_;
  void count_gate(int body, bool gated) {
    Lock& l = lock_[static_cast<size_t>(body)];
    ++l.offered;
    l.gated += gated ? 1u : 0u;
  }
  void check_locks(double t);
  void process_step_structure(size_t r_begin, size_t r_end, size_t f_begin, size_t f_end, double t);
  uint64_t seq_ = 0;
  uint64_t steps_ = 0;
  uint64_t refused_since_advance_ = 0;
  double gate_chi2_3_ = 0.0;
  StepDiagnostics diag_;
  ObservabilityMonitor monitor_;
  // The held modes (docs/filter.md, "Honest covariance when the room frame is lost"): while the
  // monitor finds a user's group weakly anchored, the uncertainty the motion model adds along the
  // weak rigid modes since they became weak, which no measurement can take away. Per user: the
  // rank of its group's weak twist subspace about the room origin (held_rank_), the PV model's
  // noise density within it (held_noise_), and the covariance of [twist; twist rate] (12 x 12)
  // that the model gives the group's rigid motion (held_).
  // The filter's own covariance is not inflated (along a curved null mode, metres of linear
  // covariance would break the linearisation of millimetre ranges); estimate() adds this term.
  void find_weak_modes();
  // Per user the mean of its initialised transceivers' positions (zero when none); out has one
  // entry per user.
  void user_centroids(std::vector<Vec3>* out) const;
  void grow_held_modes(double dt);
  Mat3 held_position_covariance(int body) const;
  std::vector<WeakModes> weak_;
  std::vector<Vec3> weak_centroid_;
  std::vector<Eigen::Matrix<double, 6, 6>> held_noise_;  // W (W^T A^-1 W) W^T per user
  std::vector<Eigen::Matrix<double, 12, 12>> held_;
  std::vector<int> held_rank_;
};

}  // namespace comocap::filter
