// A bounded inbox of range measurements in front of one tracker. Producers (any thread) append to
// the "filling" buffer under a mutex; the tracker's owner swaps it with the "draining" buffer under
// the same mutex and then feeds the tracker outside the lock. Both buffers are allocated at
// creation, so neither side allocates while running. The tracker is reached through the public C
// API of comocap.h only; the inbox handle is one of the SDK's registry (core/handles.hpp), so a
// NULL, destroyed, forged or other-type inbox handle is refused without being dereferenced.
#include "inbox.hpp"

#include <cstdio>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "core/handles.hpp"

namespace comocap::plugin {
namespace {

constexpr uint32_t kMaxCapacity = 16777216u;
constexpr handles::Kind kKind = handles::Kind::kPluginInbox;

struct InboxObject {
  comocap_tracker tracker = nullptr;  // a handle: the tracker calls refuse it once destroyed
  uint32_t capacity = 0;

  std::mutex mutex;  // guards everything down to `stats`
  std::vector<comocap_range_measurement> filling;
  uint32_t filling_count = 0;
  comocap_plugin_inbox_stats stats = COMOCAP_PLUGIN_INBOX_STATS_INIT;

  // Owner thread only.
  std::vector<comocap_range_measurement> draining;
  std::string last_error;
};

uintptr_t bits(comocap_plugin_inbox inbox) { return reinterpret_cast<uintptr_t>(inbox); }

// The inbox of a live handle, or nullptr. O(1), lock-free: push may call it from any thread.
InboxObject* resolve(comocap_plugin_inbox inbox) {
  return static_cast<InboxObject*>(handles::registry().lookup(bits(inbox), kKind));
}

std::string describe(const comocap_range_measurement& m) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "range %u->%u at t=%.6f", m.from_id, m.to_id, m.time);
  return buf;
}

}  // namespace

comocap_result inbox_create(comocap_tracker tracker, const comocap_plugin_inbox_config* config,
                            comocap_plugin_inbox* out_inbox) {
  if (out_inbox == nullptr) return COMOCAP_ERROR_INVALID_ARGUMENT;
  *out_inbox = nullptr;
  // A query without effect on the estimates tells a live tracker from a NULL or destroyed one.
  comocap_step_diagnostics probe = COMOCAP_STEP_DIAGNOSTICS_INIT;
  if (comocap_tracker_get_diagnostics(tracker, &probe) == COMOCAP_ERROR_HANDLE_INVALID) {
    return COMOCAP_ERROR_HANDLE_INVALID;
  }
  const comocap_plugin_inbox_config defaults = COMOCAP_PLUGIN_INBOX_CONFIG_INIT;
  const comocap_plugin_inbox_config& c = config ? *config : defaults;
  if (c.type != COMOCAP_TYPE_PLUGIN_INBOX_CONFIG) return COMOCAP_ERROR_STRUCTURE_TYPE;
  if (c.capacity == 0 || c.capacity > kMaxCapacity) return COMOCAP_ERROR_CONFIG_INVALID;
  try {
    auto inbox = std::make_unique<InboxObject>();
    inbox->tracker = tracker;
    inbox->capacity = c.capacity;
    inbox->filling.resize(c.capacity);
    inbox->draining.resize(c.capacity);
    inbox->last_error.reserve(256);
    inbox->stats.capacity = c.capacity;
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
    std::lock_guard<std::mutex> lock(inbox->mutex);
    if (count > inbox->capacity - inbox->filling_count) {
      inbox->stats.dropped += count;
      inbox->stats.dropped_batches += 1;
      return COMOCAP_ERROR_QUEUE_FULL;
    }
    comocap_range_measurement* dst = inbox->filling.data() + inbox->filling_count;
    for (uint32_t i = 0; i < count; ++i) {
      dst[i] = ranges[i];
      dst[i].next = nullptr;  // the chain's owner may be gone by the time the owner drains
    }
    inbox->filling_count += count;
    inbox->stats.pushed += count;
    if (inbox->filling_count > inbox->stats.high_water) inbox->stats.high_water = inbox->filling_count;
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
  try {
    uint32_t count = 0;
    {
      std::lock_guard<std::mutex> lock(inbox->mutex);
      std::swap(inbox->filling, inbox->draining);  // swaps the buffers' pointers: O(1), no allocation
      count = inbox->filling_count;
      inbox->filling_count = 0;
    }
    uint32_t delivered = 0, refused = 0;
    comocap_result first_refusal = COMOCAP_SUCCESS;
    if (count > 0) {
      const comocap_range_measurement* batch = inbox->draining.data();
      if (COMOCAP_SUCCEEDED(comocap_tracker_push_ranges(inbox->tracker, batch, count))) {
        delivered = count;
      } else {
        // The tracker queues all of a batch or none: offer them one by one so that only the
        // refused ones are lost.
        for (uint32_t i = 0; i < count; ++i) {
          const comocap_result r = comocap_tracker_push_ranges(inbox->tracker, &batch[i], 1);
          if (COMOCAP_SUCCEEDED(r)) {
            ++delivered;
            continue;
          }
          if (refused == 0) {
            first_refusal = r;
            inbox->last_error = "inbox drain: " + describe(batch[i]) + ": " +
                                comocap_tracker_last_error(inbox->tracker);
          }
          ++refused;
        }
      }
    }
    if (refused == 0) inbox->last_error.clear();
    {
      std::lock_guard<std::mutex> lock(inbox->mutex);
      inbox->stats.delivered += delivered;
      inbox->stats.refused += refused;
      if (refused > 0) inbox->stats.last_refusal = first_refusal;
    }
    if (out_delivered) *out_delivered = delivered;
    if (out_refused) *out_refused = refused;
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
    void* next = out_stats->next;
    std::lock_guard<std::mutex> lock(inbox->mutex);
    *out_stats = inbox->stats;
    out_stats->next = next;
    out_stats->queued = inbox->filling_count;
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
