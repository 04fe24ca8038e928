// The C entry points of comocap_schedule.h: the transmitter scheduler.
#include <string>

#include "api/api_internal.hpp"
#include "comocap/comocap_schedule.h"
#include "filter/schedule.hpp"

using comocap::api::guard;
using comocap::api::invalid_message;
using comocap::api::publish;
using comocap::api::resolve;
using comocap::api::retire;
using comocap::api::TrackerObject;
namespace filter = comocap::filter;

namespace {
struct SchedulerObject : comocap::api::HandleBase {
  static constexpr comocap::handles::Kind kKind = comocap::handles::Kind::kScheduler;
  using Handle = comocap_scheduler;
  comocap_tracker tracker = nullptr;  // a handle, resolved at each call: a destroyed tracker is refused
  std::unique_ptr<filter::Scheduler> scheduler;
};
}  // namespace

COMOCAP_API comocap_result comocap_scheduler_create(comocap_tracker tracker_h, comocap_scheduler* out_scheduler) {
  return comocap::api::thread_call([&](comocap::api::HandleBase& slot) {
    if (out_scheduler == nullptr) return slot.fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_scheduler is NULL");
    *out_scheduler = nullptr;
    TrackerObject* tracker = resolve<TrackerObject>(tracker_h);
    if (tracker == nullptr) return slot.fail(COMOCAP_ERROR_HANDLE_INVALID, invalid_message<TrackerObject>(tracker_h));
    auto object = std::make_unique<SchedulerObject>();
    object->tracker = tracker_h;
    const comocap::Status s = filter::Scheduler::create(*tracker->tracker, &object->scheduler);
    if (!s) return slot.fail(s);
    *out_scheduler = publish(std::move(object));
    if (*out_scheduler == nullptr) return slot.fail(COMOCAP_ERROR_OUT_OF_MEMORY, comocap::api::kHandleTableFull);
    return slot.ok();
  });
}

COMOCAP_API void comocap_scheduler_destroy(comocap_scheduler scheduler) { retire<SchedulerObject>(scheduler); }

COMOCAP_API const char* comocap_scheduler_last_error(comocap_scheduler scheduler_h) {
  const SchedulerObject* scheduler = resolve<SchedulerObject>(scheduler_h);
  return scheduler ? scheduler->last_error.c_str() : invalid_message<SchedulerObject>(scheduler_h);
}

COMOCAP_API comocap_result comocap_scheduler_choose(comocap_scheduler scheduler_h,
                                                    const comocap_schedule_info* request,
                                                    uint32_t capacity, uint32_t* out_count,
                                                    uint32_t* out_ids, double* out_gains) {
  SchedulerObject* scheduler = resolve<SchedulerObject>(scheduler_h);
  if (scheduler == nullptr) return COMOCAP_ERROR_HANDLE_INVALID;
  return guard(scheduler, [&] {
    if (comocap::api::tracker_of(scheduler->tracker) == nullptr) {
      return scheduler->fail(COMOCAP_ERROR_HANDLE_INVALID, "the scheduler's tracker was destroyed");
    }
    if (out_count == nullptr) return scheduler->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "out_count is NULL");
    const comocap_schedule_info defaults = COMOCAP_SCHEDULE_INFO_INIT;
    const comocap_schedule_info& r = request ? *request : defaults;
    if (r.type != COMOCAP_TYPE_SCHEDULE_INFO) {
      return scheduler->fail(COMOCAP_ERROR_STRUCTURE_TYPE, "comocap_schedule_info: wrong structure type tag");
    }
    if (r.gain_model != COMOCAP_SCHEDULE_GAIN_CHAIN && r.gain_model != COMOCAP_SCHEDULE_GAIN_SUM) {
      return scheduler->fail(COMOCAP_ERROR_INVALID_ARGUMENT, "comocap_schedule_info: unknown gain_model " +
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
