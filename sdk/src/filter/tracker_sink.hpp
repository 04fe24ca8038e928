// The tracker as a record sink: what a source (io::Ingest) hands over is queued on the tracker,
// and stepped sources advance it (core/record_sink.hpp).
#pragma once

#include <string>

#include "core/record_sink.hpp"
#include "filter/tracker.hpp"

namespace comocap::filter {

class TrackerSink final : public RecordSink {
 public:
  explicit TrackerSink(Tracker* tracker) : tracker_(tracker) {}
  comocap_result apply(const RangeMeasurement& m) override;
  comocap_result advance(double time) override;
  const std::string& last_error() const { return last_error_; }

 private:
  Tracker* tracker_;
  std::string last_error_;
};

}  // namespace comocap::filter
