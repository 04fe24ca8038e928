// Shared machinery of the C entry points: handle objects and their registry, the exception
// firewall and the last-error message. Every extern "C" function in api/ goes through guard().
#pragma once

#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <string>

#include "comocap/comocap.h"
#include "comocap/comocap_avatar.h"
#include "core/handles.hpp"
#include "core/rig.hpp"
#include "core/status.hpp"
#include "filter/tracker.hpp"

// Not a published API (comocap.h: only what the headers declare is): the writer of the calling
// thread's message slot that comocap_thread_last_error() reads. libcomocap owns the slot;
// libcomocap_render, a separate library, writes it through this exported function so that a user
// reads one slot for both.
extern "C" COMOCAP_API void comocap_internal_set_thread_error(const char* message);
// Not a published API either: the asset a loaded avatar handle holds (a const avatar::Model*, the
// meshes, skins, materials and textures comocap_avatar_load imported), for libcomocap_render to
// upload without parsing the file again. *out_model stays valid while the avatar lives.
// HANDLE_INVALID for a handle that is not a live avatar, CALL_ORDER before it is loaded.
extern "C" COMOCAP_API comocap_result comocap_internal_avatar_model(comocap_avatar avatar, const void** out_model);

namespace comocap::api {

// Every object behind a handle derives from HandleBase and names its kind and public handle type:
//   struct TrackerObject : HandleBase { static constexpr handles::Kind kKind = ...; using Handle = comocap_tracker; };
// The public struct comocap_*_T types stay incomplete: a handle is a registry value
// (core/handles.hpp), never the object's address, so `handle->member` does not compile and every
// entry point goes through resolve<>() (which never dereferences the handle).
struct HandleBase {
  std::string last_error;
  comocap_result fail(const Status& s) {
    last_error = s.message();
    return s.code();
  }
  comocap_result fail(comocap_result code, std::string message) {
    last_error = std::move(message);
    return code;
  }
  comocap_result ok() {
    last_error.clear();
    return COMOCAP_SUCCESS;
  }
};

template <typename Handle>
uintptr_t handle_bits(Handle h) {
  return reinterpret_cast<uintptr_t>(h);
}

// The object of a live handle of Obj's kind, or nullptr (NULL, destroyed, forged, another kind;
// *why says which). O(1), lock-free, no allocation.
template <typename Obj>
Obj* resolve(typename Obj::Handle h, handles::Check* why = nullptr) noexcept {
  return static_cast<Obj*>(handles::registry().lookup(handle_bits(h), Obj::kKind, why));
}

// The static message for a handle of Obj's kind that does not resolve ("invalid comocap_tracker
// handle (destroyed)").
template <typename Obj>
const char* invalid_message(typename Obj::Handle h) noexcept {
  handles::Check why = handles::Check::kLive;
  (void)handles::registry().lookup(handle_bits(h), Obj::kKind, &why);
  return handles::message(Obj::kKind, why);
}

// Registers a new object and returns its handle; on a full table deletes it and returns NULL
// (the create call then gives COMOCAP_ERROR_OUT_OF_MEMORY).
template <typename Obj>
typename Obj::Handle publish(std::unique_ptr<Obj> object) noexcept {
  const uintptr_t h = handles::registry().add(object.get(), Obj::kKind);
  if (h == 0) return nullptr;
  object.release();
  return reinterpret_cast<typename Obj::Handle>(h);
}

// Unregisters a live handle and returns its object for the caller to delete (nullptr, and nothing
// changes, for a NULL, destroyed, forged or other-kind handle: destroying one is harmless).
template <typename Obj>
std::unique_ptr<Obj> retire(typename Obj::Handle h) noexcept {
  return std::unique_ptr<Obj>(static_cast<Obj*>(handles::registry().remove(handle_bits(h), Obj::kKind)));
}

inline constexpr const char* kHandleTableFull = "the handle table is full (limits::kMaxLiveHandles live handles)";

// Runs body, turning any exception into a result code (bad_alloc into OUT_OF_MEMORY).
template <typename F>
comocap_result guard(HandleBase* owner, F&& body) noexcept {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    if (owner) owner->last_error = "out of memory";
    return COMOCAP_ERROR_OUT_OF_MEMORY;
  } catch (const std::exception& e) {
    if (owner) {
      try {
        owner->last_error = std::string("internal error: ") + e.what();
      } catch (...) {
      }
    }
    return COMOCAP_ERROR_RUNTIME_FAILURE;
  } catch (...) {
    if (owner) owner->last_error = "internal error";
    return COMOCAP_ERROR_RUNTIME_FAILURE;
  }
}

// A create, or a call that takes no handle: body(slot) reports through `slot` as calls on a
// handle do through their object; the outcome's message ("" on success) then goes to the calling
// thread's slot (comocap_thread_last_error), the one way such calls report their details.
template <typename F>
comocap_result thread_call(F&& body) noexcept {
  HandleBase slot;
  const comocap_result r = guard(&slot, [&] { return body(slot); });
  if (COMOCAP_FAILED(r)) {
    comocap_internal_set_thread_error(slot.last_error.empty() ? comocap_result_to_string(r)
                                                              : slot.last_error.c_str());
  } else {
    comocap_internal_set_thread_error("");
  }
  return r;
}

// Copies 3x3 / 3-vectors between Eigen and the API's row-major arrays.
inline void to_array(const Vec3& v, double out[3]) {
  out[0] = v.x();
  out[1] = v.y();
  out[2] = v.z();
}
inline void to_array(const Mat3& m, double out[9]) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = m(r, c);
}
inline Vec3 vec_from(const double in[3]) { return Vec3(in[0], in[1], in[2]); }
inline Mat3 mat_from(const double in[9]) {
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = in[3 * r + c];
  return m;
}

struct RigObject : HandleBase {
  static constexpr handles::Kind kKind = handles::Kind::kRig;
  using Handle = comocap_rig;
  comocap::Rig rig;
};

struct TrackerObject : HandleBase {
  static constexpr handles::Kind kKind = handles::Kind::kTracker;
  using Handle = comocap_tracker;
  std::unique_ptr<comocap::filter::Tracker> tracker;
};

// For other api/ files: the filter inside a tracker handle (nullptr when the handle is not live).
inline comocap::filter::Tracker* tracker_of(comocap_tracker t) noexcept {
  TrackerObject* o = resolve<TrackerObject>(t);
  return o ? o->tracker.get() : nullptr;
}

}  // namespace comocap::api
