// The tracker's configuration, its per-advance diagnostics and the estimate it reports
// (tracker.hpp includes this; the parts of the filter use it without the facade).
#pragma once

#include <cstdint>
#include <limits>

#include "core/status.hpp"
#include "core/types.hpp"
#include "filter/method_policy.hpp"

namespace comocap::filter {

// Decoupled: an inter-user range updates both users' filters, which keep no cross-correlation.
// Each takes this share of the range's information, so that the two together count it once
// (docs/filter.md, "Inter-user ranges in the decoupled structure": what it approximates).
inline constexpr double kDecoupledInterShare = 0.5;
// A range sigma (m) outside [kMinRangeSigma, kMaxRangeSigma] is refused: under 1 micrometre is
// not a physical range sigma, and over 10 m a range says nothing in a room.
inline constexpr double kMinRangeSigma = 1e-6;
inline constexpr double kMaxRangeSigma = 10.0;
// Initial sigmas (m, m/s) of a transceiver's state must lie under this: beyond it the state is
// not an estimate at all and the linearisation of a range about it means nothing.
inline constexpr double kMaxInitialSigma = 100.0;

struct TrackerConfig {
  Method method = Method::Comocap;
  double process_noise_q = 10.0;      // m^2/s^3
  double default_range_sigma = 0.002; // m
  double gate_chi2 = 16.0;            // 1-dof NIS gate, 0 = off
  double selection_fraction = 2.0 / 3.0;
  double max_range = 100.0;           // m
  double time_tolerance = 0.05;       // s
  double group_window = 0.0;          // s
  uint32_t max_pending = 65536;
  double initial_position_sigma = 0.05;
  double initial_velocity_sigma = 0.5;
  Structure structure = Structure::Decoupled;
  uint32_t threads = 0;
  uint32_t max_reference_users = 3;  // ms-comocap, decoupled; 0 = all
  // Decoupled: reference-term workspaces per worker thread; 0 = limits::kReferenceWorkspaces
  // (fewer only to test the batching past that many references; the result is the same).
  uint32_t reference_workspaces = 0;
  // Lost lock: a body transceiver of which the gate refuses half or more of the ranges offered,
  // step after step, for this long (s) is put back by multilateration from the ranges it heard
  // meanwhile (as at the start: four or more known transceivers, not coplanar, residual under
  // multilateration_max_residual); 0 = never. Longer than a capture glitch or a burst of NLOS
  // ranges should last.
  double reacquire_after = 0.2;
  // Multilateration (a start, or a transceiver put back after a lost lock) uses the ranges heard
  // within this window (s) before the step: long enough to hear four anchors on a schedule,
  // short enough that the transceiver has not moved far (at walking speed, centimetres).
  double init_window = 0.5;
  // Multilateration refuses a fit whose RMS range residual exceeds this (m): ranges that
  // disagree this much come from NLOS paths or a transceiver that moved while they were taken.
  double multilateration_max_residual = 0.25;
  // Observability monitor (observability.hpp): the forgetting time constant (s) of the anchoring
  // information, and the standard deviation (m; rotation at 1 m lever) above which a rigid mode
  // is reported unobservable (and held, docs/filter.md).
  double observability_tau = 1.0;
  double unobservable_sigma = 0.05;
  Status validate() const;
};

struct TransceiverEstimate {
  uint32_t id = 0;
  uint32_t user = kEnvironmentUser;
  bool initialised = false;
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  Mat3 covariance = Mat3::Zero();
};

struct StepDiagnostics {
  uint64_t offered = 0, used = 0, gated = 0, deselected = 0, deferred = 0, refused_invalid = 0;
  double nis_sum = 0.0;
  uint64_t total_used = 0, total_gated = 0;
  uint64_t total_reacquired = 0;  // transceivers put back by multilateration after a lost lock
  double nis_mean() const { return used ? nis_sum / static_cast<double>(used) : 0.0; }
};

}  // namespace comocap::filter
