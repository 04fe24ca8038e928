#include "io/source.hpp"

#include <cmath>

namespace comocap::io {

Source::~Source() {
  receiver_.reset();  // stop the producer before the ingest goes
}

Status Source::create_push(const SourceConfig& config, std::unique_ptr<Source>* out) {
  std::unique_ptr<Source> s(new Source());
  s->url_ = "push";
  s->config_ = config;
  COMOCAP_RETURN_IF_ERROR(Ingest::create(config.ingest, &s->ingest_));
  *out = std::move(s);
  return Status::ok();
}

Status Source::create(const std::string& url, const SourceConfig& config, std::unique_ptr<Source>* out) {
  std::unique_ptr<Source> s(new Source());
  s->url_ = url;
  s->config_ = config;
  if (url.rfind("udp://", 0) == 0) {
    Endpoint where;
    COMOCAP_RETURN_IF_ERROR(parse_udp_url(url, &where));
    COMOCAP_RETURN_IF_ERROR(Ingest::create(config.ingest, &s->ingest_));
    COMOCAP_RETURN_IF_ERROR(UdpReceiver::create(where, s->ingest_.get(), &s->receiver_));
  } else if (url.rfind("file://", 0) == 0) {
    const std::string path = url.substr(7);
    if (path.empty()) return {COMOCAP_ERROR_ADDRESS, "\"" + url + "\": no path"};
    s->recording_ = std::make_unique<Recording>();
    COMOCAP_RETURN_IF_ERROR(read_recording(path, s->recording_.get()));
    // A recording's chunks all come from the recorder; the ingest keeps their order and dedup.
    IngestConfig ic = config.ingest;
    ic.senders = {kRecorderSender};
    size_t largest = 0;
    for (const auto& c : s->recording_->chunks) largest = std::max(largest, c.ranges.size());
    ic.queue_capacity = static_cast<uint32_t>(std::max<size_t>(ic.queue_capacity, largest));
    COMOCAP_RETURN_IF_ERROR(Ingest::create(ic, &s->ingest_));
  } else {
    return {COMOCAP_ERROR_ADDRESS, "\"" + url + "\": expected udp://HOST:PORT or file://PATH"};
  }
  *out = std::move(s);
  return Status::ok();
}

void Source::feed_file() {
  const auto& chunks = recording_->chunks;
  if (!started_) {
    started_ = true;
    wall_start_ = std::chrono::steady_clock::now();
    stream_start_ = chunks.empty() || chunks.front().ranges.empty() ? 0.0 : chunks.front().ranges.front().time;
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start_).count();
  while (next_chunk_ < chunks.size()) {
    const RecordedChunk& c = chunks[next_chunk_];
    if (config_.realtime && !c.ranges.empty() && c.ranges.front().time - stream_start_ > elapsed) break;
    if (ingest_->free_space() < c.ranges.size()) break;  // the rest at the next drain
    ingest_->offer_records(kRecorderSender, c.sequence, c.ranges.data(), c.ranges.size());
    ++next_chunk_;
  }
}

comocap_result Source::drain(RecordSink* sink, size_t max_records, size_t* applied) {
  size_t n = 0;
  if (recording_) {
    if (finished_) {
      if (applied) *applied = 0;
      return COMOCAP_END_OF_STREAM;
    }
    feed_file();
    n = ingest_->drain(sink, max_records);
    if (next_chunk_ == recording_->chunks.size() && ingest_->queued() == 0) {
      n += ingest_->flush(sink);
      finished_ = true;
    }
  } else {
    n = ingest_->drain(sink, max_records);
  }
  if (applied) *applied = n;
  return finished_ ? COMOCAP_END_OF_STREAM : COMOCAP_SUCCESS;
}

}  // namespace comocap::io
