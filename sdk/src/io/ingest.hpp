// Ingest: the path from decoded packets to the filter.
//
//   producer side (any thread; the UDP thread, a file reader, the C API's push calls)
//     offer_datagram() -> decode + validate -> sender known? -> duplicate (sender, sequence)? ->
//     bounded queue (whole datagrams; when full the newest datagram is dropped and its records are
//     counted as queue overflows: the network thread never waits for the engine)
//   consumer side (the engine thread only)
//     drain() -> late? -> reorder buffer (timestamp order, window W seconds of event time) ->
//     RecordSink (the filter), in the canonical order (time, sender, sequence, index)
//
// A record is released once the newest timestamp seen is at least W past it; a record that arrives
// after one with a later timestamp has been released is late (counted, dropped). In stepped mode
// the records of one timestamp are handed over together, sorted, and followed by advance(time), so
// what the filter computes depends only on the set of records, never on how they arrived: the
// same recording replays bit for bit, and a stream reordered or duplicated within the window gives
// the clean stream's estimates.
//
// All storage is allocated at construction; offer and drain do not allocate.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/record_sink.hpp"
#include "core/status.hpp"
#include "core/types.hpp"
#include "io/wire.hpp"

namespace comocap::io {

// Counters per sender. Datagram counters (malformed, crc_failures) count datagrams; the others
// count records.
struct SenderStats {
  uint32_t sender = 0;
  uint64_t received = 0;        // records in valid datagrams
  uint64_t applied = 0;         // records the sink accepted
  uint64_t late = 0;            // records older than the reorder window allows (or the filter's tolerance)
  uint64_t duplicate = 0;       // records of a (sender, sequence) already seen
  uint64_t malformed = 0;       // datagrams refused by the decoder (all reasons, CRC included)
  uint64_t crc_failures = 0;    // of those, CRC mismatches
  uint64_t queue_overflows = 0; // records dropped because the queue was full
  uint64_t invalid = 0;         // records the filter refused (unknown id, range out of domain, ...)
};

// Counters not tied to a known sender.
struct IngestTotals {
  SenderStats all;                 // the sum over every sender plus the unattributed ones
  uint64_t datagrams = 0;          // offered, valid or not
  uint64_t unknown_sender = 0;     // records from senders not in the list (dropped)
  uint64_t unattributed_malformed = 0;  // malformed datagrams whose sender field is not a known sender
  uint64_t reorder_overflows = 0;  // records released early because the reorder buffer was full
  uint64_t other_packets = 0;      // valid rig / clock / truth packets (not measurements)
  // Refused datagrams by reason, indexed by DecodeError ([None] stays 0); they sum to all.malformed.
  uint64_t rejected[kDecodeErrorCount] = {};
};

// Where released records go (core/record_sink.hpp): the filter's adapter is
// filter::TrackerSink; benchmarks count.
using RecordSink = comocap::RecordSink;

enum class ApplyMode {
  Push,     // hand records to the sink as soon as the window releases them; the engine advances
  Stepped,  // per timestamp: the sorted records, then sink.advance(time) (deterministic)
};

struct IngestConfig {
  double reorder_window = 0.0;       // s of event time
  uint32_t queue_capacity = 1u << 16;   // records between producer and engine
  uint32_t reorder_capacity = 1u << 16; // records held for ordering
  ApplyMode mode = ApplyMode::Stepped;
  // Known senders; the dedup and statistics tables have one slot each. Empty = accept any sender
  // id up to max_senders distinct ones (the rest count as unknown).
  std::vector<uint32_t> senders;
  uint32_t max_senders = 1024;
  // False: records reach the sink in queue order, none held for ordering or dropped as late; the
  // sink's own time rule judges them (the plugin's inbox: the tracker's time tolerance). Push only.
  bool reorder = true;
  // False: only records are offered, never datagrams, so the queue may hold less than one full
  // datagram (at least 1 record).
  bool datagrams = true;
  Status validate() const;
};

// A record with where it came from and when it arrived.
struct QueuedRecord {
  RangeMeasurement m;
  uint32_t sender = 0;
  uint32_t sequence = 0;
  uint32_t index = 0;        // position in its datagram
  uint32_t slot = 0;         // statistics slot of the sender
  int64_t arrival_ns = 0;    // CLOCK_REALTIME ns when the datagram arrived (0 = unknown)
};

class Ingest {
 public:
  static Status create(const IngestConfig& config, std::unique_ptr<Ingest>* out);
  ~Ingest();

