// The person solver: from the estimated positions (with 3x3 covariances) of the transceivers a user
// wears to that user's skeleton pose, by weighted Gauss-Newton full-body IK.
//
//   calibrate(): shape (bone vectors) and site offsets from a short window of frames, by alternating
//                per-frame IK with a linear least-squares fit of the shape (positions are linear in
//                bone vectors and offsets once rotations are fixed), with priors from a generic
//                template scaled to the user's size and left/right symmetry.
//   solve():     one frame. Residuals: each observed site, whitened by its covariance (plus a skin
//                term); temporal smoothness to the previous frame; soft joint limits (hinges for
//                elbows and knees, cones elsewhere); a weak pull to the rest pose for rotations
//                nothing observes. Bone lengths are held by construction. A missing or very
//                uncertain site simply loses its weight. No allocation after calibrate().
//   Slow refinement: every few frames the shape's normal equations gain that frame's evidence
//                (with forgetting) and the shape is re-fitted with a small gain now and then.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <vector>

#include "core/status.hpp"
#include "retarget/skeleton.hpp"

namespace comocap::retarget {

struct Observation {
  Vec3 position = Vec3::Zero();
  Mat3 covariance = Mat3::Identity();
  bool valid = false;
};

struct SolverConfig {
  double skin_sigma = 0.004;            // m: site wobble on the body, added to each covariance
  double max_sigma = 0.5;               // m: a site less certain than this counts as missing
  double smooth_sigma = 0.15;           // rad per frame: change of a local rotation
  double translation_smooth_sigma = 0.05;  // m per frame: change of the root position
  double rest_sigma = 2.0;              // rad: pull of each local rotation towards the T-pose
  double hinge_off_axis_sigma = 0.25;   // rad: elbow/knee rotation off their flexion axis
  double limit_sigma = 0.02;            // rad: beyond a joint limit
  int iterations = 3;                   // Gauss-Newton iterations per frame
  int calibration_rounds = 5;
  int calibration_iterations = 15;      // per window frame and round
  double bone_sigma = 0.05;             // m: bone vector components around the scaled template
  double symmetry_sigma = 0.01;         // m: left/right bone vectors mirrored
  int refine_every = 4;                 // frames between refinement accumulations (0 = off)
  int refine_solve_every = 240;         // frames between shape re-fits
  double refine_forgetting = 0.995;     // per accumulation
  double refine_gain = 0.2;             // blend of a re-fit into the current shape
  Status validate() const;
};

class PersonSolver {
 public:
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  static constexpr int kParams = 3 + 3 * kJointCount;

  explicit PersonSolver(std::vector<Site> sites, const SolverConfig& config = SolverConfig());

  size_t site_count() const { return sites_.size(); }
  const std::vector<Site>& sites() const { return sites_; }
  const SolverConfig& config() const { return config_; }

  // window: frames * site_count() observations, frame-major. height_m 0: estimated from the data.
  // Needs at least one frame with the head, pelvis and both shoulders (or hips) observed.
  Status calibrate(const std::vector<Observation>& window, int frames, double height_m = 0.0);
  // Sets shape and site offsets directly (known body, tests); marks the solver calibrated.
  void set_calibration(const Shape& shape, const std::vector<Site>& sites);
  bool calibrated() const { return calibrated_; }

  // One frame: obs has site_count() entries. NOT_CALIBRATED before calibration.
  Status solve(const Observation* obs);
  // Starts the next solve from this pose (e.g. after a reset).
  void set_pose(const Pose& pose);

  const Pose& pose() const { return pose_; }
  const WorldPose& world() const { return world_; }
  const Shape& shape() const { return shape_; }
  // Weighted squared residual of the observed sites at the last solve (a fit diagnostic).
  double last_cost() const { return last_cost_; }
  int observed_sites() const { return observed_; }
  // Changes whenever the shape does (calibration, refinement): avatars re-bind on a change.
  int shape_version() const { return shape_version_; }

 private:
  struct Whitened {
    Mat3 inv_l;  // L^-1 with L L^T = covariance + skin^2 I
    bool valid;
  };
  void whiten(const Observation* obs);
  void initial_pose(const Observation* obs, Pose* pose) const;
  // Gauss-Newton on `pose`; `prev` is the smoothness anchor (prev == pose each iteration when
  // damping_only: calibration from far away).
  void gauss_newton(const Observation* obs, int iterations, const Pose& prev, bool damping_only, Pose* pose);
  // Shape normal equations from one frame's pose and observations, added with `weight`.
  void accumulate_shape(const Observation* obs, const WorldPose& w, double weight, Eigen::MatrixXd* H, Eigen::VectorXd* b) const;
  void shape_priors(Eigen::MatrixXd* H, Eigen::VectorXd* b) const;
  Status fit_shape(const Eigen::MatrixXd& H, const Eigen::VectorXd& b, double gain);
  void refine(const Observation* obs);

  std::vector<Site> sites_;
  std::vector<Vec3> nominal_offsets_;
  SolverConfig config_;
  std::vector<std::array<int, 8>> chains_;  // per site: joints from its own up to the hips, -1 ends
  std::vector<Whitened> whitened_;
  Shape shape_, template_;
  Pose pose_, prev_;
  WorldPose world_;
  bool calibrated_ = false;
  bool have_prev_ = false;
  double last_cost_ = 0.0;
  int observed_ = 0;
  // Scratch, sized once.
  Eigen::Matrix<double, kParams, kParams> H_;
  Eigen::Matrix<double, kParams, 1> g_;
  Eigen::LLT<Eigen::Matrix<double, kParams, kParams>> llt_;
  // Slow refinement.
  Eigen::MatrixXd refine_H_, refine_H_frame_;
  Eigen::VectorXd refine_b_, refine_b_frame_;
  Eigen::MatrixXd refine_solve_H_;
  Eigen::VectorXd refine_solve_b_, refine_x_;
  Eigen::LLT<Eigen::MatrixXd> refine_llt_;
  long frame_count_ = 0;
  int shape_version_ = 0;
};

}  // namespace comocap::retarget
