#include "lab/bounds.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

#include "filter/motion_model.hpp"

namespace comocap::sim {

BoundCalculator::BoundCalculator(const Scenario& scenario) {
  const auto& ids = scenario.body_ids();
  body_ = ids.size();
  for (size_t i = 0; i < ids.size(); ++i) slot_[ids[i]] = static_cast<int>(i);
  const auto& env = scenario.env_ids();
  for (size_t e = 0; e < env.size(); ++e) {
    slot_[env[e]] = -1 - static_cast<int>(e);
    env_.push_back(scenario.layout().transceivers[e].position);
  }
  const Eigen::Index n3 = static_cast<Eigen::Index>(3 * body_), n6 = 2 * n3;
  J_ = Eigen::MatrixXd::Zero(n3, n3);
  P_ = Eigen::MatrixXd::Zero(n6, n6);
  g_ = Eigen::VectorXd::Zero(n6);
  x_ = Eigen::VectorXd::Zero(n6);
  active_.assign(body_, 1);
}

int BoundCalculator::slot(uint32_t id) const {
  const auto it = slot_.find(id);
  return it == slot_.end() ? -1000000 : it->second;
}

SnapshotBound BoundCalculator::snapshot(const std::vector<RangeMeasurement>& ranges,
                                        const std::vector<PositionFix>& fixes,
                                        const std::vector<Vec3>& truth) {
  J_.setZero();
  for (const auto& m : ranges) {
    const int a = slot(m.from), b = slot(m.to);
    if (a < -999999 || b < -999999) continue;
    const Vec3 pa = a >= 0 ? truth[static_cast<size_t>(a)] : env_[static_cast<size_t>(-1 - a)];
    const Vec3 pb = b >= 0 ? truth[static_cast<size_t>(b)] : env_[static_cast<size_t>(-1 - b)];
    const Vec3 d = pa - pb;
    const double len = d.norm();
    if (len < 1e-9) continue;
    const Vec3 u = d / len;
    const double w = 1.0 / (m.sigma * m.sigma);
    const Mat3 uu = w * u * u.transpose();
    if (a >= 0) J_.block<3, 3>(3 * a, 3 * a) += uu;
    if (b >= 0) J_.block<3, 3>(3 * b, 3 * b) += uu;
    if (a >= 0 && b >= 0) {
      J_.block<3, 3>(3 * a, 3 * b) -= uu;
      J_.block<3, 3>(3 * b, 3 * a) -= uu;
    }
  }
  for (const auto& f : fixes) {
    const int a = slot(f.transceiver);
    if (a < 0) continue;
    // Information of a fix: its covariance's inverse, through a Cholesky solve.
    J_.block<3, 3>(3 * a, 3 * a) += f.covariance.llt().solve(Mat3::Identity());
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(J_);
  const Eigen::VectorXd& lambda = es.eigenvalues();
  const double cutoff = 1e-9 * std::max(lambda.maxCoeff(), 1e-300);
  SnapshotBound out;
  double trace = 0.0;
  for (Eigen::Index k = 0; k < lambda.size(); ++k) {
    if (lambda(k) <= cutoff) {
      ++out.null_modes;
      continue;
    }
    trace += es.eigenvectors().col(k).squaredNorm() / lambda(k);
  }
  out.rms_m = std::sqrt(trace / static_cast<double>(body_));
  return out;
}

void BoundCalculator::pcrlb_reset(double q, double position_sigma, double velocity_sigma) {
  q_ = q;
  P_.setZero();
  for (size_t b = 0; b < body_; ++b) {
    const Eigen::Index o = static_cast<Eigen::Index>(6 * b);
    P_.block<3, 3>(o, o).diagonal().setConstant(position_sigma * position_sigma);
    P_.block<3, 3>(o + 3, o + 3).diagonal().setConstant(velocity_sigma * velocity_sigma);
  }
  started_ = false;
}

void BoundCalculator::pcrlb_step(double t, const std::vector<RangeMeasurement>& ranges,
                                 const std::vector<PositionFix>& fixes,
                                 const std::vector<Vec3>& truth) {
  if (started_ && t > t_) filter::predict_in_place(x_, P_, t - t_, q_, active_.data());
  started_ = true;
  t_ = t;
  auto scalar = [&](int a, const Vec3& ua, int b, const Vec3& ub, double variance) {
    g_.noalias() = P_.middleCols<3>(6 * a) * ua;
    if (b >= 0) g_.noalias() += P_.middleCols<3>(6 * b) * ub;
    double s = ua.dot(g_.segment<3>(6 * a)) + variance;
    if (b >= 0) s += ub.dot(g_.segment<3>(6 * b));
    g_ /= std::sqrt(s);
    P_.noalias() -= g_ * g_.transpose();
  };
  for (const auto& m : ranges) {
    const int a = slot(m.from), b = slot(m.to);
    if (a < -999999 || b < -999999) continue;
    const Vec3 pa = a >= 0 ? truth[static_cast<size_t>(a)] : env_[static_cast<size_t>(-1 - a)];
    const Vec3 pb = b >= 0 ? truth[static_cast<size_t>(b)] : env_[static_cast<size_t>(-1 - b)];
    const Vec3 d = pa - pb;
    const double len = d.norm();
    if (len < 1e-9) continue;
    const Vec3 u = d / len;
    const double var = m.sigma * m.sigma;
    if (a >= 0 && b >= 0) {
      scalar(a, u, b, -u, var);
    } else if (a >= 0) {
      scalar(a, u, -1, Vec3::Zero(), var);
    } else if (b >= 0) {
      scalar(b, -u, -1, Vec3::Zero(), var);
    }
  }
  for (const auto& f : fixes) {
    const int a = slot(f.transceiver);
    if (a < 0) continue;
    // Whitened rows L^-1 (R = L L^T) are independent unit-variance scalar measurements.
    const Mat3 Linv = f.covariance.llt().matrixL().solve(Mat3::Identity());
    for (int k = 0; k < 3; ++k) scalar(a, Linv.row(k).transpose(), -1, Vec3::Zero(), 1.0);
  }
  filter::mirror_lower(P_);
}

double BoundCalculator::pcrlb_rms_m() const {
  double trace = 0.0;
  for (size_t b = 0; b < body_; ++b) trace += P_.block<3, 3>(static_cast<Eigen::Index>(6 * b), static_cast<Eigen::Index>(6 * b)).trace();
  return std::sqrt(trace / static_cast<double>(body_));
}

}  // namespace comocap::sim
