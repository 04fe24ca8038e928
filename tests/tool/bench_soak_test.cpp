// `comocap bench soak` in its short mode: the JSON carries every documented field, nothing is lost
// on loopback, every garbage datagram is refused for the reason it was built for, the replay of the
// recording ends in the live tracker's state exactly, and memory stays flat. A failed expectation
// makes the command exit non-zero, and bad arguments are refused.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "common/run_tool.hpp"

namespace {

using comocap::testing::run_tool;
using comocap::testing::ToolRun;

class BenchSoak : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!comocap::testing::tool_built()) GTEST_SKIP() << "build the comocap_tool target first";
  }
};

TEST_F(BenchSoak, ShortRunLosesNothingRefusesAllGarbageAndReplaysExactly) {
  const std::string out = comocap::testing::test_dir() + ".json";
  const ToolRun r = run_tool("bench soak --seconds 3 --json " + out);
  EXPECT_EQ(r.code, 0) << r.err;
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  for (const char* key : {"memory_first_mb", "memory_max_mb", "memory_last_mb", "memory_slope_mb_per_min",
                          "memory_slope_limit_mb_per_min", "records_sent", "records_received", "records_lost",
                          "garbage_sent", "garbage_rejected", "garbage_rejected_by_reason", "live_replay_equal",
                          "digest_live", "digest_replay", "seconds", "ok", "failures"}) {
    ASSERT_TRUE(j.contains(key)) << key;
  }
  EXPECT_DOUBLE_EQ(j["seconds"].get<double>(), 3.0);
  // The scene sends 429 records a frame at 120 Hz: 3 s is 360 frames, all of them measured as sent.
  EXPECT_EQ(j["records_sent"].get<uint64_t>(), 360u * 429u);
  EXPECT_EQ(j["records_received"].get<uint64_t>(), j["records_sent"].get<uint64_t>());
  EXPECT_EQ(j["records_lost"].get<uint64_t>(), 0u);
  EXPECT_EQ(j["records_replayed"].get<uint64_t>(), j["records_received"].get<uint64_t>());
  // 1 in 4 datagrams is garbage: one after every three of the 26 x 360 valid ones.
  EXPECT_EQ(j["garbage_sent"].get<uint64_t>(), 26u * 360u / 3u);
  EXPECT_EQ(j["garbage_rejected"].get<uint64_t>(), j["garbage_sent"].get<uint64_t>());
  EXPECT_EQ(j["garbage_rejected_by_reason"], j["garbage_expected_by_reason"]);
  uint64_t by_reason = 0;
  for (const auto& [reason, n] : j["garbage_rejected_by_reason"].items()) {
    EXPECT_GT(n.get<uint64_t>(), 0u) << reason;  // every reason is exercised
    by_reason += n.get<uint64_t>();
  }
  EXPECT_EQ(by_reason, j["garbage_rejected"].get<uint64_t>());
  EXPECT_TRUE(j["live_replay_equal"].get<bool>());
  EXPECT_EQ(j["digest_live"], j["digest_replay"]);
  EXPECT_EQ(j["digest_live"].get<std::string>().size(), 16u);
  EXPECT_LT(j["memory_slope_mb_per_min"].get<double>(), j["memory_slope_limit_mb_per_min"].get<double>());
  EXPECT_GT(j["memory_first_mb"].get<double>(), 0.0);
  EXPECT_LE(j["memory_first_mb"].get<double>(), j["memory_max_mb"].get<double>());
  EXPECT_LE(j["memory_last_mb"].get<double>(), j["memory_max_mb"].get<double>());
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_TRUE(j["failures"].empty());
}

// Datagrams that never arrive are a failure: with every 50th valid datagram counted as sent but
// not sent, the run reports the loss, exits 1 and names it; the rest still holds.
TEST_F(BenchSoak, LostRecordsExitNonZeroWithTheReason) {
  const std::string out = comocap::testing::test_dir() + ".json";
  const ToolRun r = run_tool("bench soak --seconds 1 --lose-every 50 --json " + out);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("records lost"), std::string::npos) << r.err;
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_EQ(j["failures"].size(), 1u) << j["failures"].dump();
  EXPECT_GT(j["records_lost"].get<uint64_t>(), 0u);
  EXPECT_EQ(j["records_received"].get<uint64_t>() + j["records_lost"].get<uint64_t>(), j["records_sent"].get<uint64_t>());
  EXPECT_TRUE(j["live_replay_equal"].get<bool>());
}

TEST_F(BenchSoak, BadArgumentsAreRefused) {
  EXPECT_EQ(run_tool("bench soak --seconds 0").code, 2);
  EXPECT_EQ(run_tool("bench soak --seconds 1 --garbage-every 1").code, 2);
  EXPECT_EQ(run_tool("bench soak --seconds 1 --port 70000").code, 2);
}

}  // namespace
