// `comocap bench stress`: the "robust to manoeuvres" stress set of issue 12. Every method of the
// tracker on motion that a real deployment meets and the paper scene does not: upper body only
// (8 transceivers per person), truth captured at 30 Hz and linearly upsampled to the 120 Hz
// measurement rate, seeded glitches in the truth (one transceiver jumps a few centimetres for one
// to three capture frames), and synthetic walkers whose arms swing in fast bursts (hands at about
// 5 m/s and 100 m/s^2). Scores each method against the posterior CRLB, with NEES over all scored
// frames and after recovery windows, divergence and recovery times; checks the targets.
// Definitions: docs/stress.md. Deterministic for a seed (apart from the timings).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include <Eigen/Cholesky>

#include "command.hpp"
#include "filter/tracker.hpp"
#include "lab/bench_scene.hpp"
#include "lab/bounds.hpp"
#include "lab/handshake.hpp"
#include "motion/bvh.hpp"
#include "motion/motion.hpp"
#include "motion/placement.hpp"
#include "sim/scenario.hpp"

namespace {

namespace sim = comocap::sim;
namespace filter = comocap::filter;
using comocap::Mat3;
using comocap::Status;
using comocap::Vec3;
using comocap::tool::kExitBadInput;
using comocap::tool::kExitFailure;
using comocap::tool::kExitOk;
using nlohmann::json;

// ---- the design of the stress set (fixed before any run; docs/stress.md) -----------------------

constexpr double kRateHz = 120.0;          // measurement cycles per second
constexpr double kTruthRateHz = 30.0;      // the capture rate of the truth
constexpr double kSettleS = 0.5;           // frames before this are not scored
constexpr double kRecoveryWindowS = 0.5;   // excluded after each glitch or excursion onset
constexpr double kDivergeMultiple = 10.0;  // an excursion: frame error > this x the frame's PCRLB
constexpr double kDivergeMinS = 0.5;       // ... a divergence: an excursion longer than this
constexpr double kGlitchMinM = 0.02, kGlitchMaxM = 0.05;  // jump of the glitched transceiver
constexpr int kGlitchMaxKnots = 3;         // capture frames a glitch lasts (1 to this)
constexpr double kGlitchSpacingS = 1.0;    // one glitch per this much scored time
constexpr double kNeesTarget = 20.0, kPcrlbTarget = 2.0;

// Synthetic walkers: the path of bench_scene.hpp's walkers (a circle of their own, at 0.225 m/s),
// an upper body of 8 transceivers with rigid straight arms that swing about the shoulder in the
// sagittal plane, calm (0.15 rad at 4 rad/s) with bursts of a fast swing (theta0 at 20 rad/s):
// 2 s bursts every 3 s from 1 s on, raised-cosine ramps of 0.5 s (shorter ramps add their own
// acceleration, 2 e' w theta0 L, to the design's peak).
// Wrist speed peaks at kWristArmM * theta0 * w = 5 m/s, tangential acceleration at
// kWristArmM * theta0 * w^2 = 100 m/s^2 (the centripetal part, 44 m/s^2, peaks where that is 0).
constexpr double kSwingW = 20.0, kDesignPeakSpeed = 5.0, kWristArmM = 0.57, kElbowArmM = 0.30;
constexpr double kTheta0 = kDesignPeakSpeed / (kWristArmM * kSwingW);
constexpr double kBurstPeriodS = 3.0, kBurstStartS = 1.0, kBurstLenS = 2.0, kBurstRampS = 0.5;
constexpr double kWalkSpeed = 0.225;      // m/s along the circle
constexpr double kUserBurstShiftS = 0.4;  // user u's bursts start u x this later

const char* kMethods[] = {"comocap", "ms-comocap", "env-only", "joint"};
const char* kWalkerPoints[] = {"head",       "chest",      "left_shoulder", "right_shoulder",
                               "left_elbow", "right_elbow", "left_wrist",   "right_wrist"};

struct StressArgs {
  std::string json_path, markdown_path, placement, env = "room4";
  double noise_mm = 2.0;
  int seeds = 3;
  uint64_t first_seed = 1;
  bool quick = false, truth_trace = false;
};

int fail(const Status& s) { return comocap::tool::exit_for("comocap bench stress", s); }

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double get(const json& j, const char* k) { return j.contains(k) && j[k].is_number() ? j[k].get<double>() : NAN; }

// ---- motion ----------------------------------------------------------------------------------

// 0 before the first burst, raised-cosine ramps up and down, 1 inside a burst.
double burst_envelope(double t) {
  if (t < kBurstStartS) return 0.0;
  const double p = std::fmod(t - kBurstStartS, kBurstPeriodS);
  if (p >= kBurstLenS) return 0.0;
  if (p < kBurstRampS) return 0.5 * (1.0 - std::cos(M_PI * p / kBurstRampS));
  if (p > kBurstLenS - kBurstRampS) return 0.5 * (1.0 - std::cos(M_PI * (kBurstLenS - p) / kBurstRampS));
  return 1.0;
}

// Point k (kWalkerPoints order) of walker u of `users` at time t. Local frame: +x the walker's
// left, +y up, +z forward (along its path).
Vec3 walker_point(int users, int u, int k, double t) {
  const double phase = 2.0 * M_PI * u / std::max(users, 1);
  const double radius = users <= 2 ? 0.9 : 1.0 + 0.35 * users;
  const double a = phase + kWalkSpeed / radius * t;
  const Vec3 centre(radius * std::cos(a), 0.0, radius * std::sin(a));
  const Vec3 left(std::cos(a), 0.0, std::sin(a)), fwd(-std::sin(a), 0.0, std::cos(a)), up = Vec3::UnitY();
  const double bob = 0.02 * std::sin(8.0 * t);
  Vec3 local;
  if (k == 0) {
    local = Vec3(0.0, 1.72, 0.05);
  } else if (k == 1) {
    local = Vec3(0.0, 1.32, 0.12);
  } else {
    const bool is_left = (k % 2) == 0;  // 2, 4, 6 left; 3, 5, 7 right
    const Vec3 shoulder(is_left ? 0.19 : -0.19, 1.45, 0.0);
    const double psi = (is_left ? 0.0 : M_PI) + 0.7 * u;
    const double e = burst_envelope(t - kUserBurstShiftS * u);
    const double theta = 0.15 + (1.0 - e) * 0.15 * std::sin(4.0 * t + psi) + e * kTheta0 * std::sin(kSwingW * t + psi);
    const Vec3 dir(0.0, -std::cos(theta), std::sin(theta));
    const double len = k <= 3 ? 0.0 : (k <= 5 ? kElbowArmM : kWristArmM);
    local = shoulder + len * dir;
  }
  local.y() += bob;
  return centre + local.x() * left + local.y() * up + local.z() * fwd;
}

void walkers_motion(int users, double duration, sim::MotionSet* out) {
  *out = comocap::bench::sampled_motion(
      "synthetic walkers", users, duration, kRateHz, std::vector<std::string>(std::begin(kWalkerPoints), std::end(kWalkerPoints)),
      [](int u) { return std::string(1, static_cast<char>('A' + u)); },
      [users](int u, int k, double t) { return walker_point(users, u, k, t); });
}

// The motion sampled at `rate` (a capture at that rate): every point and joint at k / rate.
sim::MotionSet resample(const sim::MotionSet& in, double rate) {
  sim::MotionSet m;
  m.origin = in.origin;
  m.alignment = in.alignment;
  const int n = static_cast<int>(std::floor(in.duration() * rate + 1e-9));
  for (int i = 0; i <= n; ++i) m.times.push_back(i / rate);
  for (size_t u = 0; u < in.users.size(); ++u) {
    const sim::MotionUser& src = in.users[u];
    sim::MotionUser mu = src;
    const size_t np = src.points.size(), nj = src.joint_names.size();
    mu.point_samples.assign((n + 1) * np, Vec3::Zero());
    mu.joint_samples.assign((n + 1) * nj, Vec3::Zero());
    for (int i = 0; i <= n; ++i) {
      in.points_at(static_cast<int>(u), m.times[static_cast<size_t>(i)], mu.point_samples.data() + i * np);
      if (nj) in.joints_at(static_cast<int>(u), m.times[static_cast<size_t>(i)], mu.joint_samples.data() + i * nj);
    }
    m.users.push_back(std::move(mu));
  }
  return m;
}

// Peak speed and acceleration of the users' wrist points over a motion's own samples (central
// differences on a non-uniform grid).
struct Peaks {
  double speed = 0, accel = 0;
  std::string speed_at, accel_at;  // "user/point @ t"
};

Peaks hand_peaks(const sim::MotionSet& m) {
  Peaks pk;
  const auto& t = m.times;
  for (size_t u = 0; u < m.users.size(); ++u) {
    for (const char* hand : {"left_wrist", "right_wrist"}) {
      const int k = m.point_index(static_cast<int>(u), hand);
      if (k < 0) continue;
      const sim::MotionUser& mu = m.users[u];
      const size_t np = mu.points.size();
      auto p = [&](size_t i) { return mu.point_samples[i * np + static_cast<size_t>(k)]; };
      for (size_t i = 1; i + 1 < t.size(); ++i) {
        const Vec3 v0 = (p(i) - p(i - 1)) / (t[i] - t[i - 1]), v1 = (p(i + 1) - p(i)) / (t[i + 1] - t[i]);
        const double speed = ((p(i + 1) - p(i - 1)) / (t[i + 1] - t[i - 1])).norm();
        const double accel = ((v1 - v0) / (0.5 * (t[i + 1] - t[i - 1]))).norm();
        char at[96];
        std::snprintf(at, sizeof at, "%s/%s @ %.3f s", mu.name.c_str(), hand, t[i]);
        if (speed > pk.speed) {
          pk.speed = speed;
          pk.speed_at = at;
        }
        if (accel > pk.accel) {
          pk.accel = accel;
          pk.accel_at = at;
        }
      }
    }
  }
  return pk;
}

// The interpolated truth's peak hand speed: between consecutive capture frames (glitches included).
double truth_hand_speed(const sim::MotionSet& m) {
  double best = 0;
  for (size_t u = 0; u < m.users.size(); ++u) {
    for (const char* hand : {"left_wrist", "right_wrist"}) {
      const int k = m.point_index(static_cast<int>(u), hand);
      if (k < 0) continue;
      const size_t np = m.users[u].points.size();
      for (size_t i = 0; i + 1 < m.times.size(); ++i) {
        const Vec3 d = m.users[u].point_samples[(i + 1) * np + k] - m.users[u].point_samples[i * np + k];
        best = std::max(best, d.norm() / (m.times[i + 1] - m.times[i]));
      }
    }
  }
  return best;
}

// ---- glitches --------------------------------------------------------------------------------

struct Glitch {
  int user = 0, point = 0, first_knot = 0, knots = 1;
  Vec3 offset = Vec3::Zero();
  double onset_s = 0, first_s = 0, end_s = 0;  // truth leaves the clean path / is off / is back
};

double u01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// One glitch per kGlitchSpacingS of scored time, each inside its own slot of the scored span:
// a random transceiver of a random user is moved by a random offset (uniform direction, length
// uniform in [kGlitchMinM, kGlitchMaxM]) for 1 to kGlitchMaxKnots consecutive capture frames, with
// clean frames before and after inside the slot. Applied to the capture samples, so the
// upsampled truth ramps to the jump over one capture interval and back.
std::vector<Glitch> add_glitches(sim::MotionSet* knots, uint64_t seed, uint64_t motion_index) {
  // Its own stream (not the range noise's), and another one for each motion of the set.
  std::mt19937_64 rng((seed ^ 0x5354524553535f47ull) + 0x9e3779b97f4a7c15ull * motion_index);
  const auto& t = knots->times;
  const int last = static_cast<int>(t.size()) - 1;
  const double span = t.back() - kSettleS;
  const int n = std::max(1, static_cast<int>(std::floor(span / kGlitchSpacingS)));
  const double slot = span / n;
  std::vector<Glitch> out;
  for (int j = 0; j < n; ++j) {
    const double lo = kSettleS + j * slot, hi = lo + slot;
    Glitch g;
    g.knots = 1 + static_cast<int>(rng() % kGlitchMaxKnots);
    std::vector<int> candidates;
    for (int m = 1; m + g.knots <= last; ++m) {
      if (t[static_cast<size_t>(m - 1)] >= lo - 1e-9 && t[static_cast<size_t>(m + g.knots)] <= hi + 1e-9) candidates.push_back(m);
    }
    if (candidates.empty()) continue;
    g.first_knot = candidates[rng() % candidates.size()];
    g.user = static_cast<int>(rng() % knots->users.size());
    sim::MotionUser& mu = knots->users[static_cast<size_t>(g.user)];
    g.point = static_cast<int>(rng() % mu.points.size());
    const double z = 2.0 * u01(rng) - 1.0, phi = 2.0 * M_PI * u01(rng), r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double len = kGlitchMinM + (kGlitchMaxM - kGlitchMinM) * u01(rng);
    g.offset = len * Vec3(r * std::cos(phi), z, r * std::sin(phi));
    g.onset_s = t[static_cast<size_t>(g.first_knot - 1)];
    g.first_s = t[static_cast<size_t>(g.first_knot)];
    g.end_s = t[static_cast<size_t>(g.first_knot + g.knots)];
    const size_t np = mu.points.size();
    for (int m = g.first_knot; m < g.first_knot + g.knots; ++m) mu.point_samples[static_cast<size_t>(m) * np + g.point] += g.offset;
    out.push_back(g);
  }
  return out;
}

// ---- runs ------------------------------------------------------------------------------------

struct BoundSeries {
  std::vector<double> pcrlb_mm;  // per frame
  double crlb_mm = NAN, pcrlb_rms_mm = NAN;
  int null_modes = 0;
  std::vector<std::vector<double>> truth;  // per frame, 3 x body (only with --truth-trace)
};

void run_bounds(sim::Scenario* sc, bool keep_truth, BoundSeries* out) {
  const filter::TrackerConfig cfg;
  sim::BoundCalculator calc(*sc);
  calc.pcrlb_reset(cfg.process_noise_q, cfg.initial_position_sigma, cfg.initial_velocity_sigma);
  sc->reset();
  double crlb_sum = 0, sq = 0;
  long n = 0;
  while (sc->step()) {
    const double t = sc->time();
    calc.pcrlb_step(t, sc->ranges(), sc->fixes(), sc->truth());
    const double p = 1000.0 * calc.pcrlb_rms_m();
    out->pcrlb_mm.push_back(p);
    if (keep_truth) {
      std::vector<double> row;
      for (const Vec3& x : sc->truth()) row.insert(row.end(), {x.x(), x.y(), x.z()});
      out->truth.push_back(std::move(row));
    }
    if (t < kSettleS - 1e-9) continue;
    const sim::SnapshotBound b = calc.snapshot(sc->ranges(), sc->fixes(), sc->truth());
    crlb_sum += 1000.0 * b.rms_m;
    out->null_modes = std::max(out->null_modes, b.null_modes);
    sq += p * p;
    ++n;
  }
  out->crlb_mm = n ? crlb_sum / n : NAN;
  out->pcrlb_rms_mm = n ? std::sqrt(sq / n) : NAN;
}

struct MethodRun {
  std::vector<double> t, err_sq, nees_sum;  // per frame: sum over scored transceivers
  std::vector<int> err_n, nees_n;
  long unscored = 0;
  double seconds = 0, used = 0;
  double gated_fraction = 0;  // of the ranges offered to the filter's gate over the run, refused
  uint64_t reacquired = 0;    // transceivers the tracker put back by multilateration (lost lock)
};

Status run_method(sim::Scenario* sc, filter::Method method, MethodRun* out) {
  sc->reset();
  filter::TrackerConfig cfg;
  cfg.method = method;
  std::unique_ptr<filter::Tracker> tracker;
  COMOCAP_RETURN_IF_ERROR(filter::Tracker::create(sc->rig(), cfg, &tracker));  // it multilaterates its start
  const auto& ids = sc->body_ids();
  MethodRun r;
  while (sc->step()) {
    const double t = sc->time();
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& m : sc->ranges()) COMOCAP_RETURN_IF_ERROR(tracker->push_range(m));
    COMOCAP_RETURN_IF_ERROR(tracker->advance(t));
    r.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    r.used += static_cast<double>(tracker->diagnostics().used);
    double sq = 0, nees = 0;
    int n = 0, nn = 0;
    for (size_t i = 0; i < ids.size(); ++i) {
      filter::TransceiverEstimate e;
      tracker->estimate(ids[i], &e);
      if (!e.initialised) {
        if (t >= kSettleS - 1e-9) ++r.unscored;
        continue;
      }
      const Vec3 err = e.position - sc->truth()[i];
      sq += err.squaredNorm();
      ++n;
      Eigen::LLT<Mat3> llt(e.covariance);
      if (llt.info() == Eigen::Success) {
        nees += err.dot(llt.solve(err));
        ++nn;
      }
    }
    r.t.push_back(t);
    r.err_sq.push_back(sq);
    r.err_n.push_back(n);
    r.nees_sum.push_back(nees);
    r.nees_n.push_back(nn);
  }
  const auto& d = tracker->diagnostics();
  const double offered = static_cast<double>(d.total_used + d.total_gated);
  r.gated_fraction = offered > 0 ? static_cast<double>(d.total_gated) / offered : 0.0;
  r.reacquired = d.total_reacquired;
  *out = std::move(r);
  return Status::ok();
}

