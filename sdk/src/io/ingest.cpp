#include "io/ingest.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>


namespace comocap::io {
namespace {

// Datagrams whose sequence is this far behind the sender's newest are too old to be told apart
// from duplicates; they count as late.
constexpr uint32_t kDedupWindow = 1024;

// The canonical order of records: what the filter sees never depends on arrival order.
bool canonical_less(const QueuedRecord& a, const QueuedRecord& b) {
  if (a.m.time != b.m.time) return a.m.time < b.m.time;
  if (a.sender != b.sender) return a.sender < b.sender;
  if (a.sequence != b.sequence) return a.sequence < b.sequence;
  return a.index < b.index;
}
// std heap functions build a max-heap; this comparator puts the canonical minimum on top.
bool heap_greater(const QueuedRecord& a, const QueuedRecord& b) { return canonical_less(b, a); }

}  // namespace

int64_t realtime_ns() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

struct Ingest::Slot {
  uint32_t sender = 0;
  uint32_t index = 0;  // in slots_
  // Statistics (written by producer or consumer, read by anyone).
  std::atomic<uint64_t> received{0}, applied{0}, late{0}, duplicate{0}, malformed{0},
      crc_failures{0}, queue_overflows{0}, invalid{0};
  // Dedup window (producer lock held): bit k = sequence (newest - k) seen.
  bool any = false;
  uint32_t newest = 0;
  uint64_t seen[kDedupWindow / 64] = {};

  // Returns +1 for a new sequence (and marks it), 0 for a duplicate, -1 for one too old to tell.
  int mark(uint32_t sequence) {
    if (!any) {
      any = true;
      newest = sequence;
      std::fill(std::begin(seen), std::end(seen), 0);
      seen[0] = 1;
      return 1;
    }
    const int32_t ahead = static_cast<int32_t>(sequence - newest);
    if (ahead > 0) {
      shift(static_cast<uint32_t>(ahead));
      newest = sequence;
      seen[0] |= 1;
      return 1;
    }
    const uint32_t age = static_cast<uint32_t>(-static_cast<int64_t>(ahead));
    if (age >= kDedupWindow) return -1;
    uint64_t& word = seen[age / 64];
    const uint64_t bit = 1ull << (age % 64);
    if (word & bit) return 0;
    word |= bit;
    return 1;
  }
  void shift(uint32_t by) {
    constexpr uint32_t kWords = kDedupWindow / 64;
    if (by >= kDedupWindow) {
      std::fill(std::begin(seen), std::end(seen), 0);
      return;
    }
    const uint32_t words = by / 64, bits = by % 64;
    for (int i = static_cast<int>(kWords) - 1; i >= 0; --i) {
      const int src = i - static_cast<int>(words);
      uint64_t v = src >= 0 ? seen[src] << bits : 0;
      if (bits && src - 1 >= 0) v |= seen[src - 1] >> (64 - bits);
      seen[i] = v;
    }
  }
};

Status IngestConfig::validate() const {
  if (!std::isfinite(reorder_window) || reorder_window < 0.0 || reorder_window > 60.0) {
    return {COMOCAP_ERROR_CONFIG_INVALID, "reorder window must be in [0, 60] s"};
  }
  const uint32_t min_queue = datagrams ? static_cast<uint32_t>(kMaxRecordsPerDatagram) : 1u;
  if (queue_capacity < min_queue || queue_capacity > (1u << 26)) {
    return {COMOCAP_ERROR_CONFIG_INVALID,
            "queue capacity must be in [" + std::to_string(min_queue) + ", 2^26] records"};
  }
  if (!reorder && mode != ApplyMode::Push) {
    return {COMOCAP_ERROR_CONFIG_INVALID, "records without reordering need the push apply mode"};
  }
  if (reorder_capacity < 1 || reorder_capacity > (1u << 26)) {
    return {COMOCAP_ERROR_CONFIG_INVALID, "reorder capacity must be in [1, 2^26] records"};
  }
  if (senders.empty() && (max_senders < 1 || max_senders > 65536)) {
    return {COMOCAP_ERROR_CONFIG_INVALID, "max senders must be in [1, 65536]"};
  }
  std::vector<uint32_t> sorted = senders;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
    return {COMOCAP_ERROR_DUPLICATE_ID, "the sender list names a sender twice"};
  }
  return Status::ok();
}

Ingest::Ingest(const IngestConfig& config)
    : config_(config),
      newest_seen_(-std::numeric_limits<double>::infinity()),
      last_released_(-std::numeric_limits<double>::infinity()) {}

Ingest::~Ingest() = default;

