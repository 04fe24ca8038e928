#include "sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/limits.hpp"

namespace comocap::sim {

namespace {

static_assert(limits::kMaxScenarioCycles <= static_cast<uint64_t>(std::numeric_limits<int>::max()),
              "Scenario counts cycles in an int");

constexpr double kSurfaceTrim = 0.03;  // m of each link's ends not tested (the transceiver's own surface)

}  // namespace

double segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  // Closest points of two segments (Ericson, Real-Time Collision Detection, 5.1.9).
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kEps = 1e-14;
  double s = 0.0, t = 0.0;
  if (a <= kEps && e <= kEps) return r.norm();
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kEps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

std::vector<unsigned char> paper_occlusion_mask(size_t users, size_t env) {
  std::vector<unsigned char> allowed(users * env, 0);
  if (env == 2 && users == 2) {
    allowed[0] = 1;  // user 0 - transceiver 0 only: three of the four user x tripod links dropped
  } else {
    for (size_t u = 0; u < users; ++u) allowed[u * env] = 1;
  }
  return allowed;
}

Status ScenarioOptions::validate() const {
  auto bad = [](const std::string& w) { return Status(COMOCAP_ERROR_INVALID_ARGUMENT, w); };
  if (!(rate_hz >= 1.0 && rate_hz <= 10000.0)) return bad("rate must lie in [1, 10000] Hz");
  if (!(noise_sigma_m >= 0.0 && noise_sigma_m <= 1.0)) return bad("noise sigma must lie in [0, 1000] mm");
  if (!(speed_of_sound > 1.0 && speed_of_sound < 1e9)) return bad("speed of sound must be > 1 m/s");
  if (!(nlos_probability >= 0.0 && nlos_probability <= 1.0)) return bad("NLOS probability must lie in [0, 1]");
  if (!(nlos_mean_m > 0.0 && nlos_mean_m <= 10.0)) return bad("NLOS mean excess must lie in (0, 10] m");
  if (!(dropout_probability >= 0.0 && dropout_probability < 1.0)) return bad("dropout probability must lie in [0, 1)");
  if (!(headset_rate_hz > 0.0 && headset_rate_hz <= 10000.0)) return bad("headset rate must lie in (0, 10000] Hz");
  if (!(headset_sigma_m > 1e-6 && headset_sigma_m <= 1.0)) return bad("headset sigma must lie in (0.001, 1000] mm");
  if (timing != Timing::AllPairs && timing != Timing::Broadcast) return bad("unknown timing");
  return Status::ok();
}

Status Scenario::create(MotionSet motion, Layout layout, const ScenarioOptions& options,
                        std::unique_ptr<Scenario>* out) {
  COMOCAP_RETURN_IF_ERROR(options.validate());
  if (motion.users.empty() || motion.times.size() < 2) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, "the motion has no users or fewer than two samples"};
  }
  if (layout.transceivers.empty()) {
    return {COMOCAP_ERROR_NO_ENVIRONMENT, "layout \"" + layout.name + "\" has no environment transceiver"};
  }
  if (options.geometric_occlusion) {
    for (const auto& u : motion.users) {
      if (u.capsules.empty()) {
        return {COMOCAP_ERROR_INVALID_ARGUMENT,
                "geometric occlusion needs a skeleton (BVH input); user \"" + u.name + "\" has none"};
      }
    }
  }
  std::unique_ptr<Scenario> s(new Scenario());
  s->options_ = options;
  s->user_first_.clear();
  for (size_t u = 0; u < motion.users.size(); ++u) {
    const uint32_t uid = static_cast<uint32_t>(u + 1);
    COMOCAP_RETURN_IF_ERROR(s->rig_.add_user({uid, motion.users[u].name}));
    s->user_first_.push_back(static_cast<int>(s->body_ids_.size()));
    int head = -1;
    for (size_t k = 0; k < motion.users[u].points.size(); ++k) {
      TransceiverDesc t;
      t.id = uid * 100 + static_cast<uint32_t>(k);
      t.user = uid;
      t.name = motion.users[u].name + "/" + motion.users[u].points[k];
      COMOCAP_RETURN_IF_ERROR(s->rig_.add_transceiver(t));
      if (motion.users[u].points[k] == options.headset_point) head = static_cast<int>(s->body_ids_.size());
      s->body_ids_.push_back(t.id);
      s->body_user_.push_back(static_cast<int>(u));
      s->body_point_.push_back(static_cast<int>(k));
    }
    if (options.headset && head < 0) {
      return {COMOCAP_ERROR_INVALID_ARGUMENT, "headset fixes need a transceiver named \"" +
                                                  options.headset_point + "\" on user \"" +
                                                  motion.users[u].name + "\""};
    }
    s->head_slot_.push_back(head);
  }
  for (size_t e = 0; e < layout.transceivers.size(); ++e) {
    TransceiverDesc t;
    t.id = 1000 + static_cast<uint32_t>(e);
    t.name = layout.transceivers[e].name;
    t.position = layout.transceivers[e].position;
    COMOCAP_RETURN_IF_ERROR(s->rig_.add_transceiver(t));
    s->env_ids_.push_back(t.id);
  }
  COMOCAP_RETURN_IF_ERROR(s->rig_.validate());
  const size_t users = motion.users.size(), env = s->env_ids_.size(), body = s->body_ids_.size();
  s->env_allowed_ = options.paper_occlusion ? paper_occlusion_mask(users, env)
                                            : std::vector<unsigned char>(users * env, 1);
  // duration x rate from a file: in double, against the limit, before it becomes a count.
  const double cycles = std::floor(motion.duration() * options.rate_hz + 1e-9) + 1.0;
  if (!(cycles <= static_cast<double>(limits::kMaxScenarioCycles))) {
    std::ostringstream what;
    what << (motion.origin.empty() ? std::string("the motion") : motion.origin) << ": lasts "
         << motion.duration() << " s; at " << options.rate_hz << " Hz that is " << cycles
         << " cycles, more than the limit of " << limits::kMaxScenarioCycles;
    return {COMOCAP_ERROR_INVALID_ARGUMENT, what.str()};
  }
  s->cycles_ = static_cast<int>(cycles);
  s->truth_.assign(body, Vec3::Zero());
  s->scratch_.assign(body, Vec3::Zero());
  s->joints_.resize(users);
  for (size_t u = 0; u < users; ++u) s->joints_[u].assign(motion.users[u].joint_names.size(), Vec3::Zero());
  const size_t per_cycle = options.timing == Timing::AllPairs ? body * env + body * (body - 1) / 2
                                                              : 2 * body * env + body * (body - 1);
  s->ranges_.reserve(per_cycle);
  s->fixes_.reserve(users * (static_cast<size_t>(options.headset_rate_hz / options.rate_hz) + 2));
  s->motion_ = std::move(motion);
  s->layout_ = std::move(layout);
  s->reset();
  *out = std::move(s);
  return Status::ok();
}