// Scores one method's run against the case's bounds and glitches (definitions: docs/stress.md).
json score(const MethodRun& r, const BoundSeries& b, const std::vector<Glitch>& glitches, size_t cycles_ranges) {
  const double dt = 1.0 / kRateHz;
  const size_t frames = r.t.size();
  double sq = 0, nees = 0, peak = -1, peak_t = NAN;
  long n = 0, nn = 0, scored = 0;
  std::vector<double> frame_err(frames, NAN);
  for (size_t k = 0; k < frames; ++k) {
    if (r.err_n[k]) frame_err[k] = 1000.0 * std::sqrt(r.err_sq[k] / r.err_n[k]);
    if (r.t[k] < kSettleS - 1e-9) continue;
    ++scored;
    sq += r.err_sq[k];
    n += r.err_n[k];
    nees += r.nees_sum[k];
    nn += r.nees_n[k];
    if (std::isfinite(frame_err[k]) && frame_err[k] > peak) {
      peak = frame_err[k];
      peak_t = r.t[k];
    }
  }
  // Excursions: maximal runs of scored frames whose error exceeds kDivergeMultiple x the frame's
  // PCRLB (an uninitialised frame counts as above). Duration: first frame above to the first frame
  // back below (or to one frame past the last, when still open at the end).
  struct Excursion {
    double onset, duration;
    bool open;
  };
  std::vector<Excursion> exc;
  for (size_t k = 0; k < frames; ++k) {
    if (r.t[k] < kSettleS - 1e-9) continue;
    const bool above = !std::isfinite(frame_err[k]) || frame_err[k] > kDivergeMultiple * b.pcrlb_mm[k];
    if (!above) continue;
    size_t e = k;
    while (e < frames && (!std::isfinite(frame_err[e]) || frame_err[e] > kDivergeMultiple * b.pcrlb_mm[e])) ++e;
    exc.push_back({r.t[k], (e < frames ? r.t[e] : r.t[frames - 1] + dt) - r.t[k], e >= frames});
    k = e;
  }
  std::vector<double> onsets;
  for (const Glitch& g : glitches) onsets.push_back(g.onset_s);
  double longest = 0;
  int divergences = 0;
  bool open = false;
  json jexc = json::array();
  for (const auto& x : exc) {
    onsets.push_back(x.onset);
    longest = std::max(longest, x.duration);
    divergences += x.duration > kDivergeMinS + 1e-9 ? 1 : 0;
    open = open || x.open;
    jexc.push_back({{"onset_s", x.onset}, {"duration_s", x.duration}, {"open_at_end", x.open}});
  }
  double nees_aw = 0;
  long nn_aw = 0, frames_aw = 0;
  for (size_t k = 0; k < frames; ++k) {
    if (r.t[k] < kSettleS - 1e-9) continue;
    bool inside = false;
    for (double o : onsets) inside = inside || (r.t[k] >= o - 1e-9 && r.t[k] < o + kRecoveryWindowS - 1e-9);
    if (inside) continue;
    ++frames_aw;
    nees_aw += r.nees_sum[k];
    nn_aw += r.nees_n[k];
  }
  const double rms = n ? 1000.0 * std::sqrt(sq / n) : NAN;
  json j;
  j["rms_mm"] = num(rms);
  j["rms_over_pcrlb"] = num(rms / b.pcrlb_rms_mm);
  j["nees_mean"] = num(nn ? nees / nn : NAN);
  j["nees_mean_after_windows"] = num(nn_aw ? nees_aw / nn_aw : NAN);
  j["frames_scored"] = scored;
  j["frames_after_windows"] = frames_aw;
  j["peak_error_mm"] = num(peak);
  j["peak_error_t_s"] = num(peak_t);
  j["excursions"] = jexc;
  j["diverged"] = divergences > 0;
  j["divergences"] = divergences;
  j["longest_excursion_s"] = longest;
  j["recovered"] = !open;
  j["recovery_s"] = open ? json(nullptr) : json(longest);
  j["unscored"] = r.unscored;
  j["measurements_per_cycle"] = frames ? r.used / frames : 0.0;
  j["ranges_per_cycle"] = cycles_ranges;
  j["gated_fraction"] = r.gated_fraction;
  j["reacquired"] = r.reacquired;
  j["tracker_seconds"] = r.seconds;
  return j;
}

