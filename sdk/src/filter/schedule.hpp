// Transmitter scheduling by expected information gain (docs/scheduling.md).
//
// A time-slotted ranging system (acoustic, UWB TDMA) fires one transmitter per slot and every
// other transceiver hears it. Given a tracker, the scheduler says which transmitters to fire in
// the next k slots so that the slots buy the most information about the tracked positions.
//
// Gain of one firing of transmitter t, in nats: the sum over its receivers j (every other
// transceiver except room-room pairs) of 0.5 log(1 + s_tj / R), with s_tj = u^T Cov(p_t - p_j) u,
// u the unit direction between the estimates, Cov from Tracker::relative() (it keeps the
// intra-user correlation) and R = sigma^2.
//
// Greedy over the k slots with diminishing returns. After a pick, the information of its ranges
// is folded into a local copy of the per-transceiver position marginals (3x3): transceiver a gets
// the rank-one update of a range along u with noise R + u^T P_b u (the far end's uncertainty is
// treated as noise, the usual consider approximation). A pair's relative variance is then
// s_ab = s0_ab * m_ab / m0_ab with m = u^T (P_a + P_b) u: it shrinks in proportion to the two
// marginals, so a correlated pair keeps its (smaller) share. Gains only fall under this fold, so
// the greedy runs lazily: a candidate is re-evaluated only when its stale bound could still win,
// and a re-evaluated one is taken when it is within kLazyTolerance (1%) of every other bound, so
// each pick's gain is at least 99% of the best the plain greedy would find.
//
// Uninitialised transceivers have no estimate. Each is taken as isotropic with variance
// kUnknownPositionSigma^2 per axis, so its firings carry a large gain and it is heard (and so
// multilaterated) early; with no direction to fold along, each range informs its least-known
// axis (exact for orthogonal ranges), so about three ranges use its uncertainty up.
// A range between two uninitialised transceivers carries nothing; the known end of a range to an
// uninitialised one is not updated (the tracker does not use such ranges for its estimate).
//
// Room transceivers are fixed: their survey variance enters s, but the fold never changes it.
//
// Made once per tracker (every workspace is allocated then); choose() allocates nothing. It reads
// the tracker through its public interface only, so it must not overlap with a call that changes
// the tracker, and the tracker must outlive the scheduler.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/status.hpp"
#include "core/types.hpp"
#include "filter/tracker.hpp"

namespace comocap::filter {

// How the terms of one firing's receivers add up.
enum class GainModel {
  // The plain sum over receivers: each range's term as if it were the only one.
  Sum = 0,
  // The chain rule within the firing: receiver j's term uses the transmitter's marginal after
  // the ranges of the receivers before it, so a transmitter's own error is not counted once per
  // receiver. Closer to the exact joint gain (tests/filter/schedule_test.cpp).
  Chain = 1,
};

struct ScheduleRequest {
  // Transmitter ids to choose from; nullptr with count 0 means every transceiver of the rig.
  const uint32_t* candidates = nullptr;
  size_t candidate_count = 0;
  uint32_t slots = 1;         // k >= 1: how many firings to plan
  double range_sigma = 0.0;   // m; 0 = the tracker's default_range_sigma
  GainModel model = GainModel::Chain;
};

struct ScheduledFiring {
  uint32_t id = 0;    // the transmitter
  double gain = 0.0;  // nats: its expected information gain when it is fired in this slot
};

class Scheduler {
 public:
  // Variance per axis of a transceiver the tracker has not initialised yet.
  static constexpr double kUnknownPositionSigma = 1.0;  // m
  // More slots than this in one request is refused (a plan is for the next few cycles).
  static constexpr uint32_t kMaxSlots = 1u << 20;
  // A re-evaluated candidate within this fraction of the best stale bound is taken (see above).
  static constexpr double kLazyTolerance = 0.01;

  static Status create(const Tracker& tracker, std::unique_ptr<Scheduler>* out);

  // Checks a request without choosing (choose() calls it).
  Status check(const ScheduleRequest& request) const;
  // Plans request.slots firings into out[0 .. slots-1] (capacity at least slots). On an error
  // nothing is written.
  Status choose(const ScheduleRequest& request, ScheduledFiring* out, size_t capacity);
  // The same into separate arrays (ids required, gains may be null), as the C API returns them.
  Status choose(const ScheduleRequest& request, uint32_t* ids, double* gains, size_t capacity);

  // The gain (nats) of firing `transmitter` once now, with no earlier pick: the formula above.
  // Returns false for an unknown id.
  bool firing_gain(uint32_t transmitter, double range_sigma, GainModel model, double* gain);

  const Tracker& tracker() const { return tracker_; }

 private:
  explicit Scheduler(const Tracker& tracker);
  double resolved_sigma(const ScheduleRequest& r) const;
  void snapshot();                 // the tracker's estimates and pair variances
  // Current s_ab with a's marginal taken as pa.
  double pair_variance(int a, int b, const Mat3& pa) const;
  double gain_of(int t, double r, GainModel model) const;  // current gain of firing t
  void fold(int t, double r);                // the information of one firing of t
  Status plan(const ScheduleRequest& request, size_t capacity, bool has_output, ScheduledFiring* firings,
              uint32_t* ids, double* gains);

  const Tracker& tracker_;
  int n_ = 0;
  std::vector<uint32_t> ids_;           // by rig index
  std::vector<unsigned char> room_;     // fixed in the room
  std::vector<unsigned char> known_;    // has an estimate (room: always)
  std::vector<Vec3> position_;
  std::vector<Mat3> p0_, p_;            // position marginals: from the tracker, and folded
  // Per unordered pair (a < b), at a * n + b: direction b - a, and s0 / m0 of the snapshot.
  std::vector<Vec3> u_;
  std::vector<double> ratio_;
  // Candidates of the current request, by rig index, their gain bounds and freshness.
  std::vector<int> candidates_;
  std::vector<double> bound_;
  std::vector<unsigned char> fresh_;
  mutable std::vector<uint32_t> seen_;  // duplicate check: generation stamp per rig index
  mutable uint32_t generation_ = 0;
};

}  // namespace comocap::filter
