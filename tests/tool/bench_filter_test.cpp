// `comocap bench filter`: the JSON carries the fields its documentation promises, the properties
// that do not depend on the machine's speed hold (the accuracy kept, worker threads giving the
// same result as one), and a bad part name is refused. Speed itself is printed, never asserted.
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

TEST_F(BenchFilter, PaperWorkloadHasEveryFieldAndKeepsAccuracy) {
  const nlohmann::json j = run_json("--only paper");  // the whole 2.5 s: errors are scored after 0.5 s
  ASSERT_FALSE(j.is_discarded());
  EXPECT_GE(j["cores"].get<int>(), 1);
  std::set<std::string> methods;
  double joint_rms = NAN, comocap_rms = NAN;
  for (const auto& w : j["workloads"]) {
    for (const char* key : {"name", "method", "users", "measurements_per_s", "cycle_us_median",
                            "dense_cycle_us_median", "speedup_vs_dense", "realtime_factor", "rms_mm_vs_joint"}) {
      EXPECT_TRUE(w.contains(key)) << key;
    }
    EXPECT_EQ(w["name"], "paper");
    EXPECT_EQ(w["users"].get<int>(), 2);
    EXPECT_NEAR(w["measurements_per_s"].get<double>(), 429 * 120, 1.0);  // all 429 pairs per cycle
    EXPECT_GT(w["cycle_us_median"].get<double>(), 0.0);
    EXPECT_GT(w["dense_cycle_us_median"].get<double>(), 0.0);
    const std::string m = w["method"];
    methods.insert(m);
    if (m == "joint") {
      joint_rms = w["rms_mm"].get<double>();
      EXPECT_DOUBLE_EQ(w["rms_mm_vs_joint"].get<double>(), 0.0);
    }
    if (m == "comocap") comocap_rms = w["rms_mm"].get<double>();
  }
  EXPECT_EQ(methods, (std::set<std::string>{"comocap", "ms-comocap", "env-only", "joint"}));
  // The accuracy target: the decoupled comocap within 5 % of joint (deterministic for the seeds).
  EXPECT_LT(comocap_rms, 1.05 * joint_rms);
  // ms-comocap's error falls as it keeps more of the ranges, to comocap's at all of them.
  const auto& sweep = j["selection_fraction"];
  ASSERT_GE(sweep.size(), 2u);
  for (size_t i = 1; i < sweep.size(); ++i) {
    EXPECT_LE(sweep[i]["rms_mm"].get<double>(), sweep[i - 1]["rms_mm"].get<double>() * 1.001);
  }
  EXPECT_NEAR(sweep.back()["rms_mm"].get<double>(), comocap_rms, 1e-9);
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
