// The C entry points of comocap_io.h: sources, statistics, recorders and the datagram encoder.
#include <cmath>
#include <mutex>

#include "api/api_internal.hpp"
#include "comocap/comocap_io.h"
#include "filter/tracker_sink.hpp"
#include "io/recording.hpp"
#include "io/source.hpp"
#include "io/wire.hpp"

using comocap::Status;
using comocap::api::guard;
using comocap::api::invalid_message;
using comocap::api::publish;
using comocap::api::resolve;
using comocap::api::retire;
using comocap::api::RigObject;
namespace io = comocap::io;
namespace filter = comocap::filter;

namespace {

struct RecorderObject : comocap::api::HandleBase {
  static constexpr comocap::handles::Kind kKind = comocap::handles::Kind::kRecorder;
  using Handle = comocap_recorder;
  std::unique_ptr<io::RecordingWriter> writer;
};

struct SourceObject : comocap::api::HandleBase {
  static constexpr comocap::handles::Kind kKind = comocap::handles::Kind::kSource;
  using Handle = comocap_source;
  std::unique_ptr<io::Source> source;
  comocap_tracker tracker = nullptr;  // handles, resolved at each use: a destroyed one is refused
  std::unique_ptr<filter::TrackerSink> sink;
  comocap_recorder recorder = nullptr;
  // The producer side may run on other threads: its own messages stay out of last_error.
};

// A failed create (or a call without a handle): its message goes to the calling thread's slot.
comocap_result create_failed(comocap::api::HandleBase& slot, const Status& s) { return slot.fail(s); }

bool to_range(const comocap_range_measurement& in, comocap::RangeMeasurement* out) {
  if (in.type != COMOCAP_TYPE_RANGE_MEASUREMENT) return false;
  out->time = in.time;
  out->from = in.from_id;
  out->to = in.to_id;
  out->range = in.range;
  out->sigma = in.sigma;
  out->flags = in.flags;
  return true;
}

Status check_ranges(const comocap_range_measurement* ranges, uint32_t count) {
  if (count > 0 && ranges == nullptr) return {COMOCAP_ERROR_INVALID_ARGUMENT, "ranges is NULL"};
  for (uint32_t i = 0; i < count; ++i) {
    if (ranges[i].type != COMOCAP_TYPE_RANGE_MEASUREMENT) {
      return {COMOCAP_ERROR_STRUCTURE_TYPE, "ranges[" + std::to_string(i) + "]: wrong structure type tag"};
    }
    if (!std::isfinite(ranges[i].time) || !std::isfinite(ranges[i].range) || !std::isfinite(ranges[i].sigma)) {
      return {COMOCAP_ERROR_NOT_FINITE, "ranges[" + std::to_string(i) + "]: time, range and sigma must be finite"};
    }
    if ((ranges[i].flags & ~io::kKnownRangeFlags) != 0) {
      return {COMOCAP_ERROR_INVALID_ARGUMENT, "ranges[" + std::to_string(i) + "]: unknown flag bits"};
    }
  }
  return Status::ok();
}

void copy_stats(const io::SenderStats& s, comocap_sender_stats* out) {
  out->sender = s.sender;
  out->received = s.received;
  out->applied = s.applied;
  out->late = s.late;
  out->duplicate = s.duplicate;
  out->malformed = s.malformed;
  out->crc_failures = s.crc_failures;
  out->queue_overflows = s.queue_overflows;
  out->invalid = s.invalid;
}

// Connects the source's sink to the tracker's current object and the recorder as observer.
comocap_result engine_side(SourceObject* source) {
  comocap::filter::Tracker* t = comocap::api::tracker_of(source->tracker);
  if (!t) return source->fail(COMOCAP_ERROR_CALL_ORDER, "no live tracker attached (comocap_source_attach)");
  if (!source->sink) source->sink = std::make_unique<filter::TrackerSink>(t);
  RecorderObject* recorder = resolve<RecorderObject>(source->recorder);
  source->source->ingest().set_observer(recorder ? recorder->writer.get() : nullptr);
  return COMOCAP_SUCCESS;
}

}  // namespace

