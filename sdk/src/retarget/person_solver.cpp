#include "retarget/person_solver.hpp"

#include <algorithm>
#include <cmath>

namespace comocap::retarget {
namespace {

constexpr int kShapeBones = kJointCount - 1;  // every joint but the hips has a bone vector
constexpr int kBoneUnknowns = 3 * kShapeBones;

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}


}  // namespace

Status SolverConfig::validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(skin_sigma) || !positive(max_sigma) || !positive(smooth_sigma) || !positive(translation_smooth_sigma) ||
      !positive(rest_sigma) || !positive(hinge_off_axis_sigma) || !positive(limit_sigma) || !positive(bone_sigma) ||
      !positive(symmetry_sigma))
    return Status(COMOCAP_ERROR_CONFIG_INVALID, "retarget solver: every sigma must be positive and finite");
  if (iterations < 1 || iterations > 100 || calibration_rounds < 1 || calibration_iterations < 1)
    return Status(COMOCAP_ERROR_CONFIG_INVALID, "retarget solver: iteration counts must be at least 1 (at most 100 per frame)");
  if (refine_every < 0 || refine_solve_every < 1 || !(refine_forgetting > 0 && refine_forgetting <= 1) ||
      !(refine_gain >= 0 && refine_gain <= 1))
    return Status(COMOCAP_ERROR_CONFIG_INVALID, "retarget solver: refinement settings out of range");
  return Status::ok();
}

PersonSolver::PersonSolver(std::vector<Site> sites, const SolverConfig& config)
    : sites_(std::move(sites)), config_(config) {
  for (const Site& s : sites_) nominal_offsets_.push_back(s.offset);
  chains_.resize(sites_.size());
  for (size_t i = 0; i < sites_.size(); ++i) {
    chains_[i].fill(-1);
    int n = 0;
    for (int j = sites_[i].joint; j >= 0 && n < 8; j = joint_info(j).parent) chains_[i][n++] = j;
  }
  whitened_.resize(sites_.size());
  template_ = template_shape(1.75);
  shape_ = template_;
  const int n = kBoneUnknowns + 3 * static_cast<int>(sites_.size());
  refine_H_.setZero(n, n);
  refine_H_frame_.setZero(n, n);
  refine_b_.setZero(n);
  refine_b_frame_.setZero(n);
  refine_solve_H_.setZero(n, n);
  refine_solve_b_.setZero(n);
  refine_x_.setZero(n);
  refine_llt_.compute(Eigen::MatrixXd::Identity(n, n));  // sizes its storage once
  forward_kinematics(shape_, pose_, &world_);
}

void PersonSolver::whiten(const Observation* obs) {
  observed_ = 0;
  const double skin2 = config_.skin_sigma * config_.skin_sigma;
  const double max2 = config_.max_sigma * config_.max_sigma;
  for (size_t i = 0; i < sites_.size(); ++i) {
    Whitened& w = whitened_[i];
    w.valid = false;
    const Observation& o = obs[i];
    if (!o.valid || !o.position.allFinite() || !o.covariance.allFinite()) continue;
    Mat3 c = 0.5 * (o.covariance + o.covariance.transpose());
    if (c.trace() > 3.0 * max2) continue;  // too uncertain to help: its weight is zero
    c.diagonal().array() += skin2;
    Eigen::LLT<Mat3> llt(c);
    if (llt.info() != Eigen::Success) continue;
    w.inv_l = llt.matrixL().solve(Mat3::Identity());
    w.valid = true;
    ++observed_;
  }
}

void PersonSolver::set_pose(const Pose& pose) {
  pose_ = pose;
  prev_ = pose;
  have_prev_ = true;
  forward_kinematics(shape_, pose_, &world_);
}

