#include "lab/synthetic.hpp"

#include <cmath>

namespace comocap::io {

SyntheticSession::SyntheticSession(const SyntheticConfig& config) : config_(config) {
  const Vec3 corners[8] = {{-3, 0.2, -3}, {3, 2.5, -3}, {3, 0.2, 3}, {-3, 2.5, 3},
                           {-3, 2.5, -3}, {3, 0.2, -3}, {3, 2.5, 3}, {-3, 0.2, 3}};
  for (int u = 0; u < config.users; ++u) {
    rig_.add_user({static_cast<uint32_t>(u + 1), "user" + std::to_string(u)});
    for (int k = 0; k < config.per_user; ++k) {
      TransceiverDesc t;
      t.id = static_cast<uint32_t>((u + 1) * 100 + k);
      t.user = static_cast<uint32_t>(u + 1);
      t.name = "u" + std::to_string(u) + "t" + std::to_string(k);
      rig_.add_transceiver(t);
      body_ids_.push_back(t.id);
      body_user_.push_back(u);
    }
  }
  for (int e = 0; e < config.anchors; ++e) {
    TransceiverDesc t;
    t.id = static_cast<uint32_t>(1000 + e);
    t.position = corners[e % 8] * (1.0 + 0.1 * (e / 8));
    t.name = "anchor" + std::to_string(e);
    rig_.add_transceiver(t);
    env_ids_.push_back(t.id);
    env_pos_.push_back(t.position);
  }
}

Vec3 SyntheticSession::position(size_t i, double t) const {
  const int u = body_user_[i];
  const double k = static_cast<double>(i % 13);
  const double cx = -1.0 + 2.0 * u / std::max(1, config_.users - 1) + 0.3 * std::sin(0.5 * t + u);
  const double cz = 0.4 * std::cos(0.4 * t + 1.3 * u);
  return Vec3(cx + 0.2 * std::cos(k), 0.3 + 0.12 * k + 0.02 * std::sin(2.0 * t + k), cz + 0.15 * std::sin(k));
}

void SyntheticSession::sender_ranges(int frame, size_t i, std::vector<RangeMeasurement>* out) const {
  std::mt19937_64 rng(config_.seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(frame) * 1000003ull + i);
  std::normal_distribution<double> noise(0.0, config_.sigma);
  const double t = frame_time(frame);
  const Vec3 p = position(i, t);
  for (size_t e = 0; e < env_ids_.size(); ++e) {
    out->push_back({t, body_ids_[i], env_ids_[e], (p - env_pos_[e]).norm() + noise(rng), config_.sigma, 0});
  }
  if (!config_.body_ranges) return;
  for (size_t j = i + 1; j < body_ids_.size(); ++j) {
    out->push_back({t, body_ids_[i], body_ids_[j], (p - position(j, t)).norm() + noise(rng), config_.sigma, 0});
  }
}

void SyntheticSession::truth(int frame, std::vector<TruthRecord>* out) const {
  const double t = frame_time(frame);
  for (size_t i = 0; i < body_ids_.size(); ++i) out->push_back({t, body_ids_[i], position(i, t)});
}

size_t SyntheticSession::ranges_per_frame() const {
  const size_t b = body_ids_.size(), e = env_ids_.size();
  return b * e + (config_.body_ranges ? b * (b - 1) / 2 : 0);
}

}  // namespace comocap::io