void Scenario::reset() {
  rng_.seed(options_.seed);
  gauss_.reset();
  uniform_.reset();
  excess_.reset();
  counters_ = ScenarioCounters();
  cycle_ = -1;
  next_fix_time_ = 0.0;
  ranges_.clear();
  fixes_.clear();
  truth_at(0.0, truth_.data());
  update_joints(0.0);
}

void Scenario::truth_at(double t, Vec3* out) const {
  for (size_t u = 0; u < motion_.users.size(); ++u) motion_.points_at(static_cast<int>(u), t, out + user_first_[u]);
}

void Scenario::update_joints(double t) {
  for (size_t u = 0; u < motion_.users.size(); ++u) {
    if (!joints_[u].empty()) motion_.joints_at(static_cast<int>(u), t, joints_[u].data());
  }
}

bool Scenario::blocked(const Vec3& a, const Vec3& b) const {
  // The transceivers sit on the body surface, so the first and last few centimetres of a link
  // are left out: a link along the surface or away from it is free, one that heads into the
  // body it sits on (or crosses any other body part) is blocked.
  const Vec3 d = b - a;
  const double len = d.norm();
  if (len <= 2.0 * kSurfaceTrim) return false;
  const Vec3 step = d * (kSurfaceTrim / len);
  const Vec3 a_in = a + step, b_in = b - step;
  for (size_t u = 0; u < motion_.users.size(); ++u) {
    const auto& J = joints_[u];
    for (const Capsule& c : motion_.users[u].capsules) {
      if (segment_distance(a_in, b_in, J[static_cast<size_t>(c.joint_a)], J[static_cast<size_t>(c.joint_b)]) < c.radius) {
        return true;
      }
    }
  }
  return false;
}

