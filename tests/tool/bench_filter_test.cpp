// `comocap bench filter`: the JSON carries the fields its documentation promises, the properties
// that do not depend on the machine's speed hold (each dense baseline gives the tracker's
// estimates, the accuracy kept, worker threads giving the same result as one), and a bad part
// name is refused. Speed itself is printed, never asserted.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>

#include "common/run_tool.hpp"

namespace {

using comocap::testing::run_tool;
using comocap::testing::ToolRun;

class BenchFilter : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!comocap::testing::tool_built()) GTEST_SKIP() << "build the comocap_tool target first";
  }
  nlohmann::json run_json(const std::string& args) {
    const std::string out = comocap::testing::test_dir() + ".json";
    const ToolRun r = run_tool("bench filter " + args + " --json " + out);
    EXPECT_EQ(r.code, 0) << r.err;
    std::ifstream in(out);
    return nlohmann::json::parse(in, nullptr, false);
  }
};

// Every row's dense baseline (the same structure and method, dense_baseline.hpp) must give the
// tracker's estimates: positions within 1 nm at every cycle both ran and the covariance within
// 1e-9 of its largest entry at the last one. Rounding alone leaves about 1e-14 m; a baseline that
// differed in any part of the method (a weight, the selection, a tie taken in another order, the
// reference terms) was off by micrometres to centimetres.
constexpr double kAgreementM = 1e-9, kAgreementRel = 1e-9;

void expect_baseline_agrees(const nlohmann::json& w) {
  const std::string label = w["name"].get<std::string>() + " " + w["method"].get<std::string>() + "/" +
                            w["structure"].get<std::string>();
  ASSERT_TRUE(w.contains("baseline")) << label;
  EXPECT_EQ(w["baseline"]["structure"], w["structure"]) << label;
  EXPECT_FALSE(w["baseline"]["description"].get<std::string>().empty()) << label;
  if (w["diverged"].get<bool>()) {
    // A filter that lost track is not timed against a baseline.
    EXPECT_TRUE(w["speedup_vs_dense"].is_null()) << label;
    return;
  }
  const auto& a = w["agreement"];
  EXPECT_GT(w["dense_cycles_measured"].get<int>(), 0) << label;
  EXPECT_EQ(a["cycles_compared"].get<int>(), w["dense_cycles_measured"].get<int>()) << label;
  ASSERT_TRUE(a["max_position_diff_m"].is_number()) << label;
  ASSERT_TRUE(a["covariance_diff_rel"].is_number()) << label;
  EXPECT_LT(a["max_position_diff_m"].get<double>(), kAgreementM) << label;
  EXPECT_LT(a["covariance_diff_rel"].get<double>(), kAgreementRel) << label;
  EXPECT_GT(w["dense_cycle_us_median"].get<double>(), 0.0) << label;
  EXPECT_NEAR(w["speedup_vs_dense"].get<double>(),
              w["dense_cycle_us_median"].get<double>() / w["cycle_us_median"].get<double>(), 1e-9) << label;
}

