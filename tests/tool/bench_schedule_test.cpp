// `comocap bench schedule`: a quick run writes every figure it prints to its JSON file, and an
// unwritable output is refused up front with exit code 2 and a message naming the path.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

namespace {

const std::string kTool = COMOCAP_BINARY_DIR "/bin/comocap";

struct ToolRun {
  int code;
  std::string err;
};

ToolRun run(const std::string& args) {
  const std::string err_path = ::testing::TempDir() + "/comocap_bench_schedule_err_" +
                               ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".txt";
  const std::string cmd = kTool + " " + args + " > /dev/null 2> " + err_path;
  const int status = std::system(cmd.c_str());
  std::ifstream in(err_path);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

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
