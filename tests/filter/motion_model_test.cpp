// The PV model against eqs 6-9, and the in-place prediction against the dense A P A^T + Q.
#include "filter/motion_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <random>

namespace comocap::filter {
namespace {

TEST(MotionModel, AxisTransitionIsEq6) {
  for (double dt : {0.0, 1.0 / 120.0, 0.01, 0.5, 2.0}) {
    const Mat2 a = axis_transition(dt);
    EXPECT_EQ(a(0, 0), 1.0);
    EXPECT_EQ(a(0, 1), dt);
    EXPECT_EQ(a(1, 0), 0.0);
    EXPECT_EQ(a(1, 1), 1.0);
  }
}

TEST(MotionModel, AxisProcessNoiseIsEqs7To9) {
  for (double q : {0.1, 10.0}) {
    for (double dt : {1.0 / 120.0, 0.01, 0.5, 2.0}) {
      const Mat2 m = axis_process_noise(q, dt);
      EXPECT_DOUBLE_EQ(m(0, 0), q * dt * dt * dt / 3.0);  // eq 7
      EXPECT_DOUBLE_EQ(m(0, 1), q * dt * dt / 2.0);       // eq 8
      EXPECT_DOUBLE_EQ(m(1, 0), m(0, 1));
      EXPECT_DOUBLE_EQ(m(1, 1), q * dt);                  // eq 9
      // A valid covariance: positive definite for dt > 0.
      EXPECT_GT(m.determinant(), 0.0);
    }
  }
}

TEST(MotionModel, TransceiverBlocksArePermutedAxisBlocks) {
  // [x, y, z, x', y', z'] is a permutation of the paper's [x, x', y, y', z, z'] (eq 1).
  const double q = 3.0, dt = 0.02;
  Eigen::Matrix<double, 6, 6> perm = Eigen::Matrix<double, 6, 6>::Zero();
  for (int a = 0; a < 3; ++a) {
    perm(a, 2 * a) = 1.0;          // position of axis a
    perm(3 + a, 2 * a + 1) = 1.0;  // velocity of axis a
  }
  Eigen::Matrix<double, 6, 6> a_paper = Eigen::Matrix<double, 6, 6>::Zero(), q_paper = a_paper;
  for (int a = 0; a < 3; ++a) {
    a_paper.block<2, 2>(2 * a, 2 * a) = axis_transition(dt);
    q_paper.block<2, 2>(2 * a, 2 * a) = axis_process_noise(q, dt);
  }
  EXPECT_TRUE((perm * a_paper * perm.transpose()).isApprox(transceiver_transition(dt)));
  EXPECT_TRUE((perm * q_paper * perm.transpose()).isApprox(transceiver_process_noise(q, dt)));
}

TEST(MotionModel, InPlacePredictMatchesDenseProduct) {
  const int n = 5;  // transceivers
  const double q = 2.0;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> nd;
  Eigen::MatrixXd R(6 * n, 6 * n);
  for (Eigen::Index i = 0; i < R.size(); ++i) R.data()[i] = nd(rng);
  const Eigen::MatrixXd P0 = R * R.transpose() + Eigen::MatrixXd::Identity(6 * n, 6 * n);
  Eigen::VectorXd x0(6 * n);
  for (Eigen::Index i = 0; i < x0.size(); ++i) x0(i) = nd(rng);
  std::vector<unsigned char> active(n, 1);
  active[2] = 0;  // an uninitialised transceiver gets no process noise
  for (double dt : {1.0 / 120.0, 0.1, 1.5}) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(6 * n, 6 * n), Q = A;
    for (int i = 0; i < n; ++i) {
      A.block<6, 6>(6 * i, 6 * i) = transceiver_transition(dt);
      if (active[i]) Q.block<6, 6>(6 * i, 6 * i) = transceiver_process_noise(q, dt);
    }
    Eigen::VectorXd x = x0;
    Eigen::MatrixXd P = P0;
    predict_in_place(x, P, dt, q, active.data());
    EXPECT_TRUE(x.isApprox(A * x0, 1e-14));                              // eq 4
    EXPECT_TRUE(P.isApprox(A * P0 * A.transpose() + Q, 1e-13));          // eq 5
    EXPECT_EQ((P - P.transpose()).cwiseAbs().maxCoeff(), 0.0);           // exactly symmetric
  }
}

}  // namespace
}  // namespace comocap::filter