Status Ingest::create(const IngestConfig& config, std::unique_ptr<Ingest>* out) {
  COMOCAP_RETURN_IF_ERROR(config.validate());
  std::unique_ptr<Ingest> in(new Ingest(config));
  in->ring_.resize(config.queue_capacity);
  // Filled once and emptied (capacity kept): every page is in memory now, so the first large drain
  // after a stall does not fault pages in on the engine thread, and the footprint does not creep.
  in->batch_.resize(config.queue_capacity);
  in->batch_.clear();
  in->heap_.resize(config.reorder_capacity);
  in->heap_.clear();
  in->open_.resize(config.reorder_capacity);
  in->open_.clear();
  in->open_senders_ = config.senders.empty();
  const size_t n = in->open_senders_ ? config.max_senders : config.senders.size();
  in->slots_.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    in->slots_.push_back(std::make_unique<Slot>());
    in->slots_.back()->index = static_cast<uint32_t>(i);
  }
  in->slot_index_.reserve(n);
  if (!in->open_senders_) {
    for (size_t i = 0; i < n; ++i) {
      in->slots_[i]->sender = config.senders[i];
      in->slot_index_.push_back({config.senders[i], in->slots_[i].get()});
    }
    std::sort(in->slot_index_.begin(), in->slot_index_.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
  }
  *out = std::move(in);
  return Status::ok();
}

Ingest::Slot* Ingest::slot_for(uint32_t sender) {
  auto it = std::lower_bound(slot_index_.begin(), slot_index_.end(), sender,
                             [](const auto& e, uint32_t s) { return e.first < s; });
  if (it != slot_index_.end() && it->first == sender) return it->second;
  if (!open_senders_ || slot_index_.size() >= slots_.size()) return nullptr;
  Slot* slot = slots_[slot_index_.size()].get();
  slot->sender = sender;
  slot_index_.insert(it, {sender, slot});  // within reserved capacity: no allocation
  return slot;
}

DecodeError Ingest::offer_datagram(const void* data, size_t size, int64_t arrival_ns) {
  datagrams_.fetch_add(1, std::memory_order_relaxed);
  PacketView view;
  const DecodeError e = decode_packet(data, size, kMaxDatagramBytes, true, &view);
  if (e != DecodeError::None) {
    rejected_[static_cast<size_t>(e)].fetch_add(1, std::memory_order_relaxed);
    // Attribute to a sender only when the header's sender field names a known one.
    Slot* slot = nullptr;
    if (size >= 12 && e != DecodeError::Magic && e != DecodeError::Oversized) {
      uint32_t sender;
      std::memcpy(&sender, static_cast<const unsigned char*>(data) + 8, 4);
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = std::lower_bound(slot_index_.begin(), slot_index_.end(), sender,
                                 [](const auto& x, uint32_t s) { return x.first < s; });
      if (it != slot_index_.end() && it->first == sender) slot = it->second;
    }
    if (slot) {
      slot->malformed.fetch_add(1, std::memory_order_relaxed);
      if (e == DecodeError::Checksum) slot->crc_failures.fetch_add(1, std::memory_order_relaxed);
    } else {
      unattributed_malformed_.fetch_add(1, std::memory_order_relaxed);
    }
    return e;
  }
  if (view.header.kind == PacketKind::Clock) {
    std::lock_guard<std::mutex> lock(clock_mutex_);
    have_clock_ = true;
    clock_sender_ = view.header.sender;
    clock_ = clock_record(view);
  }
  if (view.header.kind != PacketKind::Measurements) {
    other_packets_.fetch_add(1, std::memory_order_relaxed);
    return DecodeError::None;
  }
  // Dropped records (unknown sender, duplicate, overflow) are counted; they are not decode errors.
  const uint32_t sequence = view.header.sequence;
  enqueue(view.header.sender, &sequence, view.header.record_count, arrival_ns,
          [&view](size_t i) { return range_record(view, i); });
  return DecodeError::None;
}

