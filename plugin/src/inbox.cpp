// The plugin's inbox: range measurements from any thread queued in front of one tracker. It is the
// SDK's push source (io::Ingest, the queue behind comocap_io.h's "push:" sources and the UDP
// source), configured for the inbox's contract: one sender, no sequence numbers to deduplicate,
// no reordering (the tracker's own time tolerance judges each range), a batch queued whole or
// refused whole when the queue is full. Everything is allocated at creation; neither side
// allocates while running. The inbox handle is one of the SDK's registry (core/handles.hpp), so a
// NULL, destroyed, forged or other-type inbox handle is refused without being dereferenced; the
// tracker is resolved from its handle at each drain, so a destroyed tracker is refused too.
#include "inbox.hpp"

#include <atomic>
#include <cstdio>
#include <memory>
#include <new>
#include <string>

#include "api/api_internal.hpp"
#include "core/handles.hpp"
#include "io/ingest.hpp"
#include "io/wire.hpp"

namespace comocap::plugin {
namespace {

constexpr uint32_t kMaxCapacity = 16777216u;
constexpr uint32_t kSender = 0;  // the inbox's producers share one sender: arrival order is kept
constexpr handles::Kind kKind = handles::Kind::kPluginInbox;

std::string describe(const RangeMeasurement& m) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "range %u->%u at t=%.6f", m.from, m.to, m.time);
  return buf;
}

// Where a drain's records go: the tracker, each range on its own (so that one bad or late
// range costs only itself), keeping the first refusal's code and message. A destroyed tracker
// (tracker null) refuses every range with HANDLE_INVALID and the handle's message.
class InboxSink final : public io::RecordSink {
 public:
  InboxSink(filter::Tracker* tracker, const char* no_tracker, std::string* first_message)
      : tracker_(tracker), no_tracker_(no_tracker), first_message_(first_message) {}
  comocap_result apply(const RangeMeasurement& m) override {
    const Status s = tracker_ ? tracker_->push_range(m) : Status(COMOCAP_ERROR_HANDLE_INVALID, no_tracker_);
    if (s) {
      ++delivered;
      return COMOCAP_SUCCESS;
    }
    if (refused++ == 0) {
      first_refusal = s.code();
      *first_message_ = "inbox drain: " + describe(m) + ": " + s.message();
    }
    return s.code();
  }
  comocap_result advance(double) override { return COMOCAP_SUCCESS; }  // push mode: never called
  uint32_t delivered = 0, refused = 0;
  comocap_result first_refusal = COMOCAP_SUCCESS;

 private:
  filter::Tracker* tracker_;
  const char* no_tracker_;
  std::string* first_message_;
};

struct InboxObject {
  comocap_tracker tracker = nullptr;  // a handle, resolved at each drain
  uint32_t capacity = 0;
  std::unique_ptr<io::Ingest> queue;
  // Producer-side counts (any thread).
  std::atomic<uint64_t> pushed{0}, dropped{0}, dropped_batches{0};
  // Owner-side counts (written by drain, read by get_stats from any thread).
  std::atomic<uint64_t> delivered{0}, refused{0};
  std::atomic<int32_t> last_refusal{COMOCAP_SUCCESS};
  std::string last_error;  // owner thread only
};

uintptr_t bits(comocap_plugin_inbox inbox) { return reinterpret_cast<uintptr_t>(inbox); }

// The inbox of a live handle, or nullptr. O(1), lock-free: push may call it from any thread.
InboxObject* resolve(comocap_plugin_inbox inbox) {
  return static_cast<InboxObject*>(handles::registry().lookup(bits(inbox), kKind));
}

}  // namespace