void PersonSolver::initial_pose(const Observation* obs, Pose* pose) const {
  *pose = Pose();
  auto find = [&](const char* name) {
    const int i = site_index(sites_, name);
    return (i >= 0 && obs[i].valid) ? i : -1;
  };
  // Facing: the person's left from the shoulders (or the knees/ankles), projected on the floor.
  Vec3 left = Vec3::UnitX();
  for (auto pair : {std::make_pair("left_shoulder", "right_shoulder"), std::make_pair("left_knee", "right_knee"),
                    std::make_pair("left_ankle", "right_ankle")}) {
    const int l = find(pair.first), r = find(pair.second);
    if (l >= 0 && r >= 0) {
      Vec3 d = obs[l].position - obs[r].position;
      d.y() = 0;
      if (d.norm() > 0.05) { left = d.normalized(); break; }
    }
  }
  const double yaw = std::atan2(-left.z(), left.x());
  pose->local[kHips] = Quat(Eigen::AngleAxisd(yaw, Vec3::UnitY()));
  // Root: from the pelvis site if seen, else the mean of what is seen shifted by the template.
  Shape rest_shape = shape_;
  Pose rest;
  rest.local[kHips] = pose->local[kHips];
  WorldPose w;
  forward_kinematics(rest_shape, rest, &w);
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (size_t i = 0; i < sites_.size(); ++i)
    if (obs[i].valid) { sum += obs[i].position - site_position(sites_[i], w); ++n; }
  if (n > 0) pose->root = sum / n;
  const int pelvis = find("pelvis");
  if (pelvis >= 0) pose->root = obs[pelvis].position - w.rotation[kHips] * sites_[pelvis].offset;
}

void PersonSolver::gauss_newton(const Observation* obs, int iterations, const Pose& prev_in, bool damping_only, Pose* pose) {
  const double ws = 1.0 / (config_.smooth_sigma * config_.smooth_sigma);
  const double wt = 1.0 / (config_.translation_smooth_sigma * config_.translation_smooth_sigma);
  const double wr = 1.0 / (config_.rest_sigma * config_.rest_sigma);
  const double wh = 1.0 / (config_.hinge_off_axis_sigma * config_.hinge_off_axis_sigma);
  const double wl = 1.0 / (config_.limit_sigma * config_.limit_sigma);
  WorldPose w;
  for (int it = 0; it < iterations; ++it) {
    const Pose& prev = damping_only ? *pose : prev_in;
    forward_kinematics(shape_, *pose, &w);
    H_.setZero();
    g_.setZero();
    double cost = 0;
    // 1. Sites: r = L^-1 (p - z), J blocks L^-1 * dp/dparam.
    for (size_t i = 0; i < sites_.size(); ++i) {
      if (!whitened_[i].valid) continue;
      const Mat3& Li = whitened_[i].inv_l;
      const Vec3 p = site_position(sites_[i], w);
      const Vec3 r = Li * (p - obs[i].position);
      cost += r.squaredNorm();
      Mat3 A[9];
      int col[9];
      int m = 0;
      A[m] = Li;
      col[m++] = 0;
      for (int c = 0; c < 8 && chains_[i][c] >= 0; ++c) {
        const int k = chains_[i][c];
        const int parent = joint_info(k).parent;
        const Mat3 rp = parent >= 0 ? w.rotation[parent].toRotationMatrix() : Mat3::Identity();
        A[m] = Li * (-skew(p - w.position[k]) * rp);
        col[m++] = 3 + 3 * k;
      }
      for (int a = 0; a < m; ++a) {
        g_.segment<3>(col[a]) += A[a].transpose() * r;
        for (int b = a; b < m; ++b) {
          const Mat3 block = A[a].transpose() * A[b];
          H_.block<3, 3>(col[a], col[b]) += block;
          if (b != a) H_.block<3, 3>(col[b], col[a]) += block.transpose();
        }
      }
    }
    last_cost_ = cost;
    // 2. Root translation smoothness.
    H_.block<3, 3>(0, 0).diagonal().array() += wt;
    g_.segment<3>(0) += wt * (pose->root - prev.root);
    // 3. Per joint: smoothness, rest pull, limits.
    for (int k = 0; k < kJointCount; ++k) {
      const int c = 3 + 3 * k;
      const Vec3 e = log_map(pose->local[k] * prev.local[k].conjugate());
      H_.block<3, 3>(c, c).diagonal().array() += ws;
      g_.segment<3>(c) += ws * e;
      const JointInfo& info = joint_info(k);
      if (k == kHips) continue;  // the hips turn freely in the room
      const Vec3 phi = log_map(pose->local[k]);
      const double wrj = info.rest_sigma > 0 ? 1.0 / (info.rest_sigma * info.rest_sigma) : wr;
      H_.block<3, 3>(c, c).diagonal().array() += wrj;
      g_.segment<3>(c) += wrj * phi;
      if (info.hinge_axis >= 0) {
        const Vec3 a = Vec3::Unit(info.hinge_axis);
        const Mat3 off = Mat3::Identity() - a * a.transpose();
        H_.block<3, 3>(c, c) += wh * off;
        g_.segment<3>(c) += wh * (off * phi);
        const double flex = info.hinge_sign * a.dot(phi);
        double excess = 0;
        if (flex > info.limit_rad) excess = flex - info.limit_rad;
        if (flex < -0.1) excess = flex + 0.1;
        if (excess != 0) {
          H_.block<3, 3>(c, c) += wl * a * a.transpose();
          g_.segment<3>(c) += wl * info.hinge_sign * excess * a;
        }
      } else {
        const double angle = phi.norm();
        if (angle > info.limit_rad) {
          const Vec3 u = phi / angle;
          H_.block<3, 3>(c, c) += wl * u * u.transpose();
          g_.segment<3>(c) += wl * (angle - info.limit_rad) * u;
        }
      }
    }
    // 4. Solve H d = -g and step.
    llt_.compute(H_);
    if (llt_.info() != Eigen::Success) break;
    g_ = -g_;
    llt_.solveInPlace(g_);
    if (!g_.allFinite()) break;
    pose->root += g_.segment<3>(0);
    for (int k = 0; k < kJointCount; ++k) {
      Vec3 d = g_.segment<3>(3 + 3 * k);
      const double n = d.norm();
      if (n > 0.5) d *= 0.5 / n;  // trust region: no step over ~30 degrees
      pose->local[k] = (exp_map(d) * pose->local[k]).normalized();
    }
  }
}

