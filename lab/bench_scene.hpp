// Synthetic rooms of walking people for the filter benchmark: bodies of 13 transceivers laid
// out like the paper's Figure 2 (head, torso, limbs) that walk, sway and swing their arms, room
// anchors at corners, and the two measurement schedules (all pairs per cycle, acoustic
// broadcast with time of flight). Deterministic for a seed.
#pragma once

#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/rig.hpp"
#include "filter/tracker.hpp"
#include "motion/motion.hpp"
#include "motion/placement.hpp"

namespace comocap::bench {

struct Room {
  Rig rig;
  int users = 0, per_user = 13;
  std::vector<uint32_t> body_ids, env_ids;
  std::vector<Vec3> env_pos;
};

inline uint32_t body_id(int user, int k) { return static_cast<uint32_t>(1000 * (user + 1) + k); }

// Anchor e (0-7) of the walkers' room: corners of an 8 m x 8 m room at 0.3 m and 2.7 m; the first
// four alternate heights (not coplanar).
inline Vec3 room_corner(int e) {
  static const Vec3 kCorners[8] = {{-4, 0.3, -4}, {4, 2.7, -4}, {4, 0.3, 4},  {-4, 2.7, 4},
                                   {-4, 2.7, -4}, {4, 0.3, -4}, {4, 2.7, 4}, {-4, 0.3, 4}};
  return kCorners[e];
}

inline Room make_room(int users, int anchors) {
  Room r;
  r.users = users;
  for (int u = 0; u < users; ++u) {
    r.rig.add_user({static_cast<uint32_t>(u + 1), "user" + std::to_string(u + 1)});
    for (int k = 0; k < r.per_user; ++k) {
      TransceiverDesc t;
      t.id = body_id(u, k);
      t.user = static_cast<uint32_t>(u + 1);
      r.rig.add_transceiver(t);
      r.body_ids.push_back(t.id);
    }
  }
  for (int e = 0; e < anchors; ++e) {
    TransceiverDesc t;
    t.id = static_cast<uint32_t>(100 + e);
    t.position = room_corner(e);
    r.rig.add_transceiver(t);
    r.env_ids.push_back(t.id);
    r.env_pos.push_back(t.position);
  }
  return r;
}

// Transceiver k of user u at time t: a walker on a circle of its own, with body sway and arm swing.
inline Vec3 body_point(int users, int u, int k, double t) {
  static const double kOffsets[13][3] = {
      {0.00, 1.75, 0.00},  {0.00, 1.45, 0.05},  {0.00, 1.10, 0.08},  {-0.20, 1.45, 0.00},
      {0.20, 1.45, 0.00},  {-0.25, 1.15, 0.00}, {0.25, 1.15, 0.00},  {-0.28, 0.85, 0.05},
      {0.28, 0.85, 0.05},  {-0.10, 0.50, 0.00}, {0.10, 0.50, 0.00},  {-0.10, 0.08, 0.05},
      {0.10, 0.08, 0.05}};
  const double phase = 2.0 * M_PI * u / std::max(users, 1);
  const double radius = users <= 2 ? 0.9 : 1.0 + 0.35 * users;
  const double w = 0.25;  // rad/s around the room
  const double a = phase + w * t;
  const Vec3 centre(radius * std::cos(a), 0.0, radius * std::sin(a));
  const double heading = a + M_PI / 2.0;
  const double swing = (k >= 5 && k <= 8) ? 0.15 * std::sin(4.0 * t + k) : 0.0;
  const double step = (k >= 9) ? 0.10 * std::sin(4.0 * t + (k % 2) * M_PI) : 0.0;
  const double lx = kOffsets[k][0], ly = kOffsets[k][1] + 0.02 * std::sin(8.0 * t),
               lz = kOffsets[k][2] + swing + step;
  const double c = std::cos(heading), s = std::sin(heading);
  return centre + Vec3(c * lx + s * lz, ly, -s * lx + c * lz);
}

inline void truth_at(const Room& r, double t, std::vector<Vec3>* out) {
  out->resize(r.body_ids.size());
  for (int u = 0; u < r.users; ++u)
    for (int k = 0; k < r.per_user; ++k) (*out)[static_cast<size_t>(u * r.per_user + k)] = body_point(r.users, u, k, t);
}

// A synthetic motion for the simulator (sim::Scenario): `users` people (named by user_name(u)),
// each wearing the named `points`, sampled at i / rate for i = 0 .. duration * rate from
// point(u, k, t) (k indexes `points`). No skeleton: the points are attached to no joint.
template <class Name, class Point>
sim::MotionSet sampled_motion(const std::string& origin, int users, double duration, double rate,
                              const std::vector<std::string>& points, Name user_name, Point point) {
  sim::MotionSet m;
  m.origin = origin;
  const int n = static_cast<int>(std::lround(duration * rate));
  for (int i = 0; i <= n; ++i) m.times.push_back(i / rate);
  for (int u = 0; u < users; ++u) {
    sim::MotionUser mu;
    mu.name = user_name(u);
    mu.points = points;
    mu.point_joint.assign(points.size(), -1);
    for (double t : m.times) {
      for (size_t k = 0; k < points.size(); ++k) mu.point_samples.push_back(point(u, static_cast<int>(k), t));
    }
    m.users.push_back(std::move(mu));
  }
  return m;
}

// The same walkers for the simulator: `users` people for `duration` s sampled at `rate` Hz, each
// wearing the sites of `placement` that the walkers' 13 points carry. The 13 points are the
// default placement's sites in its order (head, chest, pelvis, shoulders, elbows, wrists, knees,
// ankles), so a placement of a subset of those names (tools/comocap/data/upper_body_8.json) picks
// those points; another name is an INVALID_ARGUMENT naming it.
inline Status walkers_motion(int users, double duration, double rate, const sim::Placement& placement,
                             sim::MotionSet* out) {
  const sim::Placement all = sim::default_placement();
  std::vector<int> k_of;
  std::vector<std::string> names;
  for (const auto& site : placement.sites) {
    int k = -1;
    for (size_t j = 0; j < all.sites.size(); ++j) k = all.sites[j].name == site.name ? static_cast<int>(j) : k;
    if (k < 0) return {COMOCAP_ERROR_INVALID_ARGUMENT, placement.origin + ": the walkers carry no site \"" + site.name + "\""};
    k_of.push_back(k);
    names.push_back(site.name);
  }
  *out = sampled_motion(
      "synthetic walkers (bench_scene.hpp)", users, duration, rate, names,
      [](int u) { return "walker" + std::to_string(u + 1); },
      [&](int u, int k, double t) { return body_point(users, u, k_of[static_cast<size_t>(k)], t); });
  return Status::ok();
}

// The walkers' room for the simulator: its first `anchors` corners (room_corner).
inline sim::Layout walkers_layout(int anchors) {
  sim::Layout l;
  l.name = "walkers-room" + std::to_string(anchors);
  for (int e = 0; e < anchors; ++e) l.transceivers.push_back({"corner" + std::to_string(e + 1), room_corner(e)});
  return l;
}

// A tracker for the room, every body transceiver started at its true position at t = 0 (1 cm,
// 0.3 m/s), as the benchmarks compare filters after the start, not their initialisation.
inline std::unique_ptr<filter::Tracker> started_tracker(const Room& room, filter::TrackerConfig config) {
  config.max_pending = 1u << 20;
  std::unique_ptr<filter::Tracker> t;
  const Status s = filter::Tracker::create(room.rig, config, &t);
  if (!s) throw std::runtime_error(s.message());
  std::vector<Vec3> p;
  truth_at(room, 0.0, &p);
  for (size_t i = 0; i < p.size(); ++i) t->set_initial_state(room.body_ids[i], p[i], Vec3::Zero(), 0.01, 0.3);
  return t;
}

// All pairs at time t (the paper's schedule): body-env and body-body, noise sigma.
inline void all_pairs(const Room& r, double t, double sigma, std::mt19937_64& rng,
                      std::vector<RangeMeasurement>* out) {
  std::normal_distribution<double> n(0.0, sigma);
  std::vector<Vec3> p;
  truth_at(r, t, &p);
  out->clear();
  for (size_t i = 0; i < p.size(); ++i) {
    for (size_t e = 0; e < r.env_pos.size(); ++e)
      out->push_back({t, r.body_ids[i], r.env_ids[e], (p[i] - r.env_pos[e]).norm() + n(rng), sigma, 0});
    for (size_t j = i + 1; j < p.size(); ++j)
      out->push_back({t, r.body_ids[i], r.body_ids[j], (p[i] - p[j]).norm() + n(rng), sigma, 0});
  }
}

// Acoustic broadcast between t0 and t1: every transceiver (body and room) fires at `rate` Hz in
// its own slot; every other transceiver hears it after the time of flight (343 m/s), and the
// range is stamped at reception.
inline void broadcast(const Room& r, double t0, double t1, double rate, double sigma, std::mt19937_64& rng,
                      std::vector<RangeMeasurement>* out) {
  std::normal_distribution<double> n(0.0, sigma);
  const size_t nb = r.body_ids.size(), ne = r.env_ids.size(), nt = nb + ne;
  const double period = 1.0 / rate, slot = period / static_cast<double>(nt);
  out->clear();
  std::vector<Vec3> p;
  const long first = static_cast<long>(std::ceil(t0 / slot)), last = static_cast<long>(std::floor(t1 / slot - 1e-9));
  for (long s = first; s <= last; ++s) {
    const double tf = s * slot;
    const size_t tx = static_cast<size_t>(s % static_cast<long>(nt));
    truth_at(r, tf, &p);
    const uint32_t idtx = tx < nb ? r.body_ids[tx] : r.env_ids[tx - nb];
    auto position = [&](size_t i, double t) {
      return i < nb ? body_point(r.users, static_cast<int>(i) / r.per_user, static_cast<int>(i) % r.per_user, t)
                    : r.env_pos[i - nb];
    };
    for (size_t rx = 0; rx < nt; ++rx) {
      if (rx == tx || (tx >= nb && rx >= nb)) continue;
      const Vec3 ptx = tx < nb ? p[tx] : r.env_pos[tx - nb];
      const Vec3 prx = rx < nb ? p[rx] : r.env_pos[rx - nb];
      // Stamped at reception; the range is that of both ends at that time (the filter's model).
      const double trx = tf + (ptx - prx).norm() / 343.0;
      const double d = (position(tx, trx) - position(rx, trx)).norm();
      const uint32_t idrx = rx < nb ? r.body_ids[rx] : r.env_ids[rx - nb];
      out->push_back({trx, idtx, idrx, d + n(rng), sigma, 0});
    }
  }
}

}  // namespace comocap::bench

