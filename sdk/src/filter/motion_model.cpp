#include "filter/motion_model.hpp"

namespace comocap::filter {

void mirror_lower(Eigen::Ref<Eigen::MatrixXd> P) {
  const Eigen::Index n = P.rows();
  for (Eigen::Index j = 1; j < n; ++j) {
    for (Eigen::Index i = 0; i < j; ++i) P(i, j) = P(j, i);
  }
}

void predict_in_place(Eigen::Ref<Eigen::VectorXd> x, Eigen::Ref<Eigen::MatrixXd> P, double dt,
                      double q, const unsigned char* active) {
  if (dt == 0.0) return;
  const Eigen::Index n = x.size() / 6;
  for (Eigen::Index i = 0; i < n; ++i) x.segment<3>(6 * i) += dt * x.segment<3>(6 * i + 3);
  // P <- A (P A^T): the column pass (col p_i += dt col v_i) is P A^T, the row pass then applies A.
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) P.col(6 * i + k) += dt * P.col(6 * i + 3 + k);
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) P.row(6 * i + k) += dt * P.row(6 * i + 3 + k);
  }
  const Mat6 qb = transceiver_process_noise(q, dt);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (active == nullptr || active[i]) P.block<6, 6>(6 * i, 6 * i) += qb;
  }
  mirror_lower(P);
}

}  // namespace comocap::filter