Status PersonSolver::solve(const Observation* obs) {
  if (!calibrated_) return Status(COMOCAP_ERROR_NOT_CALIBRATED, "retarget: the person solver has not been calibrated");
  if (obs == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "retarget: no observations");
  whiten(obs);
  if (!have_prev_) {
    initial_pose(obs, &pose_);
    gauss_newton(obs, config_.calibration_iterations, pose_, true, &pose_);
    prev_ = pose_;
    have_prev_ = true;
  }
  // Constant-velocity start: prev + (prev - prev_prev) would need a third pose; the last pose is
  // the start and the anchor.
  prev_ = pose_;
  gauss_newton(obs, config_.iterations, prev_, false, &pose_);
  forward_kinematics(shape_, pose_, &world_);
  ++frame_count_;
  if (config_.refine_every > 0) refine(obs);
  return Status::ok();
}

// ---- shape ------------------------------------------------------------------------------------

void PersonSolver::accumulate_shape(const Observation* obs, const WorldPose& w, double weight, Eigen::MatrixXd* H,
                                    Eigen::VectorXd* b) const {
  for (size_t i = 0; i < sites_.size(); ++i) {
    if (!whitened_[i].valid) continue;
    const Mat3& Li = whitened_[i].inv_l;
    // p = root + sum_k R_parent(k) bone_k + R_joint offset  ->  A u = z - root.
    Mat3 A[9];
    int col[9];
    int m = 0;
    for (int c = 0; c < 8 && chains_[i][c] >= 0; ++c) {
      const int k = chains_[i][c];
      if (k == kHips) continue;
      A[m] = Li * w.rotation[joint_info(k).parent].toRotationMatrix();
      col[m++] = 3 * (k - 1);
    }
    A[m] = Li * w.rotation[sites_[i].joint].toRotationMatrix();
    col[m++] = kBoneUnknowns + 3 * static_cast<int>(i);
    const Vec3 rhs = Li * (obs[i].position - w.position[kHips]);
    for (int a = 0; a < m; ++a) {
      b->segment<3>(col[a]) += weight * A[a].transpose() * rhs;
      for (int c = 0; c < m; ++c) H->block<3, 3>(col[a], col[c]) += weight * A[a].transpose() * A[c];
    }
  }
}