// ---- output ----------------------------------------------------------------------------------

std::string fmt(double v, int prec) {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// The Markdown tables of docs/stress.md, from the JSON alone.
std::string markdown(const json& j) {
  std::ostringstream o;
  o << "Cases (`" << j["env_layout"].get<std::string>() << "`, sigma " << fmt(get(j, "noise_mm"), 1) << " mm, "
    << fmt(get(j, "rate_hz"), 0) << " Hz all pairs, truth at " << fmt(get(j, "truth_rate_hz"), 0)
    << " Hz upsampled, " << j["transceivers_per_user"].get<int>() << " transceivers per person):\n\n"
    << "| case | users | s | hand peak m/s | hand peak m/s^2 | glitches (max mm) | crlb mm | pcrlb mm |\n"
    << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& c : j["cases"]) {
    double gmax = 0;
    for (const auto& g : c["glitches"]) gmax = std::max(gmax, 1000.0 * g["magnitude_m"].get<double>());
    o << "| " << c["name"].get<std::string>() << " | " << c["users"].get<int>() << " | " << fmt(get(c, "duration_s"), 2)
      << " | " << fmt(get(c, "hand_peak_speed_mps"), 2) << " | " << fmt(get(c, "hand_peak_accel_mps2"), 0) << " | "
      << c["glitches"].size() << " (" << fmt(gmax, 0) << ") | " << fmt(get(c, "crlb_rms_mm"), 3) << " | "
      << fmt(get(c, "pcrlb_rms_mm"), 3) << " |\n";
  }
  o << "\n| case | method | rms mm | rms / pcrlb | nees | nees after windows | peak mm | diverged | longest excursion s | gated % | reacquired |\n"
    << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& c : j["cases"]) {
    for (const char* m : kMethods) {
      const json& r = c["methods"][m];
      o << "| " << c["name"].get<std::string>() << " | " << m << " | " << fmt(get(r, "rms_mm"), 2) << " | "
        << fmt(get(r, "rms_over_pcrlb"), 2) << " | " << fmt(get(r, "nees_mean"), 1) << " | "
        << fmt(get(r, "nees_mean_after_windows"), 1) << " | " << fmt(get(r, "peak_error_mm"), 1) << " | "
        << (r["diverged"].get<bool>() ? "**yes**" : "no") << " | " << fmt(get(r, "longest_excursion_s"), 3)
        << (r["recovered"].get<bool>() ? "" : " (open at end)") << " | " << fmt(100.0 * get(r, "gated_fraction"), 1)
        << " | " << r["reacquired"].get<uint64_t>() << " |\n";
    }
  }
  o << "\n| target | measured | |\n| --- | --- | --- |\n";
  for (const auto& t : j["targets"]) {
    o << "| " << t["target"].get<std::string>() << " | " << t["measured_text"].get<std::string>() << " | "
      << (t["met"].get<bool>() ? "met" : "**missed**") << " |\n";
  }
  return o.str();
}