namespace comocap::bench {

// One firing: transceiver `tx` (index over body_ids then env_ids) transmits at time tf and every
// other transceiver (room-room pairs excepted) hears it after the time of flight (343 m/s); the
// range is stamped at reception, as in broadcast(). Appends to *out.
inline void fire_one(const Room& r, size_t tx, double tf, double sigma, std::mt19937_64& rng,
                     std::vector<RangeMeasurement>* out) {
  std::normal_distribution<double> n(0.0, sigma);
  const size_t nb = r.body_ids.size(), nt = nb + r.env_ids.size();
  auto position = [&](size_t i, double t) {
    return i < nb ? body_point(r.users, static_cast<int>(i) / r.per_user, static_cast<int>(i) % r.per_user, t)
                  : r.env_pos[i - nb];
  };
  auto id = [&](size_t i) { return i < nb ? r.body_ids[i] : r.env_ids[i - nb]; };
  const Vec3 ptx = position(tx, tf);
  for (size_t rx = 0; rx < nt; ++rx) {
    if (rx == tx || (tx >= nb && rx >= nb)) continue;
    const double trx = tf + (ptx - position(rx, tf)).norm() / 343.0;
    const double d = (position(tx, trx) - position(rx, trx)).norm();
    out->push_back({trx, id(tx), id(rx), d + n(rng), sigma, 0});
  }
}

}  // namespace comocap::bench