template <typename Get>
Ingest::Offer Ingest::enqueue(uint32_t sender, const uint32_t* sequence, size_t n, int64_t arrival_ns, Get&& get) {
  std::unique_lock<std::mutex> lock(mutex_);
  Slot* slot = slot_for(sender);
  if (!slot) {
    lock.unlock();
    unknown_sender_.fetch_add(n, std::memory_order_relaxed);
    return Offer::UnknownSender;
  }
  slot->received.fetch_add(n, std::memory_order_relaxed);
  if (ring_.size() - count_ < n) {
    // Overflow policy: the newest datagram is dropped whole and not marked as seen (a resend
    // may still come in); what is queued stays.
    slot->queue_overflows.fetch_add(n, std::memory_order_relaxed);
    return Offer::QueueFull;
  }
  const int fresh = sequence ? slot->mark(*sequence) : 1;  // unsequenced records are all new
  if (fresh <= 0) {
    (fresh == 0 ? slot->duplicate : slot->late).fetch_add(n, std::memory_order_relaxed);
    return fresh == 0 ? Offer::Duplicate : Offer::TooOld;
  }
  const bool was_empty = count_ == 0;
  size_t at = (head_ + count_) % ring_.size();
  for (size_t i = 0; i < n; ++i) {
    QueuedRecord& q = ring_[at];
    q.m = get(i);
    q.sender = sender;
    q.sequence = sequence ? *sequence : 0;
    q.index = static_cast<uint32_t>(i);
    q.slot = slot->index;
    q.arrival_ns = arrival_ns;
    if (++at == ring_.size()) at = 0;
  }
  count_ += n;
  if (count_ > high_water_) high_water_ = count_;
  lock.unlock();
  if (was_empty) nonempty_.notify_one();
  return Offer::Queued;
}

void Ingest::offer_oversized() {
  datagrams_.fetch_add(1, std::memory_order_relaxed);
  rejected_[static_cast<size_t>(DecodeError::Oversized)].fetch_add(1, std::memory_order_relaxed);
  unattributed_malformed_.fetch_add(1, std::memory_order_relaxed);
}

Ingest::Offer Ingest::offer_records(uint32_t sender, uint32_t sequence, const RangeMeasurement* records,
                                    size_t count, int64_t arrival_ns) {
  if (count > ring_.size()) return Offer::QueueFull;
  return enqueue(sender, &sequence, count, arrival_ns, [records](size_t i) { return records[i]; });
}

Ingest::Offer Ingest::offer_unsequenced(uint32_t sender, const comocap_range_measurement* records, size_t count) {
  if (count > ring_.size()) {
    // Larger than the queue can ever hold: refused whole, counted like a full queue.
    std::lock_guard<std::mutex> lock(mutex_);
    Slot* slot = slot_for(sender);
    if (slot) slot->queue_overflows.fetch_add(count, std::memory_order_relaxed);
    return slot ? Offer::QueueFull : Offer::UnknownSender;
  }
  return enqueue(sender, nullptr, count, 0, [records](size_t i) {
    const comocap_range_measurement& r = records[i];
    return RangeMeasurement{r.time, r.from_id, r.to_id, r.range, r.sigma, r.flags};
  });
}

size_t Ingest::high_water() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return high_water_;
}

bool Ingest::last_clock(uint32_t* sender, ClockInfo* info) const {
  std::lock_guard<std::mutex> lock(clock_mutex_);
  if (!have_clock_) return false;
  if (sender) *sender = clock_sender_;
  if (info) *info = clock_;
  return true;
}

bool Ingest::wait(double timeout_s) {
  std::unique_lock<std::mutex> lock(mutex_);
  return nonempty_.wait_for(lock, std::chrono::duration<double>(timeout_s), [this] { return count_ > 0; });
}

size_t Ingest::free_space() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return ring_.size() - count_;
}

size_t Ingest::queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return count_;
}

size_t Ingest::drain(RecordSink* sink, size_t max_records) {
  batch_.clear();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    size_t n = count_;
    if (max_records && max_records < n) n = max_records;
    for (size_t i = 0; i < n; ++i) {
      batch_.push_back(ring_[head_]);
      if (++head_ == ring_.size()) head_ = 0;
    }
    count_ -= n;
  }
  size_t applied = 0;
  if (!config_.reorder) {  // queue order, nothing held: the sink judges each record's time
    for (const QueuedRecord& r : batch_) apply_one(r, sink, &applied);
    return applied;
  }
  for (const QueuedRecord& r : batch_) {
    Slot& slot = *slots_[r.slot];
    if (r.m.time < last_released_) {
      slot.late.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    if (heap_.size() == heap_.capacity()) {
      // Reorder buffer full: release the oldest now (later records older than it become late).
      std::pop_heap(heap_.begin(), heap_.end(), heap_greater);
      const QueuedRecord oldest = heap_.back();
      heap_.pop_back();
      reorder_overflows_.fetch_add(1, std::memory_order_relaxed);
      release(oldest, sink, &applied);
      if (r.m.time < last_released_) {
        slot.late.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
    }
    if (r.m.time > newest_seen_) newest_seen_ = r.m.time;
    if (heap_.empty() && r.m.time <= newest_seen_ - config_.reorder_window) {
      // Nothing earlier is waiting and the window has passed: no need to go through the heap
      // (the common case of an in-order stream; stepped mode still sorts each timestamp).
      release(r, sink, &applied);
      continue;
    }
    heap_.push_back(r);
    std::push_heap(heap_.begin(), heap_.end(), heap_greater);
  }
  const double threshold = newest_seen_ - config_.reorder_window;
  while (!heap_.empty() && heap_.front().m.time <= threshold) {
    std::pop_heap(heap_.begin(), heap_.end(), heap_greater);
    const QueuedRecord r = heap_.back();
    heap_.pop_back();
    release(r, sink, &applied);
  }
  held_.store(heap_.size() + open_.size(), std::memory_order_relaxed);
  return applied;
}

size_t Ingest::flush(RecordSink* sink) {
  size_t applied = drain(sink);
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), heap_greater);
    const QueuedRecord r = heap_.back();
    heap_.pop_back();
    release(r, sink, &applied);
  }
  close_open(sink, &applied);
  held_.store(0, std::memory_order_relaxed);
  return applied;
}

