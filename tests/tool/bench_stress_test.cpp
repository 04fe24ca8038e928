// `comocap bench stress`: a --quick run's JSON carries the fields docs/stress.md promises, and the
// stress set is what it says it is, checked on the truth the scenario produced (--truth-trace):
// linear between 30 Hz capture frames, glitches of the designed size exactly where the JSON lists
// them and nowhere else, synthetic hands at the designed peak speed and acceleration. The scores
// are consistent with their definitions and the targets with the scores; the run is deterministic.
// No target of the filter is asserted here: the command reports them, met or missed.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "common/run_tool.hpp"
#include "common/tool_json.hpp"

namespace {

using comocap::testing::run_tool;
using comocap::testing::ToolRun;
using nlohmann::json;

const char* kMethods[] = {"comocap", "ms-comocap", "env-only", "joint"};

json run_json(const std::string& args, const std::string& tag) {
  return comocap::testing::run_tool_json("bench stress " + args, "bench_stress_" + tag);
}

// One --quick --truth-trace run for the tests of this file.
struct StressQuick {
  static constexpr const char* kArgs = "bench stress --quick --truth-trace";
  static constexpr const char* kTag = "bench_stress_quick";
};
using BenchStress = comocap::testing::SharedToolJson<StressQuick>;

std::array<double, 3> at(const json& row, size_t point) {
  return {row[3 * point].get<double>(), row[3 * point + 1].get<double>(), row[3 * point + 2].get<double>()};
}
double dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

TEST_F(BenchStress, JsonHasEveryCaseMethodAndField) {
  EXPECT_EQ(j()["rate_hz"].get<double>(), 120.0);
  EXPECT_EQ(j()["truth_rate_hz"].get<double>(), 30.0);
  EXPECT_EQ(j()["transceivers_per_user"].get<int>(), 8);
  ASSERT_GE(j()["cases"].size(), 2u);
  std::set<std::string> names, motions;
  for (const auto& c : j()["cases"]) {
    names.insert(c["name"].get<std::string>());
    motions.insert(c["motion"].get<std::string>());
    EXPECT_GE(c["users"].get<int>(), 2) << c["name"];
    EXPECT_GT(c["pcrlb_rms_mm"].get<double>(), 0.0);
    EXPECT_GT(c["crlb_rms_mm"].get<double>(), 0.0);
    const int nb = 8 * c["users"].get<int>();
    EXPECT_EQ(c["ranges_per_cycle"].get<int>(), nb * 4 + nb * (nb - 1) / 2);  // room4, all pairs
    for (const char* m : kMethods) {
      ASSERT_TRUE(c["methods"].contains(m)) << c["name"] << " " << m;
      const json& r = c["methods"][m];
      for (const char* key : {"rms_mm", "rms_over_pcrlb", "nees_mean", "nees_mean_after_windows", "peak_error_mm",
                              "diverged", "longest_excursion_s", "recovered", "recovery_s", "excursions",
                              "frames_scored", "frames_after_windows"}) {
        EXPECT_TRUE(r.contains(key)) << c["name"] << " " << m << " " << key;
      }
      const double rms = r["rms_mm"].get<double>();
      EXPECT_GT(rms, 0.0);
      EXPECT_NEAR(r["rms_over_pcrlb"].get<double>(), rms / c["pcrlb_rms_mm"].get<double>(), 1e-9 * rms);
      EXPECT_GE(r["peak_error_mm"].get<double>(), rms) << "a peak frame RMS is never below the run's RMS";
      EXPECT_GT(r["nees_mean"].get<double>(), 0.0);
      // 120 Hz from 0.5 s: the scored frames; the recovery windows of the glitches take some away.
      EXPECT_EQ(r["frames_scored"].get<int>(), c["frames"].get<int>() - 60);
      EXPECT_LT(r["frames_after_windows"].get<int>(), r["frames_scored"].get<int>());
      // Divergence and recovery follow from the excursions (docs/stress.md).
      double longest = 0;
      bool open = false, diverged = false;
      for (const auto& x : r["excursions"]) {
        longest = std::max(longest, x["duration_s"].get<double>());
        open = open || x["open_at_end"].get<bool>();
        diverged = diverged || x["duration_s"].get<double>() > 0.5 + 1e-9;
      }
      EXPECT_DOUBLE_EQ(r["longest_excursion_s"].get<double>(), longest);
      EXPECT_EQ(r["recovered"].get<bool>(), !open);
      EXPECT_EQ(r["diverged"].get<bool>(), diverged);
    }
  }
  EXPECT_EQ(names.size(), j()["cases"].size()) << "case names are unique";
  EXPECT_TRUE(motions.count("cmu-handshake"));
  EXPECT_TRUE(motions.count("walkers2-fast-arms"));
}

TEST_F(BenchStress, TruthIsLinearBetween30HzCaptureFrames) {
  for (const auto& c : j()["cases"]) {
    const auto& pos = c["truth_trace"]["positions_m"];
    const size_t points = c["truth_trace"]["points"].size();
    ASSERT_EQ(static_cast<int>(pos.size()), c["frames"].get<int>());
    ASSERT_EQ(points, 8u * c["users"].get<size_t>());
    long knots = 0, bent_knots = 0;
    for (size_t k = 1; k + 1 < pos.size(); ++k) {
      double second = 0;  // the largest second difference over every coordinate of the frame
      for (size_t i = 0; i < 3 * points; ++i) {
        second = std::max(second, std::fabs(pos[k + 1][i].get<double>() - 2 * pos[k][i].get<double>() +
                                            pos[k - 1][i].get<double>()));
      }
      if (k % 4 != 0) {
        EXPECT_LT(second, 1e-9) << c["name"] << " frame " << k << ": not on the line between two 30 Hz frames";
      } else {
        ++knots;
        bent_knots += second > 1e-6 ? 1 : 0;
      }
    }
    // The truth bends at the 30 Hz frames (it is not itself a 120 Hz capture).
    EXPECT_GT(bent_knots, knots * 9 / 10) << c["name"];
  }
}

TEST_F(BenchStress, GlitchesAreWhereTheJsonSaysAndOfTheDesignedSize) {
  for (const auto& c : j()["cases"]) {
    const auto& glitches = c["glitches"];
    // One per so many seconds of scored time.
    const double spacing = j()["glitch_design"]["one_per_scored_s"].get<double>();
    EXPECT_EQ(static_cast<int>(glitches.size()),
              std::max(1, static_cast<int>(std::floor((c["duration_s"].get<double>() - 0.5) / spacing))))
        << c["name"];
    const auto& pos = c["truth_trace"]["positions_m"];
    const auto& clean = c["clean_knots"]["positions_m"];
    const size_t points = c["truth_trace"]["points"].size();
    ASSERT_EQ(4 * (clean.size() - 1) + 1, pos.size());
    std::vector<std::vector<double>> expect_jump(clean.size(), std::vector<double>(points, 0.0));
    for (const auto& g : glitches) {
      const double mag = g["magnitude_m"].get<double>();
      EXPECT_GE(mag, 0.02);
      EXPECT_LE(mag, 0.05);
      EXPECT_GE(g["knots"].get<int>(), 1);
      EXPECT_LE(g["knots"].get<int>(), 3);
      EXPECT_GE(g["onset_s"].get<double>(), 0.5 - 1e-9) << "glitches fall in the scored time";
      const size_t p = 8 * g["user_index"].get<size_t>() + g["point_index"].get<size_t>();
      for (int m = g["first_knot"].get<int>(); m < g["first_knot"].get<int>() + g["knots"].get<int>(); ++m) {
        expect_jump[static_cast<size_t>(m)][p] = mag;
      }
    }
    // At every capture frame, every transceiver's truth is the clean capture moved by its glitch.
    for (size_t m = 0; m < clean.size(); ++m) {
      for (size_t p = 0; p < points; ++p) {
        EXPECT_NEAR(dist(at(pos[4 * m], p), at(clean[m], p)), expect_jump[m][p], 1e-9)
            << c["name"] << " capture frame " << m << " point " << p;
      }
    }
  }
}

TEST_F(BenchStress, SyntheticHandsPeakAtTheDesignedSpeedAndAcceleration) {
  const double design_v = j()["walker_design"]["hand_peak_speed_mps"].get<double>();
  const double design_a = j()["walker_design"]["hand_peak_accel_mps2"].get<double>();
  EXPECT_NEAR(design_v, 5.0, 1e-9);
  EXPECT_NEAR(design_a, 100.0, 1e-6);
  for (const auto& c : j()["cases"]) {
    const double v = c["hand_peak_speed_mps"].get<double>(), a = c["hand_peak_accel_mps2"].get<double>();
    if (c["motion"] == "cmu-handshake") {
      // Walking and shaking hands: a hand moves, slower than the synthetic bursts.
      EXPECT_GT(v, 0.5);
      EXPECT_LT(v, design_v);
      continue;
    }
    // Measured on the 120 Hz motion: within 10 % of the design (the walk adds its own speed).
    EXPECT_NEAR(v, design_v, 0.1 * design_v) << c["name"];
    EXPECT_NEAR(a, design_a, 0.1 * design_a) << c["name"];
    // The same from the clean 30 Hz capture frames in the JSON (finite differences, which
    // underestimate a 20 rad/s swing's peak by sin(wh/2)/(wh/2) = 2 % in speed).
    const auto& clean = c["clean_knots"]["positions_m"];
    const auto& t = c["clean_knots"]["t_s"];
    double vmax = 0;
    for (size_t m = 0; m + 1 < clean.size(); ++m) {
      for (size_t u = 0; u < c["users"].get<size_t>(); ++u) {
        for (size_t hand : {6u, 7u}) {  // left_wrist, right_wrist
          const size_t p = 8 * u + hand;
          vmax = std::max(vmax, dist(at(clean[m + 1], p), at(clean[m], p)) / (t[m + 1].get<double>() - t[m].get<double>()));
        }
      }
    }
    EXPECT_GT(vmax, 0.95 * v) << c["name"];
    EXPECT_LT(vmax, 1.01 * v) << c["name"];
  }
}

TEST_F(BenchStress, TargetsFollowFromTheScores) {
  const auto& t = j()["targets"];
  ASSERT_EQ(t.size(), 4u);
  double worst_nees = 0, worst_ratio = 0, worst_pcrlb = 0;
  int diverged = 0;
  for (const auto& c : j()["cases"]) {
    for (const char* m : kMethods) {
      const json& r = c["methods"][m];
      worst_nees = std::max(worst_nees, r["nees_mean_after_windows"].is_number()
                                            ? r["nees_mean_after_windows"].get<double>() : INFINITY);
      diverged += r["diverged"].get<bool>() ? 1 : 0;
    }
    worst_ratio = std::max(worst_ratio, c["methods"]["comocap"]["rms_mm"].get<double>() /
                                            c["methods"]["env-only"]["rms_mm"].get<double>());
    worst_pcrlb = std::max(worst_pcrlb, c["methods"]["comocap"]["rms_over_pcrlb"].get<double>());
  }
  EXPECT_EQ(t[0]["met"].get<bool>(), worst_nees <= 20.0);
  if (std::isfinite(worst_nees)) {
    EXPECT_NEAR(t[0]["measured"].get<double>(), worst_nees, 1e-9 * worst_nees);
  }
  EXPECT_EQ(t[1]["measured"].get<int>(), diverged);
  EXPECT_EQ(t[1]["met"].get<bool>(), diverged == 0);
  EXPECT_NEAR(t[2]["measured"].get<double>(), worst_ratio, 1e-9 * worst_ratio);
  EXPECT_EQ(t[2]["met"].get<bool>(), worst_ratio <= 1.0);
  EXPECT_NEAR(t[3]["measured"].get<double>(), worst_pcrlb, 1e-9 * worst_pcrlb);
  EXPECT_EQ(t[3]["met"].get<bool>(), worst_pcrlb <= 2.0);
}

TEST_F(BenchStress, SameSeedGivesTheSameFiguresAndAnotherSeedOthers) {
  json again = run_json("--quick", "again");
  json other = run_json("--quick --first-seed 7", "other");
  ASSERT_FALSE(again.is_discarded());
  ASSERT_FALSE(other.is_discarded());
  ASSERT_EQ(again["cases"].size(), j()["cases"].size());
  for (size_t i = 0; i < again["cases"].size(); ++i) {
    json a = again["cases"][i], b = j()["cases"][i], o = other["cases"][i];
    b.erase("truth_trace");
    b.erase("clean_knots");
    for (json* x : {&a, &b, &o}) {
      for (const char* m : kMethods) (*x)["methods"][m].erase("tracker_seconds");
    }
    EXPECT_EQ(a, b) << a["name"];
    EXPECT_NE(o["glitches"], b["glitches"]) << "the seed draws the glitches";
    EXPECT_NE(o["methods"]["comocap"]["rms_mm"], b["methods"]["comocap"]["rms_mm"]) << "and the range noise";
  }
}

TEST_F(BenchStress, BadSeedCountIsRefused) {
  const ToolRun r = run_tool("bench stress --seeds 0 --json " + ::testing::TempDir() + "/comocap_stress_bad.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--seeds"), std::string::npos) << r.err;
}

}  // namespace
