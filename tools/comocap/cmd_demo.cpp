// `comocap demo`: a two-person synthetic scene tracked with every method, errors printed.
// It uses only the public C API, as an engine would.
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "command.hpp"
#include "comocap/comocap.h"

namespace {

constexpr int kUsers = 2, kPerUser = 13, kAnchors = 4;
constexpr double kRate = 120.0, kSeconds = 2.5, kSigma = 0.002;

// A body of 13 points around a walking centre; user 0 walks +z, user 1 walks -z, they meet.
void body_points(int user, double t, double out[kPerUser][3]) {
  const double dir = user == 0 ? 1.0 : -1.0;
  const double z0 = -1.0 * dir, speed = 0.35 * dir;
  const double cz = z0 + speed * std::min(t, 2.0);
  for (int k = 0; k < kPerUser; ++k) {
    const double a = 2.0 * M_PI * k / kPerUser;
    out[k][0] = 0.2 * std::cos(a) + (user == 0 ? 0.0 : 0.05);
    out[k][1] = 0.1 + 1.6 * k / (kPerUser - 1);
    out[k][2] = cz + 0.12 * std::sin(a) + 0.05 * std::sin(3.0 * t + k);
  }
}

int run_demo() {
  const double anchors[kAnchors][3] = {{-3, 0.2, -3}, {3, 2.5, -3}, {3, 0.2, 3}, {-3, 2.5, 3}};
  std::printf("comocap %s demo: 2 users x %d transceivers, %d anchors, %.0f Hz, sigma %.0f mm\n",
              comocap_get_version_string(), kPerUser, kAnchors, kRate, kSigma * 1000);
  std::printf("%-11s %12s %14s %10s\n", "method", "rms_mm", "rel_rms_mm", "nis_mean");
  for (int method = 0; method < 4; ++method) {
    comocap_rig rig = nullptr;
    comocap_rig_create(&rig);
    for (int u = 0; u < kUsers; ++u) {
      comocap_user_info ui = COMOCAP_USER_INFO_INIT;
      ui.user_id = static_cast<uint32_t>(u + 1);
      comocap_rig_add_user(rig, &ui);
      for (int k = 0; k < kPerUser; ++k) {
        comocap_transceiver_info ti = COMOCAP_TRANSCEIVER_INFO_INIT;
        ti.transceiver_id = static_cast<uint32_t>((u + 1) * 100 + k);
        ti.user_id = ui.user_id;
        comocap_rig_add_transceiver(rig, &ti);
      }
    }
    for (int e = 0; e < kAnchors; ++e) {
      comocap_transceiver_info ti = COMOCAP_TRANSCEIVER_INFO_INIT;
      ti.transceiver_id = static_cast<uint32_t>(1000 + e);
      ti.user_id = COMOCAP_ENVIRONMENT_USER;
      for (int a = 0; a < 3; ++a) ti.position[a] = anchors[e][a];
      comocap_rig_add_transceiver(rig, &ti);
    }
    comocap_tracker_config cfg = COMOCAP_TRACKER_CONFIG_INIT;
    cfg.method = static_cast<comocap_method>(method);
    comocap_tracker tracker = nullptr;
    if (COMOCAP_FAILED(comocap_tracker_create(rig, &cfg, &tracker))) {
      std::fprintf(stderr, "tracker: %s\n", comocap_rig_last_error(rig));
      return comocap::tool::kExitFailure;
    }
    comocap_rig_destroy(rig);
    std::mt19937_64 rng(7);
    std::normal_distribution<double> noise(0.0, kSigma);
    double sq = 0.0, rel_sq = 0.0, nis = 0.0;
    long n = 0, rel_n = 0, steps = 0;
    std::vector<comocap_range_measurement> batch;
    for (int f = 1; f <= static_cast<int>(kSeconds * kRate); ++f) {
      const double t = f / kRate;
      double pts[kUsers][kPerUser][3];
      for (int u = 0; u < kUsers; ++u) body_points(u, t, pts[u]);
      batch.clear();
      auto dist = [](const double* a, const double* b) {
        return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
      };
      for (int u = 0; u < kUsers; ++u) {
        for (int k = 0; k < kPerUser; ++k) {
          const uint32_t id = static_cast<uint32_t>((u + 1) * 100 + k);
          for (int e = 0; e < kAnchors; ++e) {
            comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
            m.time = t, m.from_id = id, m.to_id = static_cast<uint32_t>(1000 + e);
            m.range = dist(pts[u][k], anchors[e]) + noise(rng), m.sigma = kSigma;
            batch.push_back(m);
          }
          for (int v = u; v < kUsers; ++v) {
            for (int j = (v == u ? k + 1 : 0); j < kPerUser; ++j) {
              comocap_range_measurement m = COMOCAP_RANGE_MEASUREMENT_INIT;
              m.time = t, m.from_id = id, m.to_id = static_cast<uint32_t>((v + 1) * 100 + j);
              m.range = dist(pts[u][k], pts[v][j]) + noise(rng), m.sigma = kSigma;
              batch.push_back(m);
            }
          }
        }
      }
      comocap_tracker_push_ranges(tracker, batch.data(), static_cast<uint32_t>(batch.size()));
      comocap_tracker_advance(tracker, t);
      comocap_step_diagnostics d = COMOCAP_STEP_DIAGNOSTICS_INIT;
      comocap_tracker_get_diagnostics(tracker, &d);
      nis += d.nis_mean;
      ++steps;
      if (t < 0.5) continue;  // settling
      for (int u = 0; u < kUsers; ++u) {
        for (int k = 0; k < kPerUser; ++k) {
          comocap_transceiver_state s = COMOCAP_TRANSCEIVER_STATE_INIT;
          if (comocap_tracker_get_state(tracker, static_cast<uint32_t>((u + 1) * 100 + k), &s) != COMOCAP_SUCCESS) continue;
          for (int a = 0; a < 3; ++a) sq += (s.position[a] - pts[u][k][a]) * (s.position[a] - pts[u][k][a]);
          ++n;
        }
      }
      // Relative vector between the two top transceivers (the "hands" of this toy scene).
      comocap_relative_position r = COMOCAP_RELATIVE_POSITION_INIT;
      if (comocap_tracker_get_relative(tracker, 112, 212, &r) == COMOCAP_SUCCESS) {
        for (int a = 0; a < 3; ++a) {
          const double e = r.offset[a] - (pts[1][12][a] - pts[0][12][a]);
          rel_sq += e * e;
        }
        ++rel_n;
      }
    }
    std::printf("%-11s %12.3f %14.3f %10.2f\n", comocap_method_name(cfg.method),
                n ? 1000.0 * std::sqrt(sq / n) : NAN, rel_n ? 1000.0 * std::sqrt(rel_sq / rel_n) : NAN,
                steps ? nis / steps : NAN);
    comocap_tracker_destroy(tracker);
  }
  std::printf("rms_mm: 3-D error over all body transceivers after 0.5 s; rel_rms_mm: error of the\n"
              "vector between the two users' top transceivers. Transceivers start by multilateration.\n");
  return comocap::tool::kExitOk;
}

const comocap::tool::Register kDemo("", "demo", "track a synthetic two-person scene with every method",
                                    [](CLI::App&) { return std::function<int()>(run_demo); });

}  // namespace