void Scenario::emit(double t, uint32_t from, uint32_t to, double true_range) {
  // Draw every variate for every link so that the stream does not depend on earlier outcomes.
  const double g = gauss_(rng_), u_nlos = uniform_(rng_), x = excess_(rng_), u_drop = uniform_(rng_);
  ++counters_.ranges;
  if (u_drop < options_.dropout_probability) {
    ++counters_.dropouts;
    return;
  }
  double r = true_range + options_.noise_sigma_m * g;
  if (u_nlos < options_.nlos_probability) {
    r += options_.nlos_mean_m * x;
    ++counters_.nlos;
  }
  RangeMeasurement m;
  m.time = t;
  m.from = from;
  m.to = to;
  m.range = std::max(0.0, r);
  m.sigma = options_.noise_sigma_m > 0.0 ? options_.noise_sigma_m : 1e-4;
  ranges_.push_back(m);
}

bool Scenario::step() {
  if (cycle_ + 1 >= cycles_) return false;
  ++cycle_;
  ranges_.clear();
  fixes_.clear();
  const double t = cycle_time(cycle_);
  truth_at(t, truth_.data());
  update_joints(t);
  const size_t body = body_ids_.size(), env = env_ids_.size();
  const bool geo = options_.geometric_occlusion;

  if (options_.timing == Timing::AllPairs) {
    for (size_t i = 0; i < body; ++i) {
      const int ui = body_user_[i];
      for (size_t e = 0; e < env; ++e) {
        if (!link_allowed_env(ui, static_cast<int>(e))) {
          ++counters_.paper_occluded;
          continue;
        }
        const Vec3& pe = layout_.transceivers[e].position;
        if (geo && blocked(truth_[i], pe)) {
          ++counters_.body_occluded;
          continue;
        }
        emit(t, body_ids_[i], env_ids_[e], (truth_[i] - pe).norm());
      }
      for (size_t j = i + 1; j < body; ++j) {
        if (geo && blocked(truth_[i], truth_[j])) {
          ++counters_.body_occluded;
          continue;
        }
        emit(t, body_ids_[i], body_ids_[j], (truth_[i] - truth_[j]).norm());
      }
    }
  } else {
    // Every transceiver fires in its slot; every other one hears it after the time of flight.
    const size_t n_tx = body + env;
    const double slot = 1.0 / (options_.rate_hz * static_cast<double>(n_tx));
    const double c = options_.speed_of_sound;
    auto position = [&](size_t node, double at) -> Vec3 {
      if (node >= body) return layout_.transceivers[node - body].position;
      return motion_.point_at(body_user_[node], body_point_[node], at);
    };
    auto id_of = [&](size_t node) { return node < body ? body_ids_[node] : env_ids_[node - body]; };
    for (size_t i = 0; i < n_tx; ++i) {
      const double t_fire = t + static_cast<double>(i) * slot;
      const Vec3 p_fire = position(i, t_fire);
      if (geo) update_joints(t_fire);
      for (size_t j = 0; j < n_tx; ++j) {
        if (j == i || (i >= body && j >= body)) continue;
        const size_t b = i < body ? i : j;          // a body end
        const size_t other = i < body ? j : i;
        if (other >= body && !link_allowed_env(body_user_[b], static_cast<int>(other - body))) {
          ++counters_.paper_occluded;
          continue;
        }
        double t_arrive = t_fire + (position(j, t_fire) - p_fire).norm() / c;
        for (int it = 0; it < 3; ++it) t_arrive = t_fire + (position(j, t_arrive) - p_fire).norm() / c;
        const Vec3 p_recv = position(j, t_arrive);
        if (geo && blocked(p_fire, p_recv)) {
          ++counters_.body_occluded;
          continue;
        }
        emit(t_arrive, id_of(i), id_of(j), c * (t_arrive - t_fire));
      }
    }
    if (geo) update_joints(t);
  }

  if (options_.headset) {
    const double step = 1.0 / options_.headset_rate_hz;
    const double sigma = options_.headset_sigma_m;
    while (next_fix_time_ <= t + 1e-12) {
      const double tf = next_fix_time_;
      for (size_t u = 0; u < head_slot_.size(); ++u) {
        const int slot_index = head_slot_[u];
        PositionFix f;
        f.time = tf;
        f.transceiver = body_ids_[static_cast<size_t>(slot_index)];
        f.position = motion_.point_at(static_cast<int>(u), body_point_[static_cast<size_t>(slot_index)], tf);
        for (int a = 0; a < 3; ++a) f.position[a] += sigma * gauss_(rng_);
        f.covariance = Mat3::Identity() * (sigma * sigma);
        fixes_.push_back(f);
        ++counters_.fixes;
      }
      next_fix_time_ += step;
    }
  }
  return true;
}

}  // namespace comocap::sim
