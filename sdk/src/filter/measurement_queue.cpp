#include "filter/measurement_queue.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace comocap::filter {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A position fix's covariance counts as symmetric when its asymmetry is within this, relative to
// its largest entry (or 1 m^2): rounding in the caller's arithmetic, not a different matrix.
constexpr double kFixSymmetryTolerance = 1e-12;
// The aggregate structure's scalar updates are sequential: they take the ranges in time order. A
// decoupled step is one batch linearised at its prediction, so only which step a range falls in
// matters; there the steps are cut out of the unsorted queue by partitioning, which is linear
// where a sort is not (a broadcast's receptions arrive scattered over tens of ms). Many small
// steps (distinct times, no group window) would make that quadratic, so after this many steps the
// rest of the queue is sorted after all. Both ways cut the same steps.
constexpr int kPartitionedSteps = 4;

std::string id_str(uint32_t id) { return std::to_string(id); }
}  // namespace

void MeasurementQueue::reset(const Rig* rig, const TrackerConfig* config, const FilterState* state) {
  rig_ = rig;
  config_ = config;
  state_ = state;
  ranges_.reserve(config->max_pending);
  fixes_.reserve(config->max_pending);
}

Status MeasurementQueue::check_range(const RangeMeasurement& m, double now, int* node_from, int* node_to) const {
  if (!std::isfinite(m.time) || !std::isfinite(m.range) || !std::isfinite(m.sigma)) {
    return {COMOCAP_ERROR_NOT_FINITE, "range " + id_str(m.from) + "-" + id_str(m.to) +
                                          ": time, range and sigma must be finite"};
  }
  if (m.range < 0.0 || m.range > config_->max_range) {
    return {COMOCAP_ERROR_RANGE_INVALID, "range " + id_str(m.from) + "-" + id_str(m.to) + " of " +
                                             std::to_string(m.range) + " m is outside [0, " +
                                             std::to_string(config_->max_range) + "] m"};
  }
  if (!(m.flags & kRangeFlagDefaultSigma) && !(m.sigma >= kMinRangeSigma && m.sigma <= kMaxRangeSigma)) {
    return {COMOCAP_ERROR_SIGMA_INVALID, "range " + id_str(m.from) + "-" + id_str(m.to) + ": sigma " +
                                             std::to_string(m.sigma) + " m is outside [1e-6, 10] m"};
  }
  const int a = rig_->transceiver_index(m.from), b = rig_->transceiver_index(m.to);
  *node_from = a;
  *node_to = b;
  if (a < 0) return {COMOCAP_ERROR_UNKNOWN_ID, "range names transceiver " + id_str(m.from) + ", which the rig does not have"};
  if (b < 0) return {COMOCAP_ERROR_UNKNOWN_ID, "range names transceiver " + id_str(m.to) + ", which the rig does not have"};
  if (a == b) return {COMOCAP_ERROR_SELF_PAIR, "range from transceiver " + id_str(m.from) + " to itself"};
  if (state_->node[static_cast<size_t>(a)].body < 0 && state_->node[static_cast<size_t>(b)].body < 0) {
    return {COMOCAP_ERROR_ENVIRONMENT_PAIR, "range between environment transceivers " +
                                                id_str(m.from) + " and " + id_str(m.to) +
                                                " carries no information about any user"};
  }
  if (std::isfinite(now) && m.time < now - config_->time_tolerance) {
    return {COMOCAP_ERROR_TIME_BACKWARDS, "range at t=" + std::to_string(m.time) +
                                              " s is older than the tracker time " +
                                              std::to_string(now) + " s minus the tolerance"};
  }
  return Status::ok();
}

Status MeasurementQueue::push_range(const RangeMeasurement& m, double now) {
  int a = -1, b = -1;
  Status s = check_range(m, now, &a, &b);
  if (!s) {
    ++refused_;
    return s;
  }
  if (ranges_.size() >= config_->max_pending) {
    ++refused_;
    return {COMOCAP_ERROR_QUEUE_FULL, "pending range queue is full (" +
                                          std::to_string(config_->max_pending) + "); call advance"};
  }
  QueuedRange q{m, seq_++, a, b};
  if (q.m.flags & kRangeFlagDefaultSigma) q.m.sigma = config_->default_range_sigma;
  ranges_.push_back(q);
  return Status::ok();
}

