// Synthetic scenes for filter tests: users whose transceivers move exactly as the PV model says
// (white-noise acceleration of spectral density q), rooms of anchors, and noisy ranges. The
// textbook EKF (lab/textbook_ekf.hpp) is built on them.
#pragma once

#include <Eigen/Cholesky>
#include <random>
#include <vector>

#include "core/rig.hpp"
#include "filter/motion_model.hpp"

namespace comocap::testing {

struct Scene {
  Rig rig;
  std::vector<uint32_t> body_ids;  // rig order of body transceivers
  std::vector<uint32_t> env_ids;
  std::vector<Vec3> env_pos;
  std::vector<int> body_user;      // user index per body
};

// users x per_user body transceivers (ids user*100 + k), four anchors (ids 1000+) at room corners.
inline Scene make_scene(int users, int per_user, int anchors = 4) {
  Scene s;
  const Vec3 corners[8] = {{-3, 0.2, -3}, {3, 2.5, -3}, {3, 0.2, 3}, {-3, 2.5, 3},
                           {-3, 2.5, -3}, {3, 0.2, -3}, {3, 2.5, 3}, {-3, 0.2, 3}};
  for (int u = 0; u < users; ++u) {
    s.rig.add_user({static_cast<uint32_t>(u + 1), "user" + std::to_string(u)});
    for (int k = 0; k < per_user; ++k) {
      TransceiverDesc t;
      t.id = static_cast<uint32_t>((u + 1) * 100 + k);
      t.user = static_cast<uint32_t>(u + 1);
      s.rig.add_transceiver(t);
      s.body_ids.push_back(t.id);
      s.body_user.push_back(u);
    }
  }
  for (int e = 0; e < anchors; ++e) {
    TransceiverDesc t;
    t.id = static_cast<uint32_t>(1000 + e);
    t.position = corners[e];
    s.rig.add_transceiver(t);
    s.env_ids.push_back(t.id);
    s.env_pos.push_back(t.position);
  }
  return s;
}

// Positions and velocities of every body transceiver, advanced by the PV model with noise q.
struct Truth {
  std::vector<Vec3> p, v;
};

inline Truth initial_truth(const Scene& s) {
  Truth t;
  for (size_t i = 0; i < s.body_ids.size(); ++i) {
    const int u = s.body_user[i];
    const double k = static_cast<double>(i % 13);
    t.p.push_back(Vec3(-1.0 + 2.0 * u + 0.15 * std::cos(k), 0.3 + 0.12 * k, 0.3 * std::sin(k) + 0.2 * u));
    t.v.push_back(Vec3(u == 0 ? 0.3 : -0.3, 0.0, 0.05));
  }
  return t;
}

inline void step_truth(Truth* t, double q, double dt, std::mt19937_64& rng) {
  // Exact discretisation: per axis [p v] gets noise with covariance eqs 7-9.
  const filter::Mat2 Q = filter::axis_process_noise(q, dt);
  const Eigen::Matrix2d L = Q.llt().matrixL();
  std::normal_distribution<double> n01(0.0, 1.0);
  for (size_t i = 0; i < t->p.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector2d w = L * Eigen::Vector2d(n01(rng), n01(rng));
      t->p[i](a) += dt * t->v[i](a) + w(0);
      t->v[i](a) += w(1);
    }
  }
}

// Every pair (body-env, body-body) with Gaussian noise sigma, at time `time`.
inline std::vector<RangeMeasurement> all_ranges(const Scene& s, const Truth& t, double time,
                                               double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<RangeMeasurement> out;
  for (size_t i = 0; i < s.body_ids.size(); ++i) {
    for (size_t e = 0; e < s.env_ids.size(); ++e) {
      out.push_back({time, s.body_ids[i], s.env_ids[e], (t.p[i] - s.env_pos[e]).norm() + noise(rng), sigma, 0});
    }
    for (size_t j = i + 1; j < s.body_ids.size(); ++j) {
      out.push_back({time, s.body_ids[i], s.body_ids[j], (t.p[i] - t.p[j]).norm() + noise(rng), sigma, 0});
    }
  }
  return out;
}

}  // namespace comocap::testing