  // ---- producer side: any thread, serialised internally (a short lock per datagram) ----
  // Decodes one datagram and queues its records. Returns what the decoder found (None = ok; a
  // duplicate or unknown sender is not a decode error).
  DecodeError offer_datagram(const void* data, size_t size, int64_t arrival_ns = 0);
  // A datagram the socket reported as longer than the receive buffer.
  void offer_oversized();
  // Records decoded elsewhere (the C API's push, a file). Same dedup and queue rules.
  enum class Offer { Queued, UnknownSender, Duplicate, TooOld, QueueFull };
  Offer offer_records(uint32_t sender, uint32_t sequence, const RangeMeasurement* records,
                     size_t count, int64_t arrival_ns = 0);
  // Records without a sequence number of their own (the plugin's inbox): nothing to deduplicate;
  // queued whole or refused whole (QueueFull) like a datagram, never partly.
  // The records are the C API's structs, converted as they are copied in (their next chains are
  // not followed).
  Offer offer_unsequenced(uint32_t sender, const comocap_range_measurement* records, size_t count);
  // The most records ever waiting in the queue at once.
  size_t high_water() const;
  // The last clock packet seen (sender, info); false when none.
  bool last_clock(uint32_t* sender, ClockInfo* info) const;

  // Blocks up to timeout_s until the queue is not empty (for an engine-side feeder thread).
  bool wait(double timeout_s);

  // ---- consumer side: the engine thread only ----
  // Moves up to max_records (0 = all) from the queue through ordering into the sink.
  // Returns how many records the sink accepted.
  size_t drain(RecordSink* sink, size_t max_records = 0);
  // End of stream: releases everything held for ordering (and closes the last timestamp).
  size_t flush(RecordSink* sink);
  // Applied records are also passed to this observer (the recorder). May be null.
  void set_observer(RecordSink* observer) { observer_ = observer; }
  // For latency measurement: after each applied record, now - arrival (ns) is appended while
  // the vector has spare capacity (never reallocated here).
  void set_latency_log(std::vector<int64_t>* log) { latency_log_ = log; }

  // ---- statistics: any thread (relaxed counters, each exact, not a consistent snapshot) ----
  std::vector<SenderStats> sender_stats() const;
  IngestTotals totals() const;
  size_t queued() const;
  size_t free_space() const;
  size_t held() const { return held_.load(std::memory_order_relaxed); }
  const IngestConfig& config() const { return config_; }

 private:
  struct Slot;
  explicit Ingest(const IngestConfig& config);
  Slot* slot_for(uint32_t sender);  // producer lock held
  template <typename Get>
  Offer enqueue(uint32_t sender, const uint32_t* sequence, size_t n, int64_t arrival_ns, Get&& get);
  void release(const QueuedRecord& r, RecordSink* sink, size_t* applied);
  void apply_one(const QueuedRecord& r, RecordSink* sink, size_t* applied);
  void close_open(RecordSink* sink, size_t* applied);

  IngestConfig config_;
  // Producer side.
  mutable std::mutex mutex_;  // guards the queue ring and the dedup windows
  std::condition_variable nonempty_;
  std::vector<QueuedRecord> ring_;
  size_t head_ = 0, count_ = 0, high_water_ = 0;
  std::vector<std::unique_ptr<Slot>> slots_;
  std::vector<std::pair<uint32_t, Slot*>> slot_index_;  // sorted by sender (fixed list) or open
  bool open_senders_ = false;
  std::atomic<uint64_t> datagrams_{0}, unknown_sender_{0}, unattributed_malformed_{0},
      other_packets_{0}, reorder_overflows_{0};
  std::atomic<uint64_t> rejected_[kDecodeErrorCount] = {};
  mutable std::mutex clock_mutex_;
  bool have_clock_ = false;
  uint32_t clock_sender_ = 0;
  ClockInfo clock_;
  // Consumer side.
  std::vector<QueuedRecord> batch_;  // drained from the ring
  std::vector<QueuedRecord> heap_;   // reorder buffer (min-heap on canonical order)
  std::vector<QueuedRecord> open_;   // stepped mode: released records of the open timestamp
  std::atomic<size_t> held_{0};
  double newest_seen_;
  double last_released_;
  RecordSink* observer_ = nullptr;
  std::vector<int64_t>* latency_log_ = nullptr;
};

// CLOCK_REALTIME in ns (the clock of SO_TIMESTAMPNS).
int64_t realtime_ns();

}  // namespace comocap::io