Status MeasurementQueue::check_fix(const PositionFix& f, double now) const {
  if (!std::isfinite(f.time) || !f.position.allFinite() || !f.covariance.allFinite()) {
    return {COMOCAP_ERROR_NOT_FINITE, "position fix of " + id_str(f.transceiver) + " has a non-finite value"};
  }
  const int i = rig_->transceiver_index(f.transceiver);
  if (i < 0) return {COMOCAP_ERROR_UNKNOWN_ID, "position fix names transceiver " + id_str(f.transceiver) + ", which the rig does not have"};
  if (state_->node[static_cast<size_t>(i)].body < 0) {
    return {COMOCAP_ERROR_NOT_BODY_TRANSCEIVER, "position fix of environment transceiver " + id_str(f.transceiver)};
  }
  const double asym = (f.covariance - f.covariance.transpose()).cwiseAbs().maxCoeff();
  Eigen::LLT<Mat3> llt(f.covariance);
  if (asym > kFixSymmetryTolerance * std::max(1.0, f.covariance.cwiseAbs().maxCoeff()) || llt.info() != Eigen::Success ||
      f.covariance.diagonal().minCoeff() < kMinRangeSigma * kMinRangeSigma) {
    return {COMOCAP_ERROR_COVARIANCE_INVALID, "position fix of " + id_str(f.transceiver) +
                                                  ": covariance must be symmetric positive definite"};
  }
  if (std::isfinite(now) && f.time < now - config_->time_tolerance) {
    return {COMOCAP_ERROR_TIME_BACKWARDS, "position fix at t=" + std::to_string(f.time) +
                                              " s is older than the tracker time minus the tolerance"};
  }
  return Status::ok();
}

Status MeasurementQueue::push_fix(const PositionFix& f, double now) {
  Status s = check_fix(f, now);
  if (!s) {
    ++refused_;
    return s;
  }
  if (fixes_.size() >= config_->max_pending) {
    ++refused_;
    return {COMOCAP_ERROR_QUEUE_FULL, "pending fix queue is full; call advance"};
  }
  fixes_.push_back({f, seq_++, state_->node[static_cast<size_t>(rig_->transceiver_index(f.transceiver))].body});
  return Status::ok();
}

void MeasurementQueue::sort_ranges_by_time(size_t from) {
  auto earlier = [](const QueuedRange& l, const QueuedRange& r) {
    return l.m.time < r.m.time || (l.m.time == r.m.time && l.seq < r.seq);
  };
  const auto first = ranges_.begin() + static_cast<std::ptrdiff_t>(from);
  if (!std::is_sorted(first, ranges_.end(), earlier)) std::sort(first, ranges_.end(), earlier);
}

void MeasurementQueue::begin(bool sorted) {
  auto fix_by_time = [](const QueuedFix& l, const QueuedFix& r) {
    return l.f.time < r.f.time || (l.f.time == r.f.time && l.seq < r.seq);
  };
  sorted_ = sorted;
  if (sorted_) sort_ranges_by_time(0);
  if (!std::is_sorted(fixes_.begin(), fixes_.end(), fix_by_time)) {
    std::sort(fixes_.begin(), fixes_.end(), fix_by_time);
  }
  ri_ = fi_ = 0;
  step_ = 0;
}

double MeasurementQueue::earliest(double t) const {
  double first = t;
  for (const QueuedRange& q : ranges_) first = std::min(first, q.m.time);
  if (!fixes_.empty()) first = std::min(first, fixes_.front().f.time);
  return first;
}

bool MeasurementQueue::next_step(double t, StepSpan* out) {
  const size_t rn = ranges_.size(), fn = fixes_.size();
  if (!sorted_ && step_ == kPartitionedSteps) {
    sort_ranges_by_time(ri_);
    sorted_ = true;
  }
  ++step_;
  double rt = kNaN;
  if (sorted_) {
    if (ri_ < rn && ranges_[ri_].m.time <= t) rt = ranges_[ri_].m.time;
  } else {
    for (size_t i = ri_; i < rn; ++i) {
      const double ti = ranges_[i].m.time;
      if (ti <= t && !(ti >= rt)) rt = ti;  // the earliest due (NaN compares false)
    }
  }
  const double ft = fi_ < fn && fixes_[fi_].f.time <= t ? fixes_[fi_].f.time : kNaN;
  if (std::isnan(rt) && std::isnan(ft)) return false;
  const double start = std::isnan(rt) ? ft : (std::isnan(ft) ? rt : std::min(rt, ft));
  const double end = start + config_->group_window;
  size_t re = ri_, fe = fi_;
  auto in_step = [end, t](const QueuedRange& q) { return q.m.time <= end && q.m.time <= t; };
  if (sorted_) {
    while (re < rn && in_step(ranges_[re])) ++re;
  } else {
    re = static_cast<size_t>(std::partition(ranges_.begin() + static_cast<std::ptrdiff_t>(ri_), ranges_.end(), in_step) -
                             ranges_.begin());
  }
  while (fe < fn && fixes_[fe].f.time <= end && fixes_[fe].f.time <= t) ++fe;
  *out = {ri_, re, fi_, fe, start};
  ri_ = re;
  fi_ = fe;
  return true;
}

void MeasurementQueue::finish() {
  ranges_.erase(ranges_.begin(), ranges_.begin() + static_cast<std::ptrdiff_t>(ri_));
  fixes_.erase(fixes_.begin(), fixes_.begin() + static_cast<std::ptrdiff_t>(fi_));
  ri_ = fi_ = 0;
}

}  // namespace comocap::filter
