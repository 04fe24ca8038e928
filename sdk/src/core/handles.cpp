// The registry of live C API handles (handles.hpp).
#include "core/handles.hpp"

namespace comocap::handles {
namespace {

// The handle value. 64-bit: marker:8 | kind:8 | generation:32 | slot:16. The marker byte makes
// every handle a non-canonical address on x86-64 and AArch64 (never a real pointer), and any real
// pointer (top byte 0) an invalid handle. 32-bit: kind:4 | generation:12 | slot:16, no marker.
constexpr bool kWide = sizeof(uintptr_t) >= 8;
constexpr unsigned kSlotBits = 16;
constexpr unsigned kGenShift = kSlotBits;
constexpr unsigned kGenBits = kWide ? 32 : 12;
constexpr unsigned kKindShift = kGenShift + kGenBits;
constexpr unsigned kKindBits = kWide ? 8 : 4;
constexpr unsigned kMarkerShift = kKindShift + kKindBits;
constexpr uint64_t kMarker = 0xC5;
constexpr uint64_t kSlotMask = (uint64_t(1) << kSlotBits) - 1;
constexpr uint64_t kGenMask = (uint64_t(1) << kGenBits) - 1;
constexpr uint64_t kKindMask = (uint64_t(1) << kKindBits) - 1;
static_assert(limits::kMaxLiveHandles <= (uint64_t(1) << kSlotBits), "a slot index must fit its bits");
static_assert(kKindCount <= (uint64_t(1) << kKindBits), "a kind must fit its bits");
static_assert(!kWide || kMarkerShift + 8 == 64, "the 64-bit layout fills the value");
static_assert(kWide || kMarkerShift == 32, "the 32-bit layout fills the value");

// A slot's state word: generation << 8 | kind << 1 | live.
constexpr uint64_t state_of(uint64_t generation, Kind kind, bool live) {
  return generation << 8 | uint64_t(kind) << 1 | (live ? 1u : 0u);
}

Registry g_registry;  // constant-initialised (constexpr constructor), zero-filled

#define COMOCAP_HANDLE_MESSAGES(name)                                                     \
  {"invalid " name " handle", "invalid " name " handle (NULL)",                           \
   "invalid " name " handle (destroyed)",                                                 \
   "invalid " name " handle (a handle of another type)",                                  \
   "invalid " name " handle (not a handle: a forged, corrupted or foreign value)"}
constexpr const char* kMessages[kKindCount][5] = {
    COMOCAP_HANDLE_MESSAGES("comocap"),  // no kind 0
    COMOCAP_HANDLE_MESSAGES("comocap_rig"),
    COMOCAP_HANDLE_MESSAGES("comocap_tracker"),
    COMOCAP_HANDLE_MESSAGES("comocap_scheduler"),
    COMOCAP_HANDLE_MESSAGES("comocap_source"),
    COMOCAP_HANDLE_MESSAGES("comocap_recorder"),
    COMOCAP_HANDLE_MESSAGES("comocap_avatar"),
    COMOCAP_HANDLE_MESSAGES("comocap_retarget"),
    COMOCAP_HANDLE_MESSAGES("comocap_sim_scenario"),
    COMOCAP_HANDLE_MESSAGES("comocap_renderer"),
    COMOCAP_HANDLE_MESSAGES("comocap_plugin_inbox"),
};
#undef COMOCAP_HANDLE_MESSAGES
constexpr const char* kNames[kKindCount] = {"comocap handle", "comocap_rig", "comocap_tracker",
                                            "comocap_scheduler", "comocap_source", "comocap_recorder",
                                            "comocap_avatar", "comocap_retarget", "comocap_sim_scenario",
                                            "comocap_renderer", "comocap_plugin_inbox"};

unsigned kind_index(Kind kind) {
  const unsigned k = static_cast<unsigned>(kind);
  return k < kKindCount ? k : 0;
}

}  // namespace

const char* kind_name(Kind kind) { return kNames[kind_index(kind)]; }

const char* message(Kind expected, Check why) {
  const unsigned w = static_cast<unsigned>(why);
  return kMessages[kind_index(expected)][w < 5 ? w : 0];
}

Registry& registry() noexcept { return g_registry; }

uintptr_t Registry::encode(uint32_t slot, uint32_t generation, Kind kind) noexcept {
  uint64_t v = (uint64_t(kind) & kKindMask) << kKindShift | (uint64_t(generation) & kGenMask) << kGenShift |
               (uint64_t(slot) & kSlotMask);
  if (kWide) v |= kMarker << (kMarkerShift % 64);
  return static_cast<uintptr_t>(v);
}

void* Registry::lookup(uintptr_t handle, Kind kind, Check* why) const noexcept {
  Check dummy;
  Check& w = why ? *why : dummy;
  if (handle == 0) return w = Check::kNull, nullptr;
  const uint64_t v = handle;
  if (kWide && (v >> (kMarkerShift % 64)) != kMarker) return w = Check::kForged, nullptr;
  const uint64_t k = (v >> kKindShift) & kKindMask;
  if (k == 0 || k >= kKindCount) return w = Check::kForged, nullptr;
  if (k != uint64_t(kind)) return w = Check::kWrongKind, nullptr;
  const uint64_t slot = v & kSlotMask;
  if (slot >= kCapacity) return w = Check::kForged, nullptr;
  const uint64_t generation = (v >> kGenShift) & kGenMask;
  const Slot& s = slots_[slot];
  const uint64_t state = s.state.load(std::memory_order_acquire);
  if (state != state_of(generation, kind, true)) {
    // A slot never handed out: the value was not made here. Otherwise its generation moved on.
    return w = state != 0 ? Check::kDestroyed : Check::kForged, nullptr;
  }
  void* object = s.object.load(std::memory_order_acquire);
  // Removed (and perhaps reused) between the two loads: refused, never another handle's object.
  if (object == nullptr || s.state.load(std::memory_order_acquire) != state) return w = Check::kDestroyed, nullptr;
  w = Check::kLive;
  return object;
}

uintptr_t Registry::add(void* object, Kind kind) noexcept {
  if (object == nullptr || kind_index(kind) == 0) return 0;
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    uint32_t i;
    if (free_count_ > 0 && (free_count_ >= kReuseDelay || used_ == kCapacity)) {
      i = free_head_ - 1;
      free_head_ = slots_[i].next_free;
      if (free_head_ == 0) free_tail_ = 0;
      slots_[i].next_free = 0;
      --free_count_;
    } else if (used_ < kCapacity) {
      i = used_++;
    } else {
      return 0;
    }
    Slot& s = slots_[i];
    const uint64_t generation = s.state.load(std::memory_order_relaxed) >> 8;
    s.object.store(object, std::memory_order_relaxed);
    s.state.store(state_of(generation, kind, true), std::memory_order_release);
    ++live_;
    return encode(i, static_cast<uint32_t>(generation), kind);
  } catch (...) {  // std::mutex::lock may throw std::system_error
    return 0;
  }
}

void* Registry::remove(uintptr_t handle, Kind kind, Check* why) noexcept {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    void* object = lookup(handle, kind, why);
    if (object == nullptr) return nullptr;
    const uint32_t i = static_cast<uint32_t>(handle & kSlotMask);
    Slot& s = slots_[i];
    const uint64_t generation = ((s.state.load(std::memory_order_relaxed) >> 8) + 1) & kGenMask;
    s.state.store(state_of(generation, kind, false), std::memory_order_release);
    s.object.store(nullptr, std::memory_order_release);
    if (free_tail_ == 0) {
      free_head_ = i + 1;
    } else {
      slots_[free_tail_ - 1].next_free = i + 1;
    }
    free_tail_ = i + 1;
    ++free_count_;
    --live_;
    return object;
  } catch (...) {
    if (why) *why = Check::kForged;
    return nullptr;
  }
}

uint32_t Registry::live_count() const noexcept {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    return live_;
  } catch (...) {
    return 0;
  }
}

}  // namespace comocap::handles
