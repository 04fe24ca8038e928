// Runs a tracker over a simulated scenario and scores it against the truth: the paper's metrics
// (absolute, shape, wrist and relative-wrist error, NEES, observability flags) and per-cycle series
// for plots. Used by `comocap bench paper` and by the tests.
#pragma once

#include <string>
#include <vector>

#include "core/status.hpp"
#include "filter/tracker.hpp"
#include "sim/scenario.hpp"

namespace comocap::sim {

struct EvalSetup {
  filter::TrackerConfig config;   // the method is set per run
  double settle_s = 0.5;          // frames before this are not scored
  bool start_from_truth = false;  // else the tracker multilaterates
  std::string wrist_point = "right_wrist";
  double near_m = 0.30;           // relative-wrist error is scored where the true distance is below
  Vec3 axis = Vec3::UnitZ();      // the approach axis, for the wrist-coordinate series
  bool keep_nees = false;         // fill EvalSeries::nees (every frame, every body transceiver)
};

struct EvalSeries {
  std::vector<double> t, wrist_true, wrist_est, err_mm, shape_mm, rel_err_mm, wrist_dist_m;
  // Per frame: 1 where some user was reported unobservable (translation or rotation).
  std::vector<unsigned char> flagged;
  // With keep_nees: frames x body transceivers (rig order), e^T P^-1 e of each transceiver's
  // position error with the covariance estimate() reports (held modes included); NaN where it is
  // not initialised or P is not positive definite.
  std::vector<double> nees;
};

struct EvalResult {
  double rms_mm = 0, shape_rms_mm = 0, wrist_rms_mm = 0, rel_wrist_rms_mm_near = 0;
  long near_frames = 0;
  double measurements_per_cycle = 0, nees_mean = 0;
  double flagged_fraction = 0;    // scored frames where some user was reported unobservable
  long unscored = 0;              // transceiver-frames without an estimate after settling
  double seconds = 0;             // wall time of the tracker calls
  EvalSeries series;
};

// Builds a tracker for the scenario's rig and runs every cycle from the start (the scenario is
// reset first).
Status evaluate(Scenario* scenario, const EvalSetup& setup, EvalResult* out);

// The residual RMS (m) of the best rigid fit of `est` onto `truth` (Kabsch/Umeyama, no scale).
double rigid_fit_rms(const std::vector<Vec3>& est, const std::vector<Vec3>& truth);

}  // namespace comocap::sim
