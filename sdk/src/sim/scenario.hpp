// The transceiver simulator: a rig (users wearing the motion's points, the layout's environment
// transceivers), and cycle by cycle the range measurements and headset position fixes those
// transceivers would produce, with ground truth.
//
// Ids: user u (0-based) has user id u + 1 and transceivers (u + 1) * 100 + k in placement order;
// environment transceiver e has id 1000 + e.
//
// Timing:
//   AllPairs  - every pair (body-environment, intra-user, inter-user) once per cycle, stamped at the
//               cycle time t_k = k / rate (the paper's setting).
//   Broadcast - acoustic: every transceiver fires once per cycle in its own slot
//               (t_k + i / (rate * N)); every other one (not environment to environment) hears it
//               after the time of flight at the speed of sound, solved against the receiver's
//               motion; the range c * (t_arrival - t_fire) is stamped at its arrival time.
// Noise: Gaussian (sigma), then NLOS outliers (probability, exponential excess with a mean: always
// longer), then dropouts (probability). Occlusion: the paper's (a fixed set of environment links
// dropped for the whole run, see paper_occlusion_mask) and the geometric one (a link whose straight
// line passes through a bone capsule of any user is dropped).
// Headsets: the head point's position with Gaussian sigma per axis at a rate, as PositionFix.
#pragma once

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/rig.hpp"
#include "core/status.hpp"
#include "core/types.hpp"
#include "motion/motion.hpp"
#include "motion/placement.hpp"

namespace comocap::sim {

enum class Timing { AllPairs = 0, Broadcast = 1 };

struct ScenarioOptions {
  double rate_hz = 120.0;
  Timing timing = Timing::AllPairs;
  double speed_of_sound = 343.0;  // m/s at 20 C
  double noise_sigma_m = 0.002;
  uint64_t seed = 1;
  double nlos_probability = 0.0;
  double nlos_mean_m = 0.10;       // mean excess length of an NLOS range
  double dropout_probability = 0.0;
  bool paper_occlusion = false;
  bool geometric_occlusion = false;
  bool headset = false;
  double headset_rate_hz = 90.0;
  double headset_sigma_m = 0.001;
  std::string headset_point = "head";
  Status validate() const;
};

struct ScenarioCounters {
  uint64_t ranges = 0, dropouts = 0, nlos = 0, paper_occluded = 0, body_occluded = 0, fixes = 0;
};

class Scenario {
 public:
  static Status create(MotionSet motion, Layout layout, const ScenarioOptions& options,
                       std::unique_ptr<Scenario>* out);

  const Rig& rig() const { return rig_; }
  const MotionSet& motion() const { return motion_; }
  const Layout& layout() const { return layout_; }
  const ScenarioOptions& options() const { return options_; }
  int cycles() const { return cycles_; }
  double cycle_time(int k) const { return k / options_.rate_hz; }
  // Body transceiver ids in rig order, and the user index of each.
  const std::vector<uint32_t>& body_ids() const { return body_ids_; }
  const std::vector<int>& body_user() const { return body_user_; }
  const std::vector<uint32_t>& env_ids() const { return env_ids_; }
  int body_slot(int user, int point) const { return user_first_[static_cast<size_t>(user)] + point; }
  // paper occlusion: allowed[user * env + e] (1 = this environment link is heard).
  const std::vector<unsigned char>& env_link_allowed() const { return env_allowed_; }

  // Generates the next cycle; false after the last one. Allocation-free.
  bool step();
  int cycle() const { return cycle_; }  // the cycle just generated, -1 before the first
  double time() const { return cycle_time(cycle_ < 0 ? 0 : cycle_); }
  const std::vector<RangeMeasurement>& ranges() const { return ranges_; }
  const std::vector<PositionFix>& fixes() const { return fixes_; }
  // Truth at the current cycle time: body transceivers in rig order, and joints per user.
  const std::vector<Vec3>& truth() const { return truth_; }
  const std::vector<Vec3>& truth_joints(int user) const { return joints_[static_cast<size_t>(user)]; }
  // Truth at any time into a caller array of body_ids().size(). Allocation-free.
  void truth_at(double t, Vec3* out) const;
  const ScenarioCounters& counters() const { return counters_; }
  // Back to before the first cycle, with the same seed (the same measurements again).
  void reset();

  // Whether the segment a-b passes through a body capsule at the current joint positions.
  bool blocked(const Vec3& a, const Vec3& b) const;

 private:
  Scenario() = default;
  void emit(double t, uint32_t from, uint32_t to, double true_range);
  void update_joints(double t);
  bool link_allowed_env(int user, int env) const {
    return env_allowed_[static_cast<size_t>(user) * env_ids_.size() + static_cast<size_t>(env)] != 0;
  }

  MotionSet motion_;
  Layout layout_;
  ScenarioOptions options_;
  Rig rig_;
  int cycles_ = 0, cycle_ = -1;
  std::vector<uint32_t> body_ids_, env_ids_;
  std::vector<int> body_user_, body_point_, user_first_, head_slot_;
  std::vector<unsigned char> env_allowed_;
  std::vector<Vec3> truth_, scratch_;
  std::vector<std::vector<Vec3>> joints_;
  std::vector<RangeMeasurement> ranges_;
  std::vector<PositionFix> fixes_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::exponential_distribution<double> excess_{1.0};
  ScenarioCounters counters_;
  double next_fix_time_ = 0.0;
};

// The paper's occlusion ("three of the four environment-reference measurements dropped"):
// with exactly two environment transceivers (paper2) the four are the user x transceiver links
// of two users, and only user 0 to transceiver 0 is kept; otherwise only transceiver 0 is kept
// for every user (room4: three of its four dropped). allowed[user * env + e].
std::vector<unsigned char> paper_occlusion_mask(size_t users, size_t env);

// Distance between segments [p0,p1] and [q0,q1].
double segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1);

}  // namespace comocap::sim