void Ingest::release(const QueuedRecord& r, RecordSink* sink, size_t* applied) {
  last_released_ = r.m.time;
  if (config_.mode == ApplyMode::Push) {
    apply_one(r, sink, applied);
    return;
  }
  if (!open_.empty() && r.m.time > open_.front().m.time) close_open(sink, applied);
  if (open_.size() == open_.capacity()) {
    // One timestamp with more records than the buffer holds: hand over what is there first.
    for (const QueuedRecord& q : open_) apply_one(q, sink, applied);
    open_.clear();
  }
  open_.push_back(r);
}

void Ingest::close_open(RecordSink* sink, size_t* applied) {
  if (open_.empty()) return;
  // Records of one timestamp may have been released over several drains: sort them so the
  // filter sees the canonical order, then hand them over together.
  std::sort(open_.begin(), open_.end(), canonical_less);
  for (const QueuedRecord& q : open_) apply_one(q, sink, applied);
  const double t = open_.front().m.time;
  open_.clear();
  sink->advance(t);
  if (observer_) observer_->advance(t);
}

void Ingest::apply_one(const QueuedRecord& r, RecordSink* sink, size_t* applied) {
  Slot& slot = *slots_[r.slot];
  const comocap_result c = sink->apply(r.m);
  if (c == COMOCAP_SUCCESS) {
    slot.applied.fetch_add(1, std::memory_order_relaxed);
    ++*applied;
    if (observer_) observer_->apply(r.m);
    if (latency_log_ && r.arrival_ns && latency_log_->size() < latency_log_->capacity()) {
      latency_log_->push_back(realtime_ns() - r.arrival_ns);
    }
  } else if (c == COMOCAP_ERROR_TIME_BACKWARDS) {
    slot.late.fetch_add(1, std::memory_order_relaxed);
  } else {
    slot.invalid.fetch_add(1, std::memory_order_relaxed);
  }
}

std::vector<SenderStats> Ingest::sender_stats() const {
  std::vector<SenderStats> out;
  std::vector<const Slot*> used;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& e : slot_index_) used.push_back(e.second);
  }
  for (const Slot* s : used) {
    SenderStats st;
    st.sender = s->sender;
    st.received = s->received.load(std::memory_order_relaxed);
    st.applied = s->applied.load(std::memory_order_relaxed);
    st.late = s->late.load(std::memory_order_relaxed);
    st.duplicate = s->duplicate.load(std::memory_order_relaxed);
    st.malformed = s->malformed.load(std::memory_order_relaxed);
    st.crc_failures = s->crc_failures.load(std::memory_order_relaxed);
    st.queue_overflows = s->queue_overflows.load(std::memory_order_relaxed);
    st.invalid = s->invalid.load(std::memory_order_relaxed);
    out.push_back(st);
  }
  return out;
}

IngestTotals Ingest::totals() const {
  IngestTotals t;
  for (const SenderStats& s : sender_stats()) {
    t.all.received += s.received;
    t.all.applied += s.applied;
    t.all.late += s.late;
    t.all.duplicate += s.duplicate;
    t.all.malformed += s.malformed;
    t.all.crc_failures += s.crc_failures;
    t.all.queue_overflows += s.queue_overflows;
    t.all.invalid += s.invalid;
  }
  t.all.sender = UINT32_MAX;
  t.datagrams = datagrams_.load(std::memory_order_relaxed);
  t.unknown_sender = unknown_sender_.load(std::memory_order_relaxed);
  t.unattributed_malformed = unattributed_malformed_.load(std::memory_order_relaxed);
  t.all.malformed += t.unattributed_malformed;
  t.reorder_overflows = reorder_overflows_.load(std::memory_order_relaxed);
  t.other_packets = other_packets_.load(std::memory_order_relaxed);
  for (size_t i = 0; i < kDecodeErrorCount; ++i) t.rejected[i] = rejected_[i].load(std::memory_order_relaxed);
  return t;
}

}  // namespace comocap::io