void PersonSolver::shape_priors(Eigen::MatrixXd* H, Eigen::VectorXd* b) const {
  const double wb = 1.0 / (config_.bone_sigma * config_.bone_sigma);
  for (int k = 1; k < kJointCount; ++k) {
    const int c = 3 * (k - 1);
    H->block<3, 3>(c, c).diagonal().array() += wb;
    b->segment<3>(c) += wb * template_.bone[k];
    // Symmetry: bone_k - M bone_mirror = 0 (each pair once).
    const int m = joint_info(k).mirror;
    if (m > k) {
      const double wsym = 1.0 / (config_.symmetry_sigma * config_.symmetry_sigma);
      const Mat3 M = Vec3(-1, 1, 1).asDiagonal();
      const int cm = 3 * (m - 1);
      H->block<3, 3>(c, c) += wsym * Mat3::Identity();
      H->block<3, 3>(cm, cm) += wsym * Mat3::Identity();  // M^T M = I
      H->block<3, 3>(c, cm) -= wsym * M;
      H->block<3, 3>(cm, c) -= wsym * M;
    }
  }
  for (size_t i = 0; i < sites_.size(); ++i) {
    const int c = kBoneUnknowns + 3 * static_cast<int>(i);
    const double wo = 1.0 / (sites_[i].offset_sigma * sites_[i].offset_sigma);
    H->block<3, 3>(c, c).diagonal().array() += wo;
    b->segment<3>(c) += wo * nominal_offsets_[i];
  }
}

Status PersonSolver::fit_shape(const Eigen::MatrixXd& H, const Eigen::VectorXd& b, double gain) {
  refine_llt_.compute(H);
  if (refine_llt_.info() != Eigen::Success)
    return Status(COMOCAP_ERROR_RUNTIME_FAILURE, "retarget: shape normal equations are not positive definite");
  refine_x_ = b;
  refine_llt_.solveInPlace(refine_x_);
  if (!refine_x_.allFinite()) return Status(COMOCAP_ERROR_RUNTIME_FAILURE, "retarget: shape fit is not finite");
  for (int k = 1; k < kJointCount; ++k)
    shape_.bone[k] = (1 - gain) * shape_.bone[k] + gain * refine_x_.segment<3>(3 * (k - 1));
  for (size_t i = 0; i < sites_.size(); ++i)
    sites_[i].offset = (1 - gain) * sites_[i].offset + gain * refine_x_.segment<3>(kBoneUnknowns + 3 * static_cast<int>(i));
  ++shape_version_;
  return Status::ok();
}

