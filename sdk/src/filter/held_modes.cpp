#include "filter/held_modes.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

#include "filter/motion_model.hpp"

namespace comocap::filter {

namespace {
// A rotation angle (rad) under this is taken by the series of the rigid motion, not its closed
// form (which divides by the angle's powers).
constexpr double kSmallRotation = 1e-9;
// A weak twist direction left with a norm under this after its projection off the earlier ones
// depends on them: it adds nothing to the subspace.
constexpr double kDependentDirection = 1e-9;

Mat3 skew3(const Vec3& v) {
  Mat3 s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}
// The rigid motion exp(twist) applied to p, twist [v; w] about the room origin (a screw: for
// v = c x w, the rotation by |w| about the axis through c).
Vec3 apply_twist(const Eigen::Matrix<double, 6, 1>& twist, const Vec3& p) {
  const Vec3 v = twist.head<3>(), w = twist.tail<3>();
  const double th = w.norm();
  const Mat3 W = skew3(w);
  Mat3 R = Mat3::Identity(), V = Mat3::Identity();
  if (th > kSmallRotation) {
    R += std::sin(th) / th * W + (1.0 - std::cos(th)) / (th * th) * W * W;
    V += (1.0 - std::cos(th)) / (th * th) * W + (th - std::sin(th)) / (th * th * th) * W * W;
  } else {
    R += W + 0.5 * W * W;
    V += 0.5 * W + W * W / 6.0;
  }
  return R * p + V * v;
}
}  // namespace

void HeldModes::reset(size_t users, bool rigid_users) {
  rigid_ = rigid_users;
  weak_.assign(users, WeakModes());
  weak_centroid_.assign(users, Vec3::Zero());
  held_noise_.assign(users, Eigen::Matrix<double, 6, 6>::Zero());
  held_.assign(users, Eigen::Matrix<double, 12, 12>::Zero());
  held_rank_.assign(users, 0);
}

void HeldModes::find(ObservabilityMonitor& monitor, const FilterState& state, double now) {
  if (!rigid_) return;
  const size_t users = state.users();
  state.user_centroids(&weak_centroid_);
  monitor.weak_modes(now, weak_centroid_, &weak_);
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  for (size_t u = 0; u < users; ++u) {
    const WeakModes& w = weak_[u];
    if (w.count == 0) {
      held_rank_[u] = 0;
      held_[u].setZero();
      held_noise_[u].setZero();
      continue;
    }
    // The weak twists about the room origin ([dt; dw] = T [dt'; dw'] about the centre), made
    // orthonormal.
    Mat6 T = Mat6::Identity();
    T.block<3, 3>(0, 3) = skew3(w.centre);
    Mat6 B = Mat6::Zero();
    B.leftCols(w.count) = T * w.basis.leftCols(w.count);
    int rank = 0;
    for (int m = 0; m < w.count; ++m) {
      for (int pass = 0; pass < 2; ++pass) {
        for (int i = 0; i < rank; ++i) B.col(m) -= B.col(i).dot(B.col(m)) * B.col(i);
      }
      const double n1 = B.col(m).norm();
      if (!(n1 > kDependentDirection)) continue;
      B.col(rank) = B.col(m) / n1;
      ++rank;
    }
    B.rightCols(6 - rank).setZero();
    // Keep what was held within the current weak subspace (it starts at zero when the modes
    // become weak: until then the filter's own covariance covered them).
    const Mat6 Pi = B.leftCols(rank) * B.leftCols(rank).transpose();
    if (held_rank_[u] > 0) {
      for (int i = 0; i < 2; ++i) {
        for (int j = 0; j < 2; ++j) held_[u].block<6, 6>(6 * i, 6 * j) = Pi * held_[u].block<6, 6>(6 * i, 6 * j) * Pi;
      }
    } else {
      held_[u].setZero();
    }
    held_rank_[u] = rank;
    // The PV model's noise on the group's rigid motion: the least-squares twist of independent
    // per-transceiver accelerations of density q has density q A^-1, A = sum_i J_i^T J_i with
    // J_i = [I, -[p_i]x]; restricted to the weak subspace: W (W^T A^-1 W) W^T (Cholesky solves).
    Mat6 A = Mat6::Zero();
    for (size_t v = 0; v < users; ++v) {
      if (weak_[v].group != w.group) continue;
      for (int k = 0; k < state.user_count[v]; ++k) {
        const int b = state.user_first[v] + k;
        if (!state.initialised[static_cast<size_t>(b)]) continue;
        Eigen::Matrix<double, 3, 6> J;
        J << Mat3::Identity(), -skew3(state.x.segment<3>(6 * b));
        A.noalias() += J.transpose() * J;
      }
    }
    Eigen::LLT<Mat6> llt(A);
    held_noise_[u].setZero();
    if (llt.info() == Eigen::Success && rank > 0) {
      const Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 6> X = llt.solve(B.leftCols(rank));
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6> S = B.leftCols(rank).transpose() * X;
      S = (0.5 * (S + S.transpose())).eval();
      held_noise_[u] = B.leftCols(rank) * S * B.leftCols(rank).transpose();
    }
  }
}

void HeldModes::grow(double dt, double q) {
  if (!(dt > 0.0)) return;
  const Mat2 qa = axis_process_noise(q, dt);
  for (size_t u = 0; u < held_.size(); ++u) {
    if (held_rank_[u] == 0) continue;
    Eigen::Matrix<double, 12, 12>& S = held_[u];
    // [twist; rate] under the constant-rate model: Phi = [I dt I; 0 I], then the noise.
    Eigen::Matrix<double, 12, 12> F = Eigen::Matrix<double, 12, 12>::Identity();
    F.block<6, 6>(0, 6) = dt * Eigen::Matrix<double, 6, 6>::Identity();
    S = (F * S * F.transpose()).eval();
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 2; ++j) S.block<6, 6>(6 * i, 6 * j) += qa(i, j) * held_noise_[u];
    }
    S = (0.5 * (S + S.transpose())).eval();
  }
}

Mat3 HeldModes::position_covariance(const FilterState& state, int body) const {
  if (!rigid_) return Mat3::Zero();
  const size_t u = static_cast<size_t>(state.body[static_cast<size_t>(body)].user);
  if (held_rank_[u] == 0) return Mat3::Zero();
  // The transceiver's spread under the held twist, by sigma points through the exact rigid
  // motion (so that the chord of a rotation about the anchor, not only its tangent, is covered):
  // the mean square about the estimate over +-sqrt(m) times the factor's columns.
  const Eigen::Matrix<double, 6, 6> S = held_[u].topLeftCorner<6, 6>();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(S);
  const Vec3 p = state.x.segment<3>(6 * body);
  int m = 0;
  for (int i = 0; i < 6; ++i) m += es.eigenvalues()(i) > 0.0 ? 1 : 0;
  if (m == 0) return Mat3::Zero();
  Mat3 c = Mat3::Zero();
  for (int i = 0; i < 6; ++i) {
    const double l = es.eigenvalues()(i);
    if (!(l > 0.0)) continue;
    const Eigen::Matrix<double, 6, 1> col = std::sqrt(m * l) * es.eigenvectors().col(i);
    for (double sgn : {1.0, -1.0}) {
      const Vec3 d = apply_twist(sgn * col, p) - p;
      c.noalias() += d * d.transpose();
    }
  }
  return c / (2.0 * m);
}

}  // namespace comocap::filter
