// Initialisation and lost-lock reacquisition: multilateration of a body transceiver from the
// ranges it heard to known transceivers (at the start, and to put back a transceiver whose lock
// is lost), and the per-body bookkeeping of both.
//
// Lost lock: a body transceiver of which the gate refuses half or more of the range sides offered,
// in every step for TrackerConfig::reacquire_after, is put back by multilateration from the ranges
// it heard while in doubt. The covariance structures count the gate's verdicts (count_gate); the
// tracker asks after each step (check_locks).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/limits.hpp"
#include "core/types.hpp"
#include "filter/filter_state.hpp"
#include "filter/measurement_queue.hpp"
#include "filter/tracker_config.hpp"

namespace comocap::filter {

class Initialisation {
 public:
  // Per uninitialised body, and per body whose lock is in doubt, the latest range to each known
  // node heard (at most limits::kInitialisationRanges, ascending node index).
  struct InitRange {
    int node;
    double range, time;
  };
  // Per body: the range sides offered to the gate and refused by it in this step (written by the
  // body's user's worker), and since when more than half were refused (NaN: not).
  struct Lock {
    uint32_t offered = 0, gated = 0;
    double doubt_since = std::numeric_limits<double>::quiet_NaN();
  };

  void reset(const TrackerConfig* config, size_t bodies);  // allocates
  // Before a step at t: ranges [begin, end) from unknown transceivers (and from those whose lock
  // is in doubt) to known points are kept for multilateration.
  void record_ranges(const FilterState& state, const std::vector<QueuedRange>& ranges, size_t begin,
                     size_t end, double t);
  // Multilateration of `body` at t from the ranges kept; false when it cannot be done (fewer than
  // four known anchors, coplanar ones, a residual over the limit). p_sigma: the initial position
  // sigma to give it.
  bool multilaterate(const FilterState& state, int body, double t, Vec3* p, double* p_sigma) const;
  // The body has (again) an estimate: its bookkeeping starts over.
  void started(int body) {
    init_count_[static_cast<size_t>(body)] = 0;
    lock_[static_cast<size_t>(body)].doubt_since = std::numeric_limits<double>::quiet_NaN();
  }
  void count_gate(int body, bool gated) {
    Lock& l = lock_[static_cast<size_t>(body)];
    ++l.offered;
    l.gated += gated ? 1u : 0u;
  }
  // After the step at t; reacquire(b) tries to put body b back (true when it did). A step that
  // offered a body nothing changes nothing for it. Returns how many were put back.
  template <class Reacquire>
  uint64_t check_locks(const FilterState& state, double t, Reacquire&& reacquire);

 private:
  void record(int body, int node, double range, double time, double t_step);

  const TrackerConfig* config_ = nullptr;
  std::vector<InitRange> init_ranges_;  // [body x limits::kInitialisationRanges]
  std::vector<uint16_t> init_count_;
  std::vector<Lock> lock_;
};

template <class Reacquire>
uint64_t Initialisation::check_locks(const FilterState& state, double t, Reacquire&& reacquire) {
  uint64_t put_back = 0;
  if (!(config_->reacquire_after > 0.0)) return put_back;
  for (size_t b = 0; b < lock_.size(); ++b) {
    Lock& l = lock_[b];
    const bool offered = l.offered > 0 && state.initialised[b];
    const bool refused = 2 * l.gated >= l.offered;
    l.offered = l.gated = 0;
    if (!offered) continue;
    if (!refused) {
      if (!std::isnan(l.doubt_since)) {
        l.doubt_since = std::numeric_limits<double>::quiet_NaN();
        init_count_[b] = 0;
      }
      continue;
    }
    if (std::isnan(l.doubt_since)) {
      l.doubt_since = t;  // its ranges are recorded from the next step on
      init_count_[b] = 0;
      continue;
    }
    if (t - l.doubt_since >= config_->reacquire_after && reacquire(static_cast<int>(b))) ++put_back;
  }
  return put_back;
}

}  // namespace comocap::filter
