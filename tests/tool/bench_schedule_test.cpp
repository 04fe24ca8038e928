// `comocap bench schedule`: a quick run writes every figure it prints to its JSON file, and an
// unwritable output is refused up front with exit code 2 and a message naming the path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "common/run_tool.hpp"

namespace {

using comocap::testing::kTool;
using comocap::testing::ToolRun;
ToolRun run(const std::string& args) { return comocap::testing::run_tool(args); }

class BenchSchedule : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::ifstream(kTool).good()) GTEST_SKIP() << "build the comocap_tool target first";
  }
};

TEST_F(BenchSchedule, UnwritableJsonIsRefusedBeforeRunning) {
  const ToolRun r = run("bench schedule --quick --json /nonexistent-dir/out.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/nonexistent-dir/out.json"), std::string::npos) << r.err;
}

TEST_F(BenchSchedule, QuickRunWritesEveryPolicyAndBudget) {
  const std::string out = ::testing::TempDir() + "/comocap_bench_schedule.json";
  const ToolRun r = run("bench schedule --quick --json " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["transceivers"].get<int>(), 112);
  ASSERT_EQ(j["results"].size(), 9u);
  std::set<std::pair<double, std::string>> seen;
  for (const auto& row : j["results"]) {
    const std::string policy = row["policy"].get<std::string>();
    seen.insert({row["slots_per_s"].get<double>(), policy});
    const double rms = row["rms_mm_median"].get<double>(), worst = row["worst_transceiver_rms_mm_median"].get<double>();
    EXPECT_TRUE(std::isfinite(rms) && rms > 0.0) << policy;
    EXPECT_GE(worst, rms) << policy;  // the worst transceiver is never better than the mean
    if (policy == "round-robin") {
      EXPECT_TRUE(row["decision_us_median"].is_null());
      EXPECT_DOUBLE_EQ(row["rms_ratio_to_round_robin"].get<double>(), 1.0);
    } else {
      EXPECT_GT(row["decision_us_median"].get<double>(), 0.0) << policy;
    }
  }
  EXPECT_EQ(seen.size(), 9u);
}

}  // namespace