extern "C" {

COMOCAP_API comocap_result comocap_source_create(const char* url, const comocap_source_config* config,
                                                 comocap_source* out_source) {
  return comocap::api::thread_call([&](comocap::api::HandleBase& slot) {
    if (out_source == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_source is NULL");
    *out_source = nullptr;
    if (url == nullptr) return create_failed(slot, {COMOCAP_ERROR_INVALID_ARGUMENT, "url is NULL"});
    const comocap_source_config defaults = COMOCAP_SOURCE_CONFIG_INIT;
    const comocap_source_config& c = config ? *config : defaults;
    if (c.type != COMOCAP_TYPE_SOURCE_CONFIG) {
      return create_failed(slot, {COMOCAP_ERROR_STRUCTURE_TYPE, "comocap_source_config: wrong structure type tag"});
    }
    if (c.apply_mode != COMOCAP_APPLY_STEPPED && c.apply_mode != COMOCAP_APPLY_PUSH) {
      return create_failed(slot, {COMOCAP_ERROR_CONFIG_INVALID, "apply_mode must be STEPPED or PUSH"});
    }
    if (c.sender_count > 0 && c.senders == nullptr) {
      return create_failed(slot, {COMOCAP_ERROR_INVALID_ARGUMENT, "senders is NULL with sender_count > 0"});
    }
    io::SourceConfig sc;
    sc.ingest.reorder_window = c.reorder_window;
    sc.ingest.queue_capacity = c.queue_capacity;
    sc.ingest.reorder_capacity = c.reorder_capacity;
    sc.ingest.mode = c.apply_mode == COMOCAP_APPLY_PUSH ? io::ApplyMode::Push : io::ApplyMode::Stepped;
    sc.ingest.senders.assign(c.senders, c.senders + c.sender_count);
    sc.realtime = c.realtime != 0;
    auto object = std::make_unique<SourceObject>();
    const std::string u(url);
    Status s = u == "push:" ? io::Source::create_push(sc, &object->source) : io::Source::create(u, sc, &object->source);
    if (!s) return create_failed(slot, s);
    *out_source = publish(std::move(object));  // a full table: the source (and its thread) is stopped
    if (*out_source == nullptr) return create_failed(slot, {COMOCAP_ERROR_OUT_OF_MEMORY, comocap::api::kHandleTableFull});
    return slot.ok();
  });
}

COMOCAP_API void comocap_source_destroy(comocap_source source) { retire<SourceObject>(source); }

COMOCAP_API const char* comocap_source_last_error(comocap_source source_h) {
  const SourceObject* source = resolve<SourceObject>(source_h);
  return source ? source->last_error.c_str() : invalid_message<SourceObject>(source_h);
}

COMOCAP_API comocap_result comocap_source_get_local_port(comocap_source source_h, uint16_t* out_port) {
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(source, [&] {
    if (!out_port) return source->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_port is NULL");
    *out_port = source->source->local_port();
    return source->ok();
  });
}

COMOCAP_API comocap_result comocap_source_attach(comocap_source source_h, comocap_tracker tracker) {
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(source, [&] {
    if (tracker != nullptr && !comocap::api::tracker_of(tracker)) {
      return source->fail(COMOCAP_ERROR_HANDLE_INVALID, invalid_message<comocap::api::TrackerObject>(tracker));
    }
    source->tracker = tracker;
    source->sink.reset();
    return source->ok();
  });
}

COMOCAP_API comocap_result comocap_source_drain(comocap_source source_h, uint32_t max_records,
                                                uint32_t* out_applied) {
  if (out_applied) *out_applied = 0;
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(source, [&] {
    const comocap_result r = engine_side(source);
    if (r != COMOCAP_SUCCESS) return r;
    size_t applied = 0;
    const comocap_result d = source->source->drain(source->sink.get(), max_records, &applied);
    if (out_applied) *out_applied = static_cast<uint32_t>(applied);
    source->last_error.clear();
    return d;
  });
}

COMOCAP_API comocap_result comocap_source_finish(comocap_source source_h, uint32_t* out_applied) {
  if (out_applied) *out_applied = 0;
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(source, [&] {
    const comocap_result r = engine_side(source);
    if (r != COMOCAP_SUCCESS) return r;
    const size_t applied = source->source->finish(source->sink.get());
    if (out_applied) *out_applied = static_cast<uint32_t>(applied);
    return source->ok();
  });
}

COMOCAP_API comocap_result comocap_source_wait(comocap_source source_h, double timeout_s, comocap_bool32* out_ready) {
  if (out_ready) *out_ready = COMOCAP_FALSE;
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (!std::isfinite(timeout_s) || timeout_s < 0.0) return COMOCAP_ERROR_INVALID_ARGUMENT;
  return guard(nullptr, [&] {
    const bool ready = source->source->ingest().wait(timeout_s);
    if (out_ready) *out_ready = ready ? COMOCAP_TRUE : COMOCAP_FALSE;
    return COMOCAP_SUCCESS;
  });
}

COMOCAP_API comocap_result comocap_source_push_datagram(comocap_source source_h, const void* data, size_t size) {
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (data == nullptr && size > 0) return COMOCAP_ERROR_INVALID_ARGUMENT;
  // Producer side: no last-error message here (it may run beside the engine side).
  return guard(nullptr, [&] {
    const io::DecodeError e = source->source->ingest().offer_datagram(data ? data : "", size, io::realtime_ns());
    return io::decode_error_code(e);
  });
}

COMOCAP_API comocap_result comocap_source_push_ranges(comocap_source source_h, uint32_t sender, uint32_t sequence,
                                                      const comocap_range_measurement* ranges, uint32_t count) {
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(nullptr, [&] {
    const Status s = check_ranges(ranges, count);
    if (!s) return s.code();
    if (count > io::kMaxRecordsPerDatagram) return COMOCAP_ERROR_INVALID_ARGUMENT;
    comocap::RangeMeasurement buf[64];
    io::Ingest& in = source->source->ingest();
    io::Ingest::Offer offer;
    if (count <= 64) {
      for (uint32_t i = 0; i < count; ++i) to_range(ranges[i], &buf[i]);
      offer = in.offer_records(sender, sequence, buf, count, io::realtime_ns());
    } else {
      std::vector<comocap::RangeMeasurement> v(count);
      for (uint32_t i = 0; i < count; ++i) to_range(ranges[i], &v[i]);
      offer = in.offer_records(sender, sequence, v.data(), count, io::realtime_ns());
    }
    if (offer == io::Ingest::Offer::UnknownSender) return COMOCAP_ERROR_UNKNOWN_ID;
    if (offer == io::Ingest::Offer::QueueFull) return COMOCAP_ERROR_QUEUE_FULL;
    return COMOCAP_SUCCESS;  // a duplicate or a too-old sequence: counted, nothing to apply
  });
}

COMOCAP_API comocap_result comocap_source_get_sender_stats(comocap_source source_h, uint32_t capacity,
                                                           uint32_t* out_count, comocap_sender_stats* out_stats) {
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (!out_count) return COMOCAP_ERROR_INVALID_ARGUMENT;
  return guard(nullptr, [&] {
    const auto stats = source->source->ingest().sender_stats();
    *out_count = static_cast<uint32_t>(stats.size());
    if (capacity == 0) return COMOCAP_SUCCESS;
    if (capacity < stats.size()) return COMOCAP_ERROR_SIZE_INSUFFICIENT;
    if (!out_stats) return COMOCAP_ERROR_INVALID_ARGUMENT;
    for (size_t i = 0; i < stats.size(); ++i) {
      if (out_stats[i].type != COMOCAP_TYPE_SENDER_STATS) return COMOCAP_ERROR_STRUCTURE_TYPE;
    }
    for (size_t i = 0; i < stats.size(); ++i) copy_stats(stats[i], &out_stats[i]);
    return COMOCAP_SUCCESS;
  });
}

COMOCAP_API comocap_result comocap_source_get_totals(comocap_source source_h, comocap_source_totals* out) {
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (!out) return COMOCAP_ERROR_INVALID_ARGUMENT;
  if (out->type != COMOCAP_TYPE_SOURCE_TOTALS || out->all.type != COMOCAP_TYPE_SENDER_STATS) {
    return COMOCAP_ERROR_STRUCTURE_TYPE;
  }
  return guard(nullptr, [&] {
    const io::Ingest& in = source->source->ingest();
    const io::IngestTotals t = in.totals();
    copy_stats(t.all, &out->all);
    out->datagrams = t.datagrams;
    out->unknown_sender = t.unknown_sender;
    out->reorder_overflows = t.reorder_overflows;
    out->queued = in.queued();
    out->held = in.held();
    const io::Recording* rec = source->source->recording();
    out->file_skipped_bytes = rec ? rec->skipped_bytes : 0;
    out->file_chunks = rec ? rec->chunks.size() : 0;
    return COMOCAP_SUCCESS;
  });
}

COMOCAP_API comocap_result comocap_source_get_rig(comocap_source source_h, comocap_rig rig_h) {
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  RigObject* rig = resolve<RigObject>(rig_h);
  return guard(source, [&] {
    if (rig == nullptr) return source->fail(COMOCAP_ERROR_HANDLE_INVALID, invalid_message<RigObject>(rig_h));
    const io::Recording* rec = source->source->recording();
    if (!rec || !rec->has_rig) return source->fail(COMOCAP_NOT_READY, "this source carries no rig");
    if (!rig->rig.users().empty() || !rig->rig.transceivers().empty()) {
      return source->fail(COMOCAP_ERROR_CALL_ORDER, "comocap_source_get_rig needs an empty rig");
    }
    rig->rig = rec->rig;
    return source->ok();
  });
}

COMOCAP_API comocap_result comocap_source_set_recorder(comocap_source source_h, comocap_recorder recorder) {
  SourceObject* source = resolve<SourceObject>(source_h);
  if (source == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(source, [&] {
    RecorderObject* object = resolve<RecorderObject>(recorder);
    if (recorder != nullptr && object == nullptr) {
      return source->fail(COMOCAP_ERROR_HANDLE_INVALID, invalid_message<RecorderObject>(recorder));
    }
    source->recorder = recorder;
    source->source->ingest().set_observer(object ? object->writer.get() : nullptr);
    return source->ok();
  });
}

COMOCAP_API comocap_result comocap_recorder_create(const char* path, comocap_rig rig_h,
                                                   const comocap_recorder_config* config,
                                                   comocap_recorder* out_recorder) {
  return comocap::api::thread_call([&](comocap::api::HandleBase& slot) {
    if (out_recorder == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_recorder is NULL");
    *out_recorder = nullptr;
    const RigObject* rig = resolve<RigObject>(rig_h);
    if (rig == nullptr) return create_failed(slot, {COMOCAP_ERROR_HANDLE_INVALID, invalid_message<RigObject>(rig_h)});
    if (path == nullptr) return create_failed(slot, {COMOCAP_ERROR_INVALID_ARGUMENT, "path is NULL"});
    const comocap_recorder_config defaults = COMOCAP_RECORDER_CONFIG_INIT;
    const comocap_recorder_config& c = config ? *config : defaults;
    if (c.type != COMOCAP_TYPE_RECORDER_CONFIG) {
      return create_failed(slot, {COMOCAP_ERROR_STRUCTURE_TYPE, "comocap_recorder_config: wrong structure type tag"});
    }
    io::RecorderConfig rc;
    rc.flush_period = c.flush_period;
    rc.max_chunk_records = c.max_chunk_records;
    rc.sync = c.sync != 0;
    auto object = std::make_unique<RecorderObject>();
    const Status s = io::RecordingWriter::create(path, rig->rig, rc, &object->writer);
    if (!s) return create_failed(slot, s);
    *out_recorder = publish(std::move(object));
    if (*out_recorder == nullptr) return create_failed(slot, {COMOCAP_ERROR_OUT_OF_MEMORY, comocap::api::kHandleTableFull});
    return slot.ok();
  });
}

COMOCAP_API void comocap_recorder_destroy(comocap_recorder recorder) { retire<RecorderObject>(recorder); }

COMOCAP_API const char* comocap_recorder_last_error(comocap_recorder recorder_h) {
  const RecorderObject* recorder = resolve<RecorderObject>(recorder_h);
  return recorder ? recorder->last_error.c_str() : invalid_message<RecorderObject>(recorder_h);
}

COMOCAP_API comocap_result comocap_recorder_write_ranges(comocap_recorder recorder_h,
                                                         const comocap_range_measurement* ranges, uint32_t count) {
  RecorderObject* recorder = resolve<RecorderObject>(recorder_h);
  if (recorder == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(recorder, [&] {
    const Status s = check_ranges(ranges, count);
    if (!s) return recorder->fail(s);
    for (uint32_t i = 0; i < count; ++i) {
      comocap::RangeMeasurement m;
      to_range(ranges[i], &m);
      const Status w = recorder->writer->add_range(m);
      if (!w) return recorder->fail(w);
    }
    return recorder->ok();
  });
}

COMOCAP_API comocap_result comocap_recorder_flush(comocap_recorder recorder_h) {
  RecorderObject* recorder = resolve<RecorderObject>(recorder_h);
  if (recorder == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(recorder, [&] {
    const Status s = recorder->writer->flush();
    return s ? recorder->ok() : recorder->fail(s);
  });
}

COMOCAP_API comocap_result comocap_recorder_get_counts(comocap_recorder recorder_h, uint64_t* out_chunks,
                                                       uint64_t* out_records) {
  RecorderObject* recorder = resolve<RecorderObject>(recorder_h);
  if (recorder == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (out_chunks) *out_chunks = recorder->writer->chunks_written();
  if (out_records) *out_records = recorder->writer->records_written();
  return COMOCAP_SUCCESS;
}

COMOCAP_API comocap_result comocap_encode_ranges(uint32_t sender, uint32_t sequence,
                                                 const comocap_range_measurement* ranges, uint32_t count,
                                                 void* buffer, size_t capacity, size_t* out_size) {
  return comocap::api::thread_call([&](comocap::api::HandleBase& slot) {
    if (out_size == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_size is NULL");
    *out_size = 0;
    const Status s = check_ranges(ranges, count);
    if (!s) return slot.fail(s);
    if (count > io::kMaxRecordsPerDatagram) {
      return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "more than " + std::to_string(io::kMaxRecordsPerDatagram) +
                                                           " records for one datagram");
    }
    const size_t need = io::kPacketOverhead + count * io::kRangeRecordBytes;
    *out_size = need;
    if (capacity < need) {
      return slot.fail(COMOCAP_ERROR_SIZE_INSUFFICIENT, "capacity " + std::to_string(capacity) + " < " +
                                                            std::to_string(need) + " bytes");
    }
    if (buffer == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "buffer is NULL");
    std::vector<comocap::RangeMeasurement> v(count);
    for (uint32_t i = 0; i < count; ++i) to_range(ranges[i], &v[i]);
    io::encode_ranges_into(sender, sequence, v.data(), count, static_cast<unsigned char*>(buffer), capacity);
    return slot.ok();
  });
}

}  // extern "C"