json targets(const json& cases) {
  json out = json::array();
  double worst_nees = -1, worst_ratio = -1, worst_pcrlb = -1;
  std::string wn, wr, wp;
  int diverged = 0, runs = 0, nees_bad = 0, ratio_bad = 0, pcrlb_bad = 0;
  std::string diverged_list;
  for (const auto& c : cases) {
    const std::string name = c["name"];
    for (const char* m : kMethods) {
      const json& r = c["methods"][m];
      ++runs;
      const double v = get(r, "nees_mean_after_windows");
      const double vv = std::isfinite(v) ? v : INFINITY;
      if (vv > worst_nees) {
        worst_nees = vv;
        wn = name + " " + m;
      }
      nees_bad += vv > kNeesTarget ? 1 : 0;
      if (r["diverged"].get<bool>()) {
        ++diverged;
        if (diverged <= 6) diverged_list += (diverged > 1 ? ", " : "") + name + " " + m;
      }
    }
    const double ratio = get(c["methods"]["comocap"], "rms_mm") / get(c["methods"]["env-only"], "rms_mm");
    const double rr = std::isfinite(ratio) ? ratio : INFINITY;
    if (rr > worst_ratio) {
      worst_ratio = rr;
      wr = name;
    }
    ratio_bad += rr > 1.0 ? 1 : 0;
    const double p = get(c["methods"]["comocap"], "rms_over_pcrlb");
    const double pp = std::isfinite(p) ? p : INFINITY;
    if (pp > worst_pcrlb) {
      worst_pcrlb = pp;
      wp = name;
    }
    pcrlb_bad += pp > kPcrlbTarget ? 1 : 0;
  }
  const int ncases = static_cast<int>(cases.size());
  char b[512];
  std::snprintf(b, sizeof b, "worst %s (%s); above 20 in %d of %d runs", fmt(worst_nees, 1).c_str(), wn.c_str(), nees_bad, runs);
  out.push_back({{"target", "no method diverges: NEES mean after recovery windows <= 20 (every case and method)"},
                 {"measured", num(worst_nees)}, {"worst", wn}, {"failing", nees_bad}, {"of", runs},
                 {"met", nees_bad == 0}, {"measured_text", b}});
  std::snprintf(b, sizeof b, "%d of %d runs diverged%s%s%s", diverged, runs, diverged ? " (" : "",
                diverged_list.c_str(), diverged > 6 ? ", ...)" : (diverged ? ")" : ""));
  out.push_back({{"target", "no method diverges: no excursion above 10 x PCRLB lasting more than 0.5 s"},
                 {"measured", diverged}, {"failing", diverged}, {"of", runs}, {"met", diverged == 0},
                 {"measured_text", b}});
  std::snprintf(b, sizeof b, "worst %s x (%s); above 1 in %d of %d cases", fmt(worst_ratio, 2).c_str(), wr.c_str(), ratio_bad, ncases);
  out.push_back({{"target", "comocap rms <= env-only rms on every case"}, {"measured", num(worst_ratio)},
                 {"worst", wr}, {"failing", ratio_bad}, {"of", ncases}, {"met", ratio_bad == 0}, {"measured_text", b}});
  std::snprintf(b, sizeof b, "worst %s x (%s); above 2 in %d of %d cases", fmt(worst_pcrlb, 2).c_str(), wp.c_str(), pcrlb_bad, ncases);
  out.push_back({{"target", "comocap rms <= 2 x posterior CRLB on every case"}, {"measured", num(worst_pcrlb)},
                 {"worst", wp}, {"failing", pcrlb_bad}, {"of", ncases}, {"met", pcrlb_bad == 0}, {"measured_text", b}});
  return out;
}

