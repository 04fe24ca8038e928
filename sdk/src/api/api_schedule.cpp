// The C entry points of comocap_schedule.h: the transmitter scheduler.
#include <string>

#include "api/api_internal.hpp"
#include "comocap/comocap_schedule.h"
#include "filter/schedule.hpp"

using comocap::api::guard;
using comocap::api::live;
namespace filter = comocap::filter;

struct comocap_scheduler_T : comocap::api::HandleBase {
  comocap_tracker tracker = nullptr;  // checked at each call: a destroyed tracker is refused
  std::unique_ptr<filter::Scheduler> scheduler;
};

COMOCAP_API comocap_result comocap_scheduler_create(comocap_tracker tracker, comocap_scheduler* out_scheduler) {
  if (out_scheduler == nullptr) return COMOCAP_ERROR_INVALID_ARGUMENT;
  *out_scheduler = nullptr;
  if (!live(tracker)) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(tracker, [&] {
    std::unique_ptr<comocap_scheduler_T> handle(new comocap_scheduler_T());
    handle->tracker = tracker;
    const comocap::Status s = filter::Scheduler::create(*tracker->tracker, &handle->scheduler);
    if (!s) return tracker->fail(s);
    *out_scheduler = handle.release();
    return tracker->ok();
  });
}

COMOCAP_API void comocap_scheduler_destroy(comocap_scheduler scheduler) {
  if (!live(scheduler)) return;
  scheduler->tag = 0;
  delete scheduler;
}

COMOCAP_API const char* comocap_scheduler_last_error(comocap_scheduler scheduler) {
  return live(scheduler) ? scheduler->last_error.c_str() : "invalid scheduler handle";
}

COMOCAP_API comocap_result comocap_scheduler_choose(comocap_scheduler scheduler,
                                                    const comocap_schedule_request* request,
                                                    uint32_t capacity, uint32_t* out_count,
                                                    uint32_t* out_ids, double* out_gains) {
  if (!live(scheduler)) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scheduler, [&] {
    if (!live(scheduler->tracker)) {
      return scheduler->fail(COMOCAP_ERROR_HANDLE_INVALID, "the scheduler's tracker was destroyed");
    }
    if (out_count == nullptr) return scheduler->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_count is NULL");
    const comocap_schedule_request defaults = COMOCAP_SCHEDULE_REQUEST_INIT;
    const comocap_schedule_request& r = request ? *request : defaults;
    if (r.type != COMOCAP_TYPE_SCHEDULE_REQUEST) {
      return scheduler->fail(COMOCAP_ERROR_STRUCTURE_TYPE, "comocap_schedule_request: wrong structure type tag");
    }
    if (r.gain_model != COMOCAP_SCHEDULE_GAIN_CHAIN && r.gain_model != COMOCAP_SCHEDULE_GAIN_SUM) {
      return scheduler->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_schedule_request: unknown gain_model " +
                                                                 std::to_string(static_cast<int>(r.gain_model)));
    }
    filter::ScheduleRequest q;
    q.candidates = r.candidate_ids;
    q.candidate_count = r.candidate_count;
    q.slots = r.slots;
    q.range_sigma = r.range_sigma;
    q.model = r.gain_model == COMOCAP_SCHEDULE_GAIN_SUM ? filter::GainModel::Sum : filter::GainModel::Chain;
    const comocap::Status valid = scheduler->scheduler->check(q);
    if (!valid) return scheduler->fail(valid);
    if (capacity == 0) {
      *out_count = q.slots;
      return scheduler->ok();
    }
    if (capacity < q.slots) {
      *out_count = q.slots;
      return scheduler->fail(COMOCAP_ERROR_SIZE_INSUFFICIENT, "capacity " + std::to_string(capacity) + " is below the " +
                                                                  std::to_string(q.slots) + " slots requested");
    }
    if (out_ids == nullptr) return scheduler->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_ids is NULL");
    const comocap::Status s = scheduler->scheduler->choose(q, out_ids, out_gains, capacity);
    if (!s) return scheduler->fail(s);
    *out_count = q.slots;
    return scheduler->ok();
  });
}