TEST_F(BenchFilter, PaperWorkloadHasEveryFieldAndKeepsAccuracy) {
  const nlohmann::json j = run_json("--only paper");  // the whole 2.5 s: errors are scored after 0.5 s
  ASSERT_FALSE(j.is_discarded());
  EXPECT_GE(j["cores"].get<int>(), 1);
  std::set<std::string> variants;
  double joint_rms = NAN, comocap_rms = NAN, comocap_vs_joint = NAN;
  for (const auto& w : j["workloads"]) {
    for (const char* key : {"name", "method", "structure", "users", "measurements_per_s", "cycle_us_median", "baseline",
                            "dense_cycle_us_median", "speedup_vs_dense", "agreement", "realtime_factor", "rms_mm_vs_joint"}) {
      EXPECT_TRUE(w.contains(key)) << key;
    }
    EXPECT_EQ(w["name"], "paper");
    EXPECT_EQ(w["users"].get<int>(), 2);
    EXPECT_NEAR(w["measurements_per_s"].get<double>(), 429 * 120, 1.0);  // all 429 pairs per cycle
    EXPECT_GT(w["cycle_us_median"].get<double>(), 0.0);
    EXPECT_EQ(w["dense_cycles_measured"].get<int>(), 300);  // every cycle of the run
    expect_baseline_agrees(w);
    const std::string m = w["method"], st = w["structure"];
    variants.insert(m + "/" + st);
    if (m == "joint") {
      joint_rms = w["rms_mm"].get<double>();
      EXPECT_DOUBLE_EQ(w["rms_mm_vs_joint"].get<double>(), 0.0);
    }
    if (m == "comocap" && st == "decoupled") {
      comocap_rms = w["rms_mm"].get<double>();
      comocap_vs_joint = w["rms_mm_vs_joint"].get<double>();
    }
  }
  EXPECT_EQ(variants, (std::set<std::string>{"comocap/decoupled", "ms-comocap/decoupled", "env-only/decoupled", "joint/joint",
                                             "comocap/aggregate", "ms-comocap/aggregate"}));
  // The agreement tolerance resolves the structures: decoupled and joint differ by far more.
  EXPECT_GT(comocap_vs_joint * 1e-3, 1e4 * kAgreementM);
  // The accuracy target: the decoupled comocap within 5 % of joint (deterministic for the seeds).
  EXPECT_LT(comocap_rms, 1.05 * joint_rms);
  // Structures are compared with each other only next to both errors.
  ASSERT_FALSE(j["cross_structure"].empty());
  for (const auto& c : j["cross_structure"]) {
    for (const char* key : {"cycle_us_median", "joint_cycle_us_median", "speed_ratio", "rms_mm", "joint_rms_mm", "rms_ratio"}) {
      EXPECT_TRUE(c.contains(key)) << key;
    }
    if (c["method"] == "comocap" && c["structure"] == "decoupled") {
      EXPECT_DOUBLE_EQ(c["rms_mm"].get<double>(), comocap_rms);  // the same cycles: the whole run
      EXPECT_DOUBLE_EQ(c["joint_rms_mm"].get<double>(), joint_rms);
    }
  }
  // ms-comocap's error falls as it keeps more of the ranges, to comocap's at all of them.
  const auto& sweep = j["selection_fraction"];
  ASSERT_GE(sweep.size(), 2u);
  for (size_t i = 1; i < sweep.size(); ++i) {
    EXPECT_LE(sweep[i]["rms_mm"].get<double>(), sweep[i - 1]["rms_mm"].get<double>() * 1.001);
  }
  EXPECT_NEAR(sweep.back()["rms_mm"].get<double>(), comocap_rms, 1e-9);
}

TEST_F(BenchFilter, BaselinesGiveTheTrackersEstimatesOnTheBroadcastRooms) {
  // 8 users (comocap considers 7 references, ms-comocap the 3 nearest) and 16 users, ranges
  // stamped at reception over the cycle: the first few cycles of each.
  for (const char* part : {"room8", "arena16"}) {
    const nlohmann::json j = run_json(std::string("--quick --only ") + part);
    ASSERT_FALSE(j.is_discarded());
    ASSERT_FALSE(j["workloads"].empty());
    int checked = 0;
    for (const auto& w : j["workloads"]) {
      expect_baseline_agrees(w);
      if (!w["diverged"].get<bool>()) ++checked;
    }
    EXPECT_GE(checked, 1) << part;
    if (std::string(part) == "room8") {
      std::set<std::string> agreed;
      for (const auto& w : j["workloads"])
        if (!w["diverged"].get<bool>()) agreed.insert(w["method"].get<std::string>() + "/" + w["structure"].get<std::string>());
      for (const char* v : {"comocap/decoupled", "ms-comocap/decoupled", "env-only/decoupled", "joint/joint"}) {
        EXPECT_EQ(agreed.count(v), 1u) << v;
      }
    }
  }
}

TEST_F(BenchFilter, WorkerThreadsGiveTheOneThreadResult) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "one core: no threaded run";
  const nlohmann::json j = run_json("--quick --only room8 --skip-dense");
  ASSERT_FALSE(j.is_discarded());
  ASSERT_EQ(j["threaded"].size(), 1u);
  EXPECT_TRUE(j["threaded"][0]["identical_to_one_thread"].get<bool>());
  EXPECT_GE(j["threaded"][0]["threads"].get<int>(), 2);
}

TEST_F(BenchFilter, UnknownPartIsRefused) {
  const ToolRun r = run_tool("bench filter --only dance");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("dance"), std::string::npos) << r.err;
}

}  // namespace