Status PersonSolver::calibrate(const std::vector<Observation>& window, int frames, double height_m) {
  COMOCAP_RETURN_IF_ERROR(config_.validate());
  const size_t S = sites_.size();
  if (frames < 1 || window.size() != static_cast<size_t>(frames) * S)
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "retarget calibrate: window has " + std::to_string(window.size()) +
                                                      " observations, expected frames x " + std::to_string(S) + " sites");
  if (S == 0) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "retarget calibrate: no sites");
  // Size: from the head-to-ankles extent against the template's, at the most upright frame.
  if (!(height_m > 0)) {
    const int head = site_index(sites_, "head"), la = site_index(sites_, "left_ankle"), ra = site_index(sites_, "right_ankle");
    if (head < 0 || la < 0 || ra < 0)
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "retarget calibrate: without head and ankle sites give the height");
    Pose rest;
    WorldPose w;
    forward_kinematics(template_shape(1.75), rest, &w);
    const double template_extent = site_position(sites_[head], w).y() -
                                   0.5 * (site_position(sites_[la], w).y() + site_position(sites_[ra], w).y());
    double best = 0;
    for (int f = 0; f < frames; ++f) {
      const Observation* o = &window[static_cast<size_t>(f) * S];
      if (o[head].valid && o[la].valid && o[ra].valid)
        best = std::max(best, o[head].position.y() - 0.5 * (o[la].position.y() + o[ra].position.y()));
    }
    if (best < 0.5)
      return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "retarget calibrate: no frame in the window shows the head above the ankles");
    height_m = 1.75 * best / template_extent;
  }
  if (!(height_m > 0.5 && height_m < 2.6))
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "retarget calibrate: height " + std::to_string(height_m) + " m is implausible");
  template_ = template_shape(height_m);
  shape_ = template_;
  for (size_t i = 0; i < S; ++i) sites_[i].offset = nominal_offsets_[i];

  std::vector<Pose> poses(frames);
  const int n = kBoneUnknowns + 3 * static_cast<int>(S);
  Eigen::MatrixXd H(n, n);
  Eigen::VectorXd b(n);
  for (int round = 0; round < config_.calibration_rounds; ++round) {
    H.setZero();
    b.setZero();
    for (int f = 0; f < frames; ++f) {
      const Observation* o = &window[static_cast<size_t>(f) * S];
      whiten(o);
      if (round == 0) {
        if (f == 0) initial_pose(o, &poses[0]);
        else poses[f] = poses[f - 1];
      }
      gauss_newton(o, config_.calibration_iterations, poses[f], true, &poses[f]);
      WorldPose w;
      forward_kinematics(shape_, poses[f], &w);
      accumulate_shape(o, w, 1.0, &H, &b);
    }
    // Keep the window's evidence (without priors) as the base of slow refinement.
    refine_H_ = H;
    refine_b_ = b;
    shape_priors(&H, &b);
    COMOCAP_RETURN_IF_ERROR(fit_shape(H, b, 1.0));
  }
  calibrated_ = true;
  pose_ = poses.back();
  prev_ = pose_;
  have_prev_ = true;
  forward_kinematics(shape_, pose_, &world_);
  return Status::ok();
}

void PersonSolver::set_calibration(const Shape& shape, const std::vector<Site>& sites) {
  shape_ = shape;
  template_ = shape;
  for (size_t i = 0; i < sites_.size() && i < sites.size(); ++i) {
    sites_[i].offset = sites[i].offset;
    nominal_offsets_[i] = sites[i].offset;
  }
  refine_H_.setZero();
  refine_b_.setZero();
  ++shape_version_;
  calibrated_ = true;
  have_prev_ = false;
  forward_kinematics(shape_, pose_, &world_);
}

void PersonSolver::refine(const Observation* obs) {
  if (frame_count_ % config_.refine_every == 0) {
    refine_H_frame_.setZero();
    refine_b_frame_.setZero();
    accumulate_shape(obs, world_, 1.0, &refine_H_frame_, &refine_b_frame_);
    refine_H_ = config_.refine_forgetting * refine_H_ + refine_H_frame_;
    refine_b_ = config_.refine_forgetting * refine_b_ + refine_b_frame_;
  }
  if (frame_count_ % config_.refine_solve_every == 0) {
    refine_solve_H_.setZero();
    refine_solve_b_.setZero();
    shape_priors(&refine_solve_H_, &refine_solve_b_);
    refine_solve_H_ += refine_H_;
    refine_solve_b_ += refine_b_;
    (void)fit_shape(refine_solve_H_, refine_solve_b_, config_.refine_gain);  // a failed re-fit keeps the shape
    forward_kinematics(shape_, pose_, &world_);
  }
}

}  // namespace comocap::retarget
