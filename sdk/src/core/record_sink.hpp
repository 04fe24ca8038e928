// Where measurements released by a source go (io::Ingest hands them over one by one). The
// interface lives in core so that the source (io) and the filter's adapter
// (filter/tracker_sink.hpp) both depend on core only: io feeds the filter without linking it.
#pragma once

#include "comocap/comocap.h"
#include "core/types.hpp"

namespace comocap {

class RecordSink {
 public:
  virtual ~RecordSink() = default;
  // COMOCAP_SUCCESS when applied; TIME_BACKWARDS counts as late; any other error as invalid.
  virtual comocap_result apply(const RangeMeasurement& m) = 0;
  // Stepped mode: every record up to `time` has been handed over.
  virtual comocap_result advance(double time) = 0;
};

}  // namespace comocap
