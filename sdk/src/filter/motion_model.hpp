// The position-velocity (PV) motion model of the paper, eqs 1 and 6-9.
//
// Paper order per transceiver is [x, x', y, y', z, z'] (eq 1). We store [x, y, z, x', y', z']: the
// same model under a fixed permutation, so that position and velocity are contiguous 3-vectors.
// Per axis the 2x2 blocks are exactly eqs 6-9:
//   A = [1 dt; 0 1],  Q = q [dt^3/3  dt^2/2; dt^2/2  dt].
#pragma once

#include <Eigen/Core>

namespace comocap::filter {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat2 = Eigen::Matrix2d;

// Eq 6: the per-axis transition.
inline Mat2 axis_transition(double dt) {
  Mat2 a;
  a << 1.0, dt, 0.0, 1.0;
  return a;
}

// Eqs 7-9: the per-axis process noise for spectral density q.
inline Mat2 axis_process_noise(double q, double dt) {
  Mat2 m;
  m(0, 0) = q * dt * dt * dt / 3.0;
  m(0, 1) = m(1, 0) = q * dt * dt / 2.0;
  m(1, 1) = q * dt;
  return m;
}

// The 6x6 transition of one transceiver in [p, v] order.
inline Mat6 transceiver_transition(double dt) {
  Mat6 a = Mat6::Identity();
  a.block<3, 3>(0, 3).diagonal().setConstant(dt);
  return a;
}

// The 6x6 process noise of one transceiver in [p, v] order.
inline Mat6 transceiver_process_noise(double q, double dt) {
  const Mat2 qa = axis_process_noise(q, dt);
  Mat6 m = Mat6::Zero();
  m.block<3, 3>(0, 0).diagonal().setConstant(qa(0, 0));
  m.block<3, 3>(0, 3).diagonal().setConstant(qa(0, 1));
  m.block<3, 3>(3, 0).diagonal().setConstant(qa(1, 0));
  m.block<3, 3>(3, 3).diagonal().setConstant(qa(1, 1));
  return m;
}

// Eqs 4-5 applied in place to a state x and covariance P made of n transceivers of 6 states each,
// without forming the block-diagonal aggregate A: row p_i += dt * row v_i, then the same for
// columns, then Q on the diagonal blocks of the transceivers marked active. O(N^2), no allocation.
// P is kept exactly symmetric (the lower triangle is mirrored).
void predict_in_place(Eigen::Ref<Eigen::VectorXd> x, Eigen::Ref<Eigen::MatrixXd> P, double dt,
                      double q, const unsigned char* active);

// Copies the lower triangle of P onto the upper one.
void mirror_lower(Eigen::Ref<Eigen::MatrixXd> P);

}  // namespace comocap::filter
