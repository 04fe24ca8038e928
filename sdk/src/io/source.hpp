// A measurement source by URL: udp://HOST:PORT (a live stream) or file://PATH (a recording), in
// front of one Ingest. The engine thread calls drain(); the UDP thread, if any, only produces.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "core/status.hpp"
#include "io/ingest.hpp"
#include "io/recording.hpp"
#include "io/udp.hpp"

namespace comocap::io {

struct SourceConfig {
  IngestConfig ingest;
  bool realtime = false;  // file: release records at the pace of their timestamps
};

class Source {
 public:
  static Status create(const std::string& url, const SourceConfig& config, std::unique_ptr<Source>* out);
  // A source fed only through push calls (no transport).
  static Status create_push(const SourceConfig& config, std::unique_ptr<Source>* out);
  ~Source();

  // Engine thread. Returns SUCCESS, or END_OF_STREAM once a recording has been wholly applied.
  comocap_result drain(RecordSink* sink, size_t max_records, size_t* applied);
  // Engine thread: releases everything held for ordering.
  size_t finish(RecordSink* sink) { return ingest_->flush(sink); }

  Ingest& ingest() { return *ingest_; }
  const Ingest& ingest() const { return *ingest_; }
  bool is_file() const { return recording_ != nullptr; }
  const Recording* recording() const { return recording_.get(); }
  uint16_t local_port() const { return receiver_ ? receiver_->local_port() : 0; }
  const std::string& url() const { return url_; }

 private:
  Source() = default;
  void feed_file();

  std::string url_;
  SourceConfig config_;
  std::unique_ptr<Ingest> ingest_;
  std::unique_ptr<UdpReceiver> receiver_;
  std::unique_ptr<Recording> recording_;
  size_t next_chunk_ = 0;
  bool finished_ = false;
  bool started_ = false;
  std::chrono::steady_clock::time_point wall_start_;
  double stream_start_ = 0.0;
};

}  // namespace comocap::io
