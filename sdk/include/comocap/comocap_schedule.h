/**
 * @file comocap_schedule.h
 * Transmitter scheduling by expected information gain: which transceiver a time-slotted ranging
 * system (acoustic, UWB TDMA: one transmission per slot, heard by every receiver) should fire in
 * each of the next slots so that the slots buy the most information about what a tracker
 * estimates. See docs/scheduling.md.
 *
 * All conventions of comocap.h hold (units, results, handles, type tags, two-call arrays,
 * ownership, threads).
 */
#ifndef COMOCAP_SCHEDULE_H_
#define COMOCAP_SCHEDULE_H_

#include "comocap/comocap.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Transmitter scheduling
 * ------------------------------------------------------------------------------------------- */

/** A scheduler made for one tracker. It reads the tracker's estimates at each
 *  comocap_scheduler_choose() call; it holds workspaces sized for the tracker's rig. */
typedef struct comocap_scheduler_T* comocap_scheduler;

/** How the terms of one firing's receivers add up (comocap_schedule_info::gain_model). */
typedef enum comocap_schedule_gain_model {
  /** The chain rule within a firing: each receiver's term sees the transmitter's uncertainty
   *  after the receivers before it. The default: closest to the exact joint gain. */
  COMOCAP_SCHEDULE_GAIN_CHAIN = 0,
  /** The plain sum of 0.5 log(1 + s/R) over receivers, each as if it were the only one. */
  COMOCAP_SCHEDULE_GAIN_SUM = 1,
  COMOCAP_SCHEDULE_GAIN_MAX_ENUM = 0x7FFFFFFF
} comocap_schedule_gain_model;

/** What to plan: how many slots, from which transmitters, at which range noise. */
typedef struct comocap_schedule_info {
  comocap_structure_type type;       /**< COMOCAP_TYPE_SCHEDULE_INFO */
  const void* next;                  /**< extension chain: NULL (no extension is defined yet) */
  const uint32_t* candidate_ids;     /**< transmitters to choose from (body or room), no repeats;
                                          NULL with candidate_count 0: every transceiver of the rig.
                                          Read during the call only. */
  uint32_t candidate_count;          /**< entries in candidate_ids */
  uint32_t slots;                    /**< firings to plan, at least 1 (at most 1048576) */
  double range_sigma;                /**< range std. dev. (m) in [1e-6, 10]; 0 = the tracker's default */
  comocap_schedule_gain_model gain_model; /**< COMOCAP_SCHEDULE_GAIN_CHAIN by default */
} comocap_schedule_info;
/** Initialises a comocap_schedule_info: its type tag, next = NULL and the defaults (every
 *  transceiver a candidate, one slot, the tracker's range sigma, the chain model). */
#define COMOCAP_SCHEDULE_INFO_INIT \
  {COMOCAP_TYPE_SCHEDULE_INFO, NULL, NULL, 0u, 1u, 0.0, COMOCAP_SCHEDULE_GAIN_CHAIN}

/** Creates a scheduler for `tracker`; *out_scheduler receives the handle (NULL on failure). All
 *  its workspaces are allocated here. The tracker must outlive the scheduler: destroy the
 *  scheduler first. Threads: not concurrently with other calls on `tracker`. Errors:
 *  INVALID_ARGUMENT (out_scheduler NULL), HANDLE_INVALID (tracker), OUT_OF_MEMORY; the details go
 *  to comocap_thread_last_error(). */
COMOCAP_API comocap_result comocap_scheduler_create(comocap_tracker tracker, comocap_scheduler* out_scheduler);

/** Destroys a scheduler; NULL (or any handle that is not a live scheduler) is a no-op. The
 *  tracker is not affected. */
COMOCAP_API void comocap_scheduler_destroy(comocap_scheduler scheduler);

/** The details of the scheduler's last failed call ("" after a success). Owned by the scheduler,
 *  valid until its next call or its destruction. */
COMOCAP_API const char* comocap_scheduler_last_error(comocap_scheduler scheduler);

/** Plans info->slots firings, in firing order: out_ids[i] is the transmitter of slot i and
 *  out_gains[i] (may be NULL) its expected information gain in nats, given the tracker's current
 *  estimates and the firings planned before it. A transmitter can appear more than once.
 *
 *  Two-call idiom on the slot count: with capacity 0, only *out_count (= info->slots) is
 *  written; a non-zero capacity below it gives SIZE_INSUFFICIENT and writes *out_count.
 *  info NULL means COMOCAP_SCHEDULE_INFO_INIT. The tracker is only read; the call allocates
 *  no memory. On an error nothing but *out_count (SIZE_INSUFFICIENT) is written.
 *
 *  Threads: not concurrently with calls on this scheduler or on its tracker (the tracker must
 *  not change while the plan is made). Errors: HANDLE_INVALID (a NULL, destroyed or forged
 *  scheduler, or a scheduler whose tracker was destroyed: destroy the scheduler first),
 *  INVALID_ARGUMENT (out_count NULL, out_ids NULL with capacity > 0, slots 0 or too
 *  many, candidate_ids NULL with a count, unknown gain_model), STRUCTURE_TYPE, UNKNOWN_ID (a
 *  candidate the rig does not have), DUPLICATE_ID (a candidate twice), NOT_FINITE /
 *  SIGMA_INVALID (range_sigma), SIZE_INSUFFICIENT. */
COMOCAP_API comocap_result comocap_scheduler_choose(comocap_scheduler scheduler,
                                                    const comocap_schedule_info* info,
                                                    uint32_t capacity, uint32_t* out_count,
                                                    uint32_t* out_ids, double* out_gains);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* COMOCAP_SCHEDULE_H_ */
