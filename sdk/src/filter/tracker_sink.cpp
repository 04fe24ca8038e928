#include "filter/tracker_sink.hpp"

#include <cmath>

namespace comocap::filter {

comocap_result TrackerSink::apply(const RangeMeasurement& m) {
  Status s = tracker_->push_range(m);
  if (!s) {
    last_error_ = s.message();
    return s.code();
  }
  return COMOCAP_SUCCESS;
}

comocap_result TrackerSink::advance(double time) {
  if (std::isfinite(tracker_->time()) && time < tracker_->time()) return COMOCAP_SUCCESS;
  Status s = tracker_->advance(time);
  if (!s) {
    last_error_ = s.message();
    return s.code();
  }
  return COMOCAP_SUCCESS;
}

}  // namespace comocap::filter