comocap_result inbox_create(comocap_tracker tracker, const comocap_plugin_inbox_config* config,
                            comocap_plugin_inbox* out_inbox) {
  if (out_inbox == nullptr) return COMOCAP_ERROR_INVALID_ARGUMENT;
  *out_inbox = nullptr;
  if (api::tracker_of(tracker) == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  const comocap_plugin_inbox_config defaults = COMOCAP_PLUGIN_INBOX_CONFIG_INIT;
  const comocap_plugin_inbox_config& c = config ? *config : defaults;
  if (c.type != COMOCAP_TYPE_PLUGIN_INBOX_CONFIG) return COMOCAP_ERROR_STRUCTURE_TYPE;
  if (c.capacity == 0 || c.capacity > kMaxCapacity) return COMOCAP_ERROR_CONFIG_INVALID;
  try {
    auto inbox = std::make_unique<InboxObject>();
    inbox->tracker = tracker;
    inbox->capacity = c.capacity;
    io::IngestConfig ic;
    ic.mode = io::ApplyMode::Push;
    ic.reorder = false;
    ic.datagrams = false;
    ic.queue_capacity = c.capacity;
    ic.reorder_capacity = 1;  // nothing is held for ordering
    ic.senders = {kSender};
    const Status s = io::Ingest::create(ic, &inbox->queue);
    if (!s) return s.code() == COMOCAP_ERROR_OUT_OF_MEMORY ? s.code() : COMOCAP_ERROR_CONFIG_INVALID;
    inbox->last_error.reserve(256);
    const uintptr_t handle = handles::registry().add(inbox.get(), kKind);
    if (handle == 0) return COMOCAP_ERROR_OUT_OF_MEMORY;  // the handle table is full
    inbox.release();
    *out_inbox = reinterpret_cast<comocap_plugin_inbox>(handle);
    return COMOCAP_SUCCESS;
  } catch (const std::bad_alloc&) {
    return COMOCAP_ERROR_OUT_OF_MEMORY;
  } catch (...) {
    return COMOCAP_ERROR_RUNTIME_FAILURE;
  }
}

void inbox_destroy(comocap_plugin_inbox handle) {
  delete static_cast<InboxObject*>(handles::registry().remove(bits(handle), kKind));
}

comocap_result inbox_push_ranges(comocap_plugin_inbox handle, const comocap_range_measurement* ranges,
                                 uint32_t count) {
  InboxObject* inbox = resolve(handle);
  if (inbox == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (count == 0) return COMOCAP_SUCCESS;
  if (ranges == nullptr) return COMOCAP_ERROR_INVALID_ARGUMENT;
  for (uint32_t i = 0; i < count; ++i) {
    if (ranges[i].type != COMOCAP_TYPE_RANGE_MEASUREMENT) return COMOCAP_ERROR_STRUCTURE_TYPE;
  }
  try {
    // The queue copies each record in (the next chains are not followed).
    if (inbox->queue->offer_unsequenced(kSender, ranges, count) != io::Ingest::Offer::Queued) {
      inbox->dropped.fetch_add(count, std::memory_order_relaxed);
      inbox->dropped_batches.fetch_add(1, std::memory_order_relaxed);
      return COMOCAP_ERROR_QUEUE_FULL;
    }
    inbox->pushed.fetch_add(count, std::memory_order_relaxed);
    return COMOCAP_SUCCESS;
  } catch (...) {  // std::mutex::lock may throw std::system_error
    return COMOCAP_ERROR_RUNTIME_FAILURE;
  }
}

comocap_result inbox_drain(comocap_plugin_inbox handle, uint32_t* out_delivered, uint32_t* out_refused) {
  if (out_delivered) *out_delivered = 0;
  if (out_refused) *out_refused = 0;
  InboxObject* inbox = resolve(handle);
  if (inbox == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  // A tracker destroyed before its inbox: the queued ranges are refused (and counted), not lost
  // silently, and the drain itself succeeds.
  filter::Tracker* tracker = api::tracker_of(inbox->tracker);
  try {
    InboxSink sink(tracker, api::invalid_message<api::TrackerObject>(inbox->tracker), &inbox->last_error);
    inbox->queue->drain(&sink);
    if (sink.refused == 0) inbox->last_error.clear();
    inbox->delivered.fetch_add(sink.delivered, std::memory_order_relaxed);
    inbox->refused.fetch_add(sink.refused, std::memory_order_relaxed);
    if (sink.refused > 0) inbox->last_refusal.store(sink.first_refusal, std::memory_order_relaxed);
    if (out_delivered) *out_delivered = sink.delivered;
    if (out_refused) *out_refused = sink.refused;
    return COMOCAP_SUCCESS;
  } catch (const std::bad_alloc&) {
    return COMOCAP_ERROR_OUT_OF_MEMORY;
  } catch (...) {
    return COMOCAP_ERROR_RUNTIME_FAILURE;
  }
}

comocap_result inbox_get_stats(comocap_plugin_inbox handle, comocap_plugin_inbox_stats* out_stats) {
  InboxObject* inbox = resolve(handle);
  if (inbox == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  if (out_stats == nullptr) return COMOCAP_ERROR_INVALID_ARGUMENT;
  if (out_stats->type != COMOCAP_TYPE_PLUGIN_INBOX_STATS) return COMOCAP_ERROR_STRUCTURE_TYPE;
  try {
    out_stats->pushed = inbox->pushed.load(std::memory_order_relaxed);
    out_stats->dropped = inbox->dropped.load(std::memory_order_relaxed);
    out_stats->dropped_batches = inbox->dropped_batches.load(std::memory_order_relaxed);
    out_stats->delivered = inbox->delivered.load(std::memory_order_relaxed);
    out_stats->refused = inbox->refused.load(std::memory_order_relaxed);
    out_stats->last_refusal = static_cast<comocap_result>(inbox->last_refusal.load(std::memory_order_relaxed));
    out_stats->queued = static_cast<uint32_t>(inbox->queue->queued());
    out_stats->capacity = inbox->capacity;
    out_stats->high_water = static_cast<uint32_t>(inbox->queue->high_water());
    return COMOCAP_SUCCESS;
  } catch (...) {
    return COMOCAP_ERROR_RUNTIME_FAILURE;
  }
}

const char* inbox_last_error(comocap_plugin_inbox handle) {
  handles::Check why = handles::Check::kLive;
  const auto* inbox = static_cast<const InboxObject*>(handles::registry().lookup(bits(handle), kKind, &why));
  return inbox ? inbox->last_error.c_str() : handles::message(kKind, why);
}

}  // namespace comocap::plugin
