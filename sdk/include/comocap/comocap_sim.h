/**
 * @file comocap_sim.h
 * The transceiver simulator of the COMOCAP SDK: real motion capture (a BVH pair,
 * or a CSV of named points) drives simulated body-worn and environment transceivers, and the
 * scenario yields, cycle by cycle, the rig, the range measurements and headset position fixes a
 * real system would produce, and the ground truth. See docs/simulator.md.
 *
 * All conventions of comocap.h hold (units, results, handles, type tags, two-call arrays,
 * ownership, threads). Ids: user u (0-based, in input order) has user id u + 1 and transceivers
 * (u + 1) * 100 + k (k in placement order); environment transceiver e has id 1000 + e.
 */
#ifndef COMOCAP_SIM_H_
#define COMOCAP_SIM_H_

#include "comocap/comocap.h"

#ifdef __cplusplus
extern "C" {
#endif


/** A simulated scenario: motion, placement, layout and measurement model, stepped by cycles. */
typedef struct comocap_sim_scenario_T* comocap_sim_scenario;

/** When the simulated ranges of a cycle are measured. */
typedef enum comocap_sim_timing {
  /** Every pair once per cycle, stamped at the cycle time k / rate (the paper's setting). */
  COMOCAP_SIM_TIMING_ALL_PAIRS = 0,
  /** Acoustic broadcast: each transceiver fires in its slot of the cycle, every other one hears
   *  it after the time of flight at speed_of_sound; stamped at the arrival time. */
  COMOCAP_SIM_TIMING_BROADCAST = 1,
  COMOCAP_SIM_TIMING_MAX_ENUM = 0x7FFFFFFF
} comocap_sim_timing;

/** Options of a simulated scenario (comocap_sim_scenario_create). */
typedef struct comocap_sim_config {
  comocap_structure_type type;  /**< COMOCAP_TYPE_SIM_CONFIG */
  const void* next;             /**< extension chain: NULL (no extension is defined yet) */
  const char* layout;           /**< "paper2", "room4", "room8" or a JSON file; NULL = "room4" */
  const char* placement_path;   /**< BVH input: a JSON placement file; NULL = the built-in 13 */
  double rate_hz;               /**< measurement cycles per second */
  double noise_sigma;           /**< Gaussian range noise (m) */
  uint64_t seed; /**< seed of the noise, NLOS and dropout draws (same seed, same ranges) */
  double contact_distance;      /**< BVH pair: align B so the closest right wrists are this far (m); < 0 = no alignment */
  comocap_sim_timing timing;    /**< when the ranges of a cycle are measured */
  double speed_of_sound;        /**< m/s, for COMOCAP_SIM_TIMING_BROADCAST */
  double nlos_probability;      /**< chance of a non-line-of-sight range (always longer) */
  double nlos_mean_excess;      /**< mean excess length of an NLOS range (m), exponential */
  double dropout_probability;   /**< chance that a range is lost */
  comocap_bool32 paper_occlusion; /**< non-zero: three of the four environment-reference links dropped */
  comocap_bool32 body_occlusion; /**< non-zero: links through a body (bone capsules) dropped (BVH only) */
  comocap_bool32 headset;       /**< non-zero: 90 Hz, 1 mm position fixes of each "head" transceiver */
} comocap_sim_config;
/** Initialises a comocap_sim_config: its type tag, next = NULL and the defaults. */
#define COMOCAP_SIM_CONFIG_INIT                                                          \
  {COMOCAP_TYPE_SIM_CONFIG, NULL, NULL, NULL, 120.0, 0.002, 1u, 0.12,                    \
   COMOCAP_SIM_TIMING_ALL_PAIRS, 343.0, 0.0, 0.1, 0.0, 0, 0, 0}

/** What a scenario holds: counts, cycles, rate, duration and alignment. */
typedef struct comocap_sim_info {
  comocap_structure_type type;  /**< COMOCAP_TYPE_SIM_INFO */
  void* next;                   /**< extension chain: NULL (no extension is defined yet) */
  uint32_t users;               /**< number of users */
  uint32_t body_transceivers;   /**< number of body-worn transceivers */
  uint32_t environment_transceivers; /**< number of environment transceivers */
  uint32_t cycles;              /**< how many times step() succeeds */
  double rate_hz;               /**< measurement cycles per second */
  double duration;              /**< s, of the motion */
  double alignment_shift;       /**< m, how far B was moved along the approach axis (0 if not aligned) */
  double approach_axis[3];      /**< unit vector along which B was moved (room frame) */
} comocap_sim_info;
/** Initialises a comocap_sim_info: its type tag, next = NULL and the defaults. */
#define COMOCAP_SIM_INFO_INIT \
  {COMOCAP_TYPE_SIM_INFO, NULL, 0u, 0u, 0u, 0u, 0.0, 0.0, 0.0, {0, 0, 0}}

/** The true position of one body transceiver at the current cycle. */
typedef struct comocap_sim_truth {
  comocap_structure_type type;  /**< COMOCAP_TYPE_SIM_TRUTH */
  void* next;                   /**< extension chain: NULL (no extension is defined yet) */
  uint32_t transceiver_id;      /**< a body transceiver */
  uint32_t user_id;             /**< its wearer */
  double position[3];           /**< room frame (m) at the current cycle time */
} comocap_sim_truth;
/** Initialises a comocap_sim_truth: its type tag, next = NULL and the defaults. */
#define COMOCAP_SIM_TRUTH_INIT {COMOCAP_TYPE_SIM_TRUTH, NULL, 0u, 0u, {0, 0, 0}}

/** Creates a scenario from two BVH files (person A and B, CMU units: 1 unit = 1/0.45 inch; frame
 *  0, the converter's T-pose, is skipped). config may be NULL for the defaults. On failure
 *  *out_scenario is NULL and comocap_thread_last_error() gives the reason (file, line and
 *  problem). Errors: INVALID_ARGUMENT, STRUCTURE_TYPE, FILE_IO, PARSE, TRUNCATED, NO_ENVIRONMENT,
 *  OUT_OF_MEMORY. Any thread. */
COMOCAP_API comocap_result comocap_sim_scenario_create_bvh(const char* bvh_a, const char* bvh_b,
                                                           const comocap_sim_config* config,
                                                           comocap_sim_scenario* out_scenario);
/** The same from a CSV "time_s,user,transceiver,x,y,z" (docs/simulator.md). No alignment, no
 *  body occlusion (there is no skeleton). Any thread. */
COMOCAP_API comocap_result comocap_sim_scenario_create_csv(const char* csv_path,
                                                           const comocap_sim_config* config,
                                                           comocap_sim_scenario* out_scenario);
/** Destroys a scenario; NULL or any invalid handle is a no-op. */
COMOCAP_API void comocap_sim_scenario_destroy(comocap_sim_scenario scenario);
/** The details of the last failed call on this scenario, or "". Valid until the next call on it. */
COMOCAP_API const char* comocap_sim_scenario_last_error(comocap_sim_scenario scenario);

/** The scenario's counts, cycles, rate, duration and alignment. */
COMOCAP_API comocap_result comocap_sim_scenario_get_info(comocap_sim_scenario scenario,
                                                         comocap_sim_info* out_info);
/** A new rig with the scenario's users and transceivers; the caller owns it (comocap_rig_destroy). */
COMOCAP_API comocap_result comocap_sim_scenario_create_rig(comocap_sim_scenario scenario,
                                                           comocap_rig* out_rig);

/** Generates the next cycle. COMOCAP_END_OF_STREAM after the last one (nothing changes then).
 *  out_time (may be NULL) receives the cycle time (s). No allocation. */
COMOCAP_API comocap_result comocap_sim_scenario_step(comocap_sim_scenario scenario, double* out_time);
/** Back to before the first cycle; the same seed gives the same measurements again. */
COMOCAP_API comocap_result comocap_sim_scenario_reset(comocap_sim_scenario scenario);

/** This cycle's ranges (two-call idiom; each element's type must be
 *  COMOCAP_TYPE_RANGE_MEASUREMENT). CALL_ORDER before the first step. */
COMOCAP_API comocap_result comocap_sim_scenario_get_ranges(comocap_sim_scenario scenario,
                                                           uint32_t capacity, uint32_t* out_count,
                                                           comocap_range_measurement* out_ranges);
/** This cycle's headset position fixes (two-call idiom; type COMOCAP_TYPE_POSITION_FIX). */
COMOCAP_API comocap_result comocap_sim_scenario_get_fixes(comocap_sim_scenario scenario,
                                                          uint32_t capacity, uint32_t* out_count,
                                                          comocap_position_fix* out_fixes);
/** Every body transceiver's true position at this cycle's time, rig order (two-call idiom; type
 *  COMOCAP_TYPE_SIM_TRUTH). Before the first step: the positions at time 0. */
COMOCAP_API comocap_result comocap_sim_scenario_get_truth(comocap_sim_scenario scenario,
                                                          uint32_t capacity, uint32_t* out_count,
                                                          comocap_sim_truth* out_truth);
/** The true skeleton joint positions of one user at this cycle's time as x,y,z triples
 *  (two-call idiom on the joint count; out_xyz holds 3 * capacity doubles). 0 joints for CSV input. */
COMOCAP_API comocap_result comocap_sim_scenario_get_joints(comocap_sim_scenario scenario,
                                                           uint32_t user_id, uint32_t capacity,
                                                           uint32_t* out_count, double* out_xyz);
/** The name of joint `index` of a user (as in the BVH); owned by the scenario, valid until it is
 *  destroyed. NULL for a bad user id or index. */
COMOCAP_API const char* comocap_sim_scenario_joint_name(comocap_sim_scenario scenario,
                                                        uint32_t user_id, uint32_t index);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* COMOCAP_SIM_H_ */
