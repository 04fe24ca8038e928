// The bench commands' tests: run a command that writes --json, parse what it wrote, and share one
// such run among the tests of a file.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "common/run_tool.hpp"

namespace comocap::testing {

// Runs `comocap ARGS --json <temp>/comocap_TAG_<pid>.json` (expecting exit 0) and parses that
// file; a discarded value when it is not JSON. The process id keeps the files of the tests CTest
// runs in parallel (one process per test) apart.
inline nlohmann::json run_tool_json(const std::string& args, const std::string& tag) {
  const std::string out =
      ::testing::TempDir() + "/comocap_" + tag + "_" + std::to_string(static_cast<long>(::getpid())) + ".json";
  const ToolRun r = run_tool(args + " --json " + out);
  EXPECT_EQ(r.code, 0) << r.err;
  std::ifstream in(out);
  return nlohmann::json::parse(in, nullptr, false);
}

// A fixture whose tests share one run's JSON, made by the first test of the file (one process):
// Suite has `static constexpr const char* kArgs` (the command and its options) and `kTag`.
template <class Suite>
class SharedToolJson : public ::testing::Test {
 protected:
  static void TearDownTestSuite() {
    delete run_;
    run_ = nullptr;
  }
  void SetUp() override {
    if (!tool_built()) GTEST_SKIP() << "build the comocap_tool target first";
    if (run_ == nullptr) run_ = new nlohmann::json(run_tool_json(Suite::kArgs, Suite::kTag));
    ASSERT_FALSE(run_->is_discarded());
  }
  static const nlohmann::json& j() { return *run_; }
  static inline nlohmann::json* run_ = nullptr;
};

}  // namespace comocap::testing