struct MotionCase {
  std::string name, source;
  sim::MotionSet clean;  // at its own rate (120 Hz)
};

int run_stress(const StressArgs& a) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (a.seeds < 1 || a.seeds > 100) return fail({COMOCAP_ERROR_INVALID_ARGUMENT, "--seeds must lie in [1, 100]"});
  sim::Layout layout;
  if (Status s = sim::make_layout(a.env, &layout); !s) return fail(s);
  const std::string placement_path =
      a.placement.empty() ? std::string(COMOCAP_SOURCE_DIR "/tools/comocap/data/upper_body_8.json") : a.placement;
  sim::Placement placement;
  if (Status s = sim::load_placement_json(placement_path, &placement); !s) return fail(s);

  std::vector<MotionCase> motions;
  {
    MotionCase c;
    c.name = "cmu-handshake";
    c.source = "samples/data/mocap/cmu/18_01.bvh + 19_01.bvh, right wrists aligned to 0.12 m";
    if (Status s = comocap::lab::cmu_handshake_motion(COMOCAP_SOURCE_DIR "/samples/data/mocap/cmu", placement, 0.12, &c.clean); !s) return fail(s);
    motions.push_back(std::move(c));
  }
  struct WalkerSpec {
    int users;
    double seconds;
  };
  const std::vector<WalkerSpec> walkers = a.quick ? std::vector<WalkerSpec>{{2, 3.0}}
                                                  : std::vector<WalkerSpec>{{2, 10.0}, {3, 8.0}};
  for (const auto& w : walkers) {
    MotionCase c;
    c.name = "walkers" + std::to_string(w.users) + "-fast-arms";
    c.source = "synthetic walkers, arm-swing bursts";
    walkers_motion(w.users, w.seconds, &c.clean);
    motions.push_back(std::move(c));
  }

  sim::ScenarioOptions so;
  so.rate_hz = kRateHz;
  so.noise_sigma_m = a.noise_mm / 1000.0;
  if (Status s = so.validate(); !s) return fail(s);

  const filter::TrackerConfig defaults;
  json j;
  j["env_layout"] = a.env;
  j["noise_mm"] = a.noise_mm;
  j["rate_hz"] = kRateHz;
  j["truth_rate_hz"] = kTruthRateHz;
  j["timing"] = "all-pairs";
  j["placement"] = a.placement.empty() ? std::string("tools/comocap/data/upper_body_8.json") : a.placement;
  j["transceivers_per_user"] = placement.sites.size();
  j["quick"] = a.quick;
  j["process_noise_q"] = defaults.process_noise_q;
  j["settle_s"] = kSettleS;
  j["recovery_window_s"] = kRecoveryWindowS;
  j["divergence"] = {{"multiple_of_pcrlb", kDivergeMultiple}, {"min_duration_s", kDivergeMinS}};
  j["glitch_design"] = {{"magnitude_m", {kGlitchMinM, kGlitchMaxM}}, {"knots", {1, kGlitchMaxKnots}},
                        {"one_per_scored_s", kGlitchSpacingS}};
  j["walker_design"] = {{"hand_peak_speed_mps", kDesignPeakSpeed},
                        {"hand_peak_accel_mps2", kWristArmM * kTheta0 * kSwingW * kSwingW},
                        {"swing_rad_s", kSwingW}, {"swing_amplitude_rad", kTheta0}, {"shoulder_to_wrist_m", kWristArmM},
                        {"walk_speed_mps", kWalkSpeed},
                        {"burst", {{"first_s", kBurstStartS}, {"period_s", kBurstPeriodS}, {"length_s", kBurstLenS},
                                   {"ramp_s", kBurstRampS}, {"user_shift_s", kUserBurstShiftS}}}};
  j["initialisation"] = "multilateration by the tracker (every transceiver hears the four room transceivers)";
  j["definitions"] = {
      {"rms_mm", "RMS over scored transceiver-frames (t >= settle_s) of the position error"},
      {"frame_error", "per frame: RMS over the body transceivers of the position error (mm)"},
      {"peak_error_mm", "largest frame error over the scored frames"},
      {"pcrlb_rms_mm", "posterior CRLB of the tracker's PV model (default q, initial sigmas) at the glitched truth, RMS over scored frames"},
      {"excursion", "a maximal run of scored frames whose frame error exceeds multiple_of_pcrlb x that frame's PCRLB"},
      {"diverged", "some excursion lasts longer than min_duration_s"},
      {"recovery_s", "the longest excursion's duration (0: none); null when an excursion is still open at the end"},
      {"nees_mean", "mean over scored transceiver-frames of e^T P^-1 e (3 dof: 3 when consistent)"},
      {"nees_mean_after_windows", "nees_mean without the frames in [onset, onset + recovery_window_s) of every glitch onset (the last clean capture frame before the jump) and every excursion onset of that method"}};

  json cases = json::array();
  double tracker_seconds = 0, bounds_seconds = 0;
  for (size_t mi = 0; mi < motions.size(); ++mi) {
    const MotionCase& mc = motions[mi];
    const Peaks peaks = hand_peaks(mc.clean);
    for (int si = 0; si < (a.quick ? 1 : a.seeds); ++si) {
      const uint64_t seed = a.first_seed + static_cast<uint64_t>(si);
      sim::MotionSet knots = resample(mc.clean, kTruthRateHz);
      const sim::MotionSet clean_knots = a.truth_trace ? knots : sim::MotionSet();
      const std::vector<Glitch> glitches = add_glitches(&knots, seed, mi);
      json c;
      c["name"] = mc.name + "/s" + std::to_string(seed);
      c["motion"] = mc.name;
      c["source"] = mc.source;
      c["seed"] = seed;
      c["users"] = knots.users.size();
      c["duration_s"] = knots.duration();
      c["hand_peak_speed_mps"] = peaks.speed;
      c["hand_peak_speed_at"] = peaks.speed_at;
      c["hand_peak_accel_mps2"] = peaks.accel;
      c["hand_peak_accel_at"] = peaks.accel_at;
      c["hand_peaks_note"] = "wrists of every user, central differences on the motion before the 30 Hz capture (120 Hz)";
      c["truth_hand_peak_speed_mps"] = truth_hand_speed(knots);
      json jg = json::array();
      for (const Glitch& g : glitches) {
        const auto& mu = knots.users[static_cast<size_t>(g.user)];
        jg.push_back({{"user", mu.name}, {"point", mu.points[static_cast<size_t>(g.point)]},
                      {"user_index", g.user}, {"point_index", g.point},
                      {"onset_s", g.onset_s}, {"first_frame_s", g.first_s}, {"back_s", g.end_s},
                      {"first_knot", g.first_knot}, {"knots", g.knots},
                      {"magnitude_m", g.offset.norm()}, {"offset_m", {g.offset.x(), g.offset.y(), g.offset.z()}}});
      }
      c["glitches"] = jg;

      sim::ScenarioOptions o = so;
      o.seed = seed;
      std::unique_ptr<sim::Scenario> sc;
      if (Status s = sim::Scenario::create(knots, layout, o, &sc); !s) return fail(s);
      c["frames"] = sc->cycles();
      const size_t nb = sc->body_ids().size(), ne = layout.transceivers.size();
      const size_t ranges_per_cycle = nb * ne + nb * (nb - 1) / 2;
      c["ranges_per_cycle"] = ranges_per_cycle;

      const auto b0 = std::chrono::steady_clock::now();
      BoundSeries bounds;
      run_bounds(sc.get(), a.truth_trace, &bounds);
      bounds_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
      c["crlb_rms_mm"] = num(bounds.crlb_mm);
      c["crlb_null_modes"] = bounds.null_modes;
      c["pcrlb_rms_mm"] = num(bounds.pcrlb_rms_mm);

      json jm = json::object();
      for (const char* name : kMethods) {
        filter::Method m;
        filter::method_from_name(name, &m);
        MethodRun r;
        if (Status s = run_method(sc.get(), m, &r); !s) return fail(s);
        tracker_seconds += r.seconds;
        jm[name] = score(r, bounds, glitches, ranges_per_cycle);
      }
      c["methods"] = jm;
      if (a.truth_trace) {
        json names = json::array();
        for (const auto& mu : knots.users) for (const auto& p : mu.points) names.push_back(mu.name + "/" + p);
        c["truth_trace"] = {{"points", names}, {"rate_hz", kRateHz}, {"positions_m", bounds.truth}};
        json kt = json::array(), kp = json::array();
        for (size_t i = 0; i < clean_knots.times.size(); ++i) {
          kt.push_back(clean_knots.times[i]);
          json row = json::array();
          for (const auto& mu : clean_knots.users) {
            const size_t np = mu.points.size();
            for (size_t k = 0; k < np; ++k) {
              const Vec3& x = mu.point_samples[i * np + k];
              row.insert(row.end(), {x.x(), x.y(), x.z()});
            }
          }
          kp.push_back(row);
        }
        c["clean_knots"] = {{"t_s", kt}, {"positions_m", kp}};
      }
      cases.push_back(std::move(c));
    }
  }
  j["cases"] = cases;
  j["targets"] = targets(cases);
  j["tracker_seconds"] = tracker_seconds;
  j["bounds_seconds"] = bounds_seconds;
  j["wall_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  if (Status s = comocap::tool::write_results(a.json_path, j.dump(1) + "\n", a.markdown_path,
                                              a.markdown_path.empty() ? std::string() : markdown(j));
      !s) {
    return fail(s);
  }

  std::printf("bench stress: %s, sigma %.1f mm, %.0f Hz all pairs, truth at %.0f Hz upsampled, %zu transceivers per person%s\n",
              a.env.c_str(), a.noise_mm, kRateHz, kTruthRateHz, placement.sites.size(), a.quick ? " (quick)" : "");
  std::printf("%-24s %5s %5s %6s %5s %8s %8s\n", "case", "users", "s", "hand", "hand", "glitches", "pcrlb");
  std::printf("%-24s %5s %5s %6s %5s %8s %8s\n", "", "", "", "m/s", "m/s2", "", "mm");
  for (const auto& c : cases) {
    std::printf("%-24s %5d %5.2f %6.2f %5.0f %8zu %8.3f\n", c["name"].get<std::string>().c_str(), c["users"].get<int>(),
                get(c, "duration_s"), get(c, "hand_peak_speed_mps"), get(c, "hand_peak_accel_mps2"),
                c["glitches"].size(), get(c, "pcrlb_rms_mm"));
  }
  std::printf("\n%-24s %-11s %9s %7s %9s %9s %9s %4s %9s\n", "case", "method", "rms_mm", "/pcrlb", "nees", "nees_aw",
              "peak_mm", "div", "longest_s");
  for (const auto& c : cases) {
    for (const char* m : kMethods) {
      const json& r = c["methods"][m];
      std::printf("%-24s %-11s %9.2f %7.2f %9.1f %9.1f %9.1f %4s %9.3f%s\n", c["name"].get<std::string>().c_str(), m,
                  get(r, "rms_mm"), get(r, "rms_over_pcrlb"), get(r, "nees_mean"), get(r, "nees_mean_after_windows"),
                  get(r, "peak_error_mm"), r["diverged"].get<bool>() ? "yes" : "no", get(r, "longest_excursion_s"),
                  r["recovered"].get<bool>() ? "" : " open");
    }
  }
  std::printf("\nnees_aw: after recovery windows (0.5 s after each glitch and excursion onset); div: an excursion above\n"
              "10 x PCRLB for more than 0.5 s; longest_s: the longest such excursion (open: not back at the end).\n\n");
  for (const auto& t : j["targets"]) {
    std::printf("target: %-86s %s: %s\n", t["target"].get<std::string>().c_str(), t["met"].get<bool>() ? "met" : "MISSED",
                t["measured_text"].get<std::string>().c_str());
  }
  std::printf("%.1f s wall (trackers %.1f s, bounds %.1f s)\n", j["wall_seconds"].get<double>(), tracker_seconds, bounds_seconds);
  return kExitOk;
}

const comocap::tool::Register kBenchStress(
    "bench", "stress", "every method on fast, glitchy, 30 Hz upper-body motion, against the bounds",
    [](CLI::App& sub) {
      auto a = std::make_shared<StressArgs>();
      sub.add_option("--json", a->json_path, "write the results here")->required();
      sub.add_option("--markdown", a->markdown_path, "write the docs tables (Markdown, from the JSON) here");
      sub.add_flag("--quick", a->quick, "one seed, the CMU pair and one 3 s two-walker case");
      sub.add_option("--seeds", a->seeds, "seeds per motion (from --first-seed)");
      sub.add_option("--first-seed", a->first_seed, "the first seed");
      sub.add_option("--env", a->env, "room4, room8 or a JSON layout file (four or more room transceivers: the tracker multilaterates its start)");
      sub.add_option("--noise-mm", a->noise_mm, "range noise sigma (mm)");
      sub.add_option("--placement", a->placement, "JSON placement for the CMU pair (default: 8 upper-body sites)");
      sub.add_flag("--truth-trace", a->truth_trace, "add every case's truth per frame and its clean capture frames to the JSON");
      return std::function<int()>([a] { return run_stress(*a); });
    });

}  // namespace
