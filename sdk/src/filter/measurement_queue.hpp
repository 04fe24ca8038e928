// The measurement queue and its stepper: validation of ranges and position fixes, the queued
// measurements (bounded by max_pending, allocated once), their time order, and the cutting of the
// queue into steps at advance() (measurements sharing one time, or one group window).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/rig.hpp"
#include "core/status.hpp"
#include "core/types.hpp"
#include "filter/filter_state.hpp"
#include "filter/tracker_config.hpp"

namespace comocap::filter {

struct QueuedRange {
  RangeMeasurement m;
  uint64_t seq;
  int a, b;  // node indices
};
struct QueuedFix {
  PositionFix f;
  uint64_t seq;
  int body;
};

// One step: ranges [r_begin, r_end) and fixes [f_begin, f_end) of the queue, the earliest of
// them at `start`.
struct StepSpan {
  size_t r_begin = 0, r_end = 0, f_begin = 0, f_end = 0;
  double start = 0.0;
};

class MeasurementQueue {
 public:
  // Keeps the pointers (owned by the tracker); reserves max_pending of each kind.
  void reset(const Rig* rig, const TrackerConfig* config, const FilterState* state);

  // Validation alone against the tracker time `now` (NaN before the first advance); the range
  // form also gives the rig indices of both ends (valid when it succeeds).
  Status check_range(const RangeMeasurement& m, double now, int* node_from, int* node_to) const;
  Status check_fix(const PositionFix& f, double now) const;
  Status push_range(const RangeMeasurement& m, double now);
  Status push_fix(const PositionFix& f, double now);
  // Measurements refused since the last call.
  uint64_t take_refused() {
    const uint64_t n = refused_;
    refused_ = 0;
    return n;
  }

  // Stepping, within advance(t): begin(), then next_step() until it returns false, then finish().
  // sorted: take the ranges in time order (the aggregate structure's sequential updates need
  // it); otherwise the steps are cut from the unsorted queue by partitioning (see the .cpp).
  void begin(bool sorted);
  // The time of the earliest queued measurement, or t when it is later (the first advance).
  double earliest(double t) const;
  bool next_step(double t, StepSpan* out);
  void finish();  // drops the measurements the steps took

  const std::vector<QueuedRange>& ranges() const { return ranges_; }
  const std::vector<QueuedFix>& fixes() const { return fixes_; }
  size_t pending() const { return ranges_.size() + fixes_.size(); }

 private:
  void sort_ranges_by_time(size_t from);  // ranges_[from..) in time order

  const Rig* rig_ = nullptr;
  const TrackerConfig* config_ = nullptr;
  const FilterState* state_ = nullptr;
  std::vector<QueuedRange> ranges_;
  std::vector<QueuedFix> fixes_;
  uint64_t seq_ = 0;
  uint64_t refused_ = 0;
  // The stepper: the next range and fix, the steps cut so far, whether ranges_[ri_..) is sorted.
  size_t ri_ = 0, fi_ = 0;
  int step_ = 0;
  bool sorted_ = false;
};

}  // namespace comocap::filter
