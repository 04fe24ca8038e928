// The reference filter of the tracker's tests: a plain dense EKF, written from the paper and a
// textbook, with the full aggregate A, Q and P and the Joseph form (tests/filter/tracker_test.cpp
// checks filter::Tracker against it to 1e-9). Not fast, not for use; the benchmarks' competent
// dense baselines are lab/dense_baseline.hpp.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <vector>

#include "core/types.hpp"
#include "filter/motion_model.hpp"
#include "filter/tracker.hpp"
#include "lab/filter_scene.hpp"

namespace comocap::lab {

struct TextbookEkf {
  filter::Method method;
  int users;
  double q;
  std::vector<int> body_user;
  std::map<uint32_t, int> body_of;
  std::map<uint32_t, Vec3> env;
  Eigen::VectorXd x;
  Eigen::MatrixXd P;
  uint64_t steps = 0;

  TextbookEkf(const testing::Scene& s, filter::Method m, double q_in) : method(m), q(q_in) {
    users = static_cast<int>(s.rig.users().size());
    body_user = s.body_user;
    for (size_t i = 0; i < s.body_ids.size(); ++i) body_of[s.body_ids[i]] = static_cast<int>(i);
    for (size_t e = 0; e < s.env_ids.size(); ++e) env[s.env_ids[e]] = s.env_pos[e];
    const int n = static_cast<int>(s.body_ids.size());
    x = Eigen::VectorXd::Zero(6 * n);
    P = Eigen::MatrixXd::Zero(6 * n, 6 * n);
  }

  void predict(double dt) {  // eqs 4-5 with the full aggregate A and Q
    const Eigen::Index n = x.size() / 6;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(x.size(), x.size()), Q = A;
    for (Eigen::Index i = 0; i < n; ++i) {
      A.block<6, 6>(6 * i, 6 * i) = filter::transceiver_transition(dt);
      Q.block<6, 6>(6 * i, 6 * i) = filter::transceiver_process_noise(q, dt);
    }
    x = A * x;
    P = A * P * A.transpose() + Q;
  }

  bool involves(const RangeMeasurement& m, int user) const {
    auto a = body_of.find(m.from), b = body_of.find(m.to);
    return (a != body_of.end() && body_user[a->second] == user) ||
           (b != body_of.end() && body_user[b->second] == user);
  }

  void drop_reference_blocks(int target) {
    if (users <= 2) return;
    for (size_t i = 0; i < body_user.size(); ++i) {
      for (size_t j = 0; j < body_user.size(); ++j) {
        const int u = body_user[i], v = body_user[j];
        if (u != v && u != target && v != target) P.block<6, 6>(6 * i, 6 * j).setZero();
      }
    }
  }

  void update(const RangeMeasurement& m, int target) {
    auto pos = [&](uint32_t id) -> Vec3 {
      auto it = body_of.find(id);
      return it != body_of.end() ? Vec3(x.segment<3>(6 * it->second)) : env.at(id);
    };
    const Vec3 d = pos(m.from) - pos(m.to);
    const double r = d.norm();
    Eigen::RowVectorXd H = Eigen::RowVectorXd::Zero(x.size());  // eq 15, one row
    if (body_of.count(m.from)) H.segment<3>(6 * body_of[m.from]) = d.transpose() / r;
    if (body_of.count(m.to)) H.segment<3>(6 * body_of[m.to]) = -d.transpose() / r;
    const double R = m.sigma * m.sigma;
    const double S = (H * P * H.transpose())(0, 0) + R;
    const Eigen::VectorXd K = P * H.transpose() / S;
    x += K * (m.range - r);  // eq 16
    const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(x.size(), x.size()) - K * H;
    P = IKH * P * IKH.transpose() + K * R * K.transpose();  // Joseph form
    if (target >= 0) drop_reference_blocks(target);
  }

  // One step of simultaneous measurements, in the tracker's documented order.
  void step(const std::vector<RangeMeasurement>& ms) {
    ++steps;
    if (method == filter::Method::Joint) {
      for (const auto& m : ms) update(m, -1);
      return;
    }
    std::vector<bool> done(ms.size(), false);
    for (int k = 0; k < users; ++k) {
      const int target = static_cast<int>((steps + static_cast<uint64_t>(k)) % static_cast<uint64_t>(users));
      drop_reference_blocks(target);
      for (size_t i = 0; i < ms.size(); ++i) {
        if (done[i] || !involves(ms[i], target)) continue;
        done[i] = true;
        update(ms[i], target);
      }
    }
  }
};

}  // namespace comocap::lab
