// The registry of live C API handles: slot + generation handles, validated without dereferencing.
//
// A handle the C API hands out (comocap_rig, comocap_tracker, ...) is not the address of its
// object. It is a number, cast to the public opaque pointer type, that encodes a slot of this
// registry, the generation the slot had when the handle was made, and the handle's kind; on 64-bit
// targets the top byte is a fixed marker, so no handle value is a user-space address and no
// address is a handle value. The slot holds the object's address, its kind and its current
// generation. lookup() decodes the number and compares it with the slot: it never reads through
// the caller's value, so a NULL, destroyed, forged or wrong-kind handle is refused without touching
// freed or foreign memory (also under AddressSanitizer), and a destroyed handle stays refused after
// its slot is reused (the generation moved on). The same scheme as Filament's entities and the
// OpenXR loader's validation layer; OpenXR and Vulkan handles are opaque 64-bit values for the
// same reason.
//
// Limits and costs (docs/c-api.md, "Handles"; docs/limits.md):
//  - at most limits::kMaxLiveHandles handles live at once per copy of the library (libcomocap,
//    libcomocap_render and the engine plugin each carry one); add() returns 0 past it and the
//    create call gives COMOCAP_ERROR_OUT_OF_MEMORY;
//  - a freed slot is reused, oldest first, only once kReuseDelay slots are free (or at once when
//    every slot has been used), and its generation has 32 bits (12 on 32-bit targets): a stale
//    handle could only be mistaken for a live one after 2^32 reuses of its slot (with the delay,
//    more than 4 x 10^12 creates);
//  - lookup(): O(1), lock-free (three atomic loads), no allocation, safe from any thread and
//    concurrently with add() and remove() of other handles;
//  - add() / remove(): O(1) under one mutex, no allocation (the table is static storage, zero
//    until used), safe from any thread.
// A lookup that races with remove() of the same handle is still the caller's error (comocap.h:
// calls on one handle must not overlap): the registry then returns the object or nothing, never
// another handle's object, but the object may be freed while the caller uses it.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>

#include "core/limits.hpp"

namespace comocap::handles {

// The kinds of handle (bits of the handle value): a handle of one kind is refused where another is
// expected. Append only.
enum class Kind : uint8_t {
  kRig = 1,
  kTracker = 2,
  kScheduler = 3,
  kSource = 4,
  kRecorder = 5,
  kAvatar = 6,
  kRetarget = 7,
  kSimScenario = 8,
  kRenderer = 9,
  kPluginInbox = 10,
};
inline constexpr unsigned kKindCount = 11;  // kinds are 1..kKindCount-1

// Why a lookup failed (or kLive).
enum class Check : uint8_t {
  kLive = 0,
  kNull,       // NULL
  kDestroyed,  // a handle this registry made, whose object was destroyed
  kWrongKind,  // a live or destroyed handle of another kind
  kForged,     // not a value this registry makes (a pointer, random bits, another library's)
};

// The public type name of a kind ("comocap_tracker").
const char* kind_name(Kind kind);
// A static message for a refused handle: "invalid comocap_tracker handle: destroyed" etc.
const char* message(Kind expected, Check why);

// Handles are freed slots reused oldest first, and only once this many are free.
inline constexpr uint32_t kReuseDelay = 1024;

class Registry {
 public:
  constexpr Registry() = default;
  Registry(const Registry&) = delete;
  Registry& operator=(const Registry&) = delete;

  // Every member starts at zero, so the table lies in zero-filled static storage (.bss): pages
  // the operating system maps on first use.
  // Registers a live object; returns its handle value, 0 when kMaxLiveHandles are live.
  uintptr_t add(void* object, Kind kind) noexcept;
  // Unregisters a live handle of this kind and returns its object (to be deleted by the caller),
  // or nullptr with *why saying why the handle is not live (then nothing changes).
  void* remove(uintptr_t handle, Kind kind, Check* why = nullptr) noexcept;
  // The object of a live handle of this kind, or nullptr (and *why). Never dereferences handle.
  void* lookup(uintptr_t handle, Kind kind, Check* why = nullptr) const noexcept;
  // Live handles now (for tests and diagnostics).
  uint32_t live_count() const noexcept;

  // The encoding of a handle value, public for the tests of the registry.
  static uintptr_t encode(uint32_t slot, uint32_t generation, Kind kind) noexcept;

 private:
  static constexpr uint32_t kCapacity = limits::kMaxLiveHandles;
  struct Slot {
    // generation << 8 | kind << 1 | live: written under mutex_, read lock-free.
    std::atomic<uint64_t> state{0};
    std::atomic<void*> object{nullptr};
    uint32_t next_free = 0;  // FIFO of freed slots: the next one's index + 1, 0 = none (under mutex_)
  };

  mutable std::mutex mutex_;
  uint32_t used_ = 0;           // slots [0, used_) have been handed out at least once
  uint32_t free_head_ = 0;  // oldest freed slot + 1, 0 = none
  uint32_t free_tail_ = 0;  // newest freed slot + 1
  uint32_t free_count_ = 0;
  uint32_t live_ = 0;
  Slot slots_[kCapacity];
};

// The registry of this copy of the library (static storage, constant-initialised: usable from
// static constructors and destructors of other objects).
Registry& registry() noexcept;

}  // namespace comocap::handles
