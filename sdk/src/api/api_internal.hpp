// Shared machinery of the C entry points: handle objects, the exception firewall and the
// last-error message. Every extern "C" function in api/ goes through guard().
#pragma once

#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <string>

#include "comocap/comocap.h"
#include "core/rig.hpp"
#include "core/status.hpp"
#include "filter/tracker.hpp"

namespace comocap::api {

// A live handle carries this tag; destroy clears it, so a stale handle is refused (best effort:
// using freed memory stays undefined behaviour, this only catches the common mistakes).
inline constexpr uint64_t kLiveTag = 0xC0C0CA9A11FEull;

struct HandleBase {
  uint64_t tag = kLiveTag;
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

template <typename H>
bool live(const H* h) {
  return h != nullptr && h->tag == kLiveTag;
}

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

}  // namespace comocap::api

struct comocap_rig_T : comocap::api::HandleBase {
  comocap::Rig rig;
};

struct comocap_tracker_T : comocap::api::HandleBase {
  std::unique_ptr<comocap::filter::Tracker> tracker;
};

// For other api/ files: the tracker inside a handle (nullptr when not live).
inline comocap::filter::Tracker* tracker_of(comocap_tracker t) {
  return comocap::api::live(t) ? t->tracker.get() : nullptr;
}
