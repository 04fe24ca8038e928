// A synthetic measurement session: users whose transceivers move on smooth deterministic paths in
// a room of anchors, and the noisy ranges each transceiver would report per frame. It drives the
// I/O tests and benchmarks (transport, ordering, recording) without the simulator.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "core/rig.hpp"
#include "core/types.hpp"
#include "io/wire.hpp"

namespace comocap::io {

struct SyntheticConfig {
  int users = 2;
  int per_user = 3;         // body transceivers per user (ids (user+1)*100 + k)
  int anchors = 4;          // environment transceivers (ids 1000 + e) at room corners
  double rate = 120.0;      // frames per second
  double sigma = 0.002;     // range noise (m)
  bool body_ranges = true;  // also ranges between body transceivers (intra- and inter-user)
  uint64_t seed = 1;
};

class SyntheticSession {
 public:
  explicit SyntheticSession(const SyntheticConfig& config);
  const Rig& rig() const { return rig_; }
  const std::vector<uint32_t>& body_ids() const { return body_ids_; }
  double frame_time(int frame) const { return frame / config_.rate; }
  // The true position of body transceiver i (index into body_ids) at time t.
  Vec3 position(size_t i, double t) const;
  // The ranges body transceiver i reports in `frame` (to every anchor, and to later bodies).
  // Appends to out. Noise is a pure function of (seed, frame, i), so any frame can be redrawn.
  void sender_ranges(int frame, size_t i, std::vector<RangeMeasurement>* out) const;
  void truth(int frame, std::vector<TruthRecord>* out) const;
  size_t ranges_per_frame() const;

 private:
  SyntheticConfig config_;
  Rig rig_;
  std::vector<uint32_t> body_ids_;
  std::vector<int> body_user_;
  std::vector<uint32_t> env_ids_;
  std::vector<Vec3> env_pos_;
};

}  // namespace comocap::io
