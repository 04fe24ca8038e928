// The io commands of the `comocap` tool, run as a user runs them (skipped when the tool has not
// been built in this build tree).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "io/recording.hpp"
#include "io/synthetic.hpp"

namespace comocap::io {
namespace {

const std::string kTool = std::string(COMOCAP_BINARY_DIR) + "/bin/comocap";

std::string temp_path(const std::string& name) {
  return std::string(COMOCAP_BINARY_DIR) + "/io_cli_" + std::to_string(::getpid()) + "_" + name;
}

int run(const std::string& args) {
  const int status = std::system((kTool + " " + args + " > /dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

nlohmann::json load(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in, nullptr, false);
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::access(kTool.c_str(), X_OK) != 0) GTEST_SKIP() << kTool << " not built";
  }
};

// A recording with truth at every frame.
std::string write_session(size_t* records) {
  SyntheticSession s({});
  const std::string path = temp_path("truth.cmrec");
  std::unique_ptr<RecordingWriter> w;
  EXPECT_TRUE(RecordingWriter::create(path, s.rig(), RecorderConfig(), &w).is_ok());
  std::vector<RangeMeasurement> r;
  std::vector<TruthRecord> t;
  *records = 0;
  for (int f = 1; f <= 120; ++f) {
    r.clear();
    t.clear();
    for (size_t i = 0; i < s.body_ids().size(); ++i) s.sender_ranges(f, i, &r);
    s.truth(f, &t);
    for (const auto& m : r) w->add_range(m);
    for (const auto& x : t) w->add_truth(x);
    *records += r.size();
  }
  return path;
}

TEST_F(Cli, ReplayReportsErrorAgainstTruthAndIsRepeatable) {
  size_t records = 0;
  const std::string rec = write_session(&records);
  const std::string a = temp_path("a.json"), b = temp_path("b.json"), st = temp_path("st.json");
  ASSERT_EQ(run("replay " + rec + " --json " + a), 0);
  ASSERT_EQ(run("replay " + rec + " --json " + b), 0);
  ASSERT_EQ(run("track --source file://" + rec + " --stats-json " + st), 0);
  const auto ja = load(a), jb = load(b), js = load(st);
  ASSERT_FALSE(ja.is_discarded());
  EXPECT_EQ(ja["applied"].get<size_t>(), records);
  EXPECT_EQ(ja["steps"].get<size_t>(), 120u);
  ASSERT_TRUE(ja.contains("truth"));
  EXPECT_GT(ja["truth"]["samples"].get<size_t>(), 600u);
  EXPECT_LT(ja["truth"]["rms_m"].get<double>(), 0.02);
  EXPECT_EQ(ja["state_crc32"], jb["state_crc32"]);
  EXPECT_EQ(ja["state_crc32"], js["state_crc32"]);  // track of the file = replay, bit for bit
  EXPECT_EQ(js["totals"]["applied"].get<size_t>(), records);
  for (const auto& p : {rec, a, b, st}) std::remove(p.c_str());
}

// A simulated session streamed live over loopback to `comocap track`, and the same session
// recorded: tracking either gives the same estimates bit for bit.
TEST_F(Cli, SimulatedStreamTrackedLiveEqualsItsRecording) {
  const std::string rig = temp_path("sim_rig.json"), rec = temp_path("sim.cmrec"), err = temp_path("track.err");
  const std::string live = temp_path("live.json"), replay = temp_path("replay.json");
  ASSERT_EQ(run("sim --duration 0.5 --record " + rec + " --rig-out " + rig), 0);
  const std::string track = kTool + " track --source udp://127.0.0.1:0 --rig " + rig + " --stats-json " + live +
                            " --duration 6 > /dev/null 2> " + err + " &";
  ASSERT_EQ(std::system(track.c_str()), 0);
  int port = 0;
  for (int i = 0; i < 100 && port == 0; ++i) {
    usleep(50000);
    std::ifstream in(err);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = text.find("(port ");
    if (at != std::string::npos) port = std::atoi(text.c_str() + at + 6);
  }
  ASSERT_GT(port, 0);
  ASSERT_EQ(run("sim --duration 0.5 --send udp://127.0.0.1:" + std::to_string(port)), 0);
  ASSERT_EQ(run("replay " + rec + " --json " + replay), 0);
  nlohmann::json jl;
  for (int i = 0; i < 200 && (jl.is_null() || jl.is_discarded()); ++i) {  // track writes at the end
    usleep(50000);
    if (::access(live.c_str(), R_OK) == 0) jl = load(live);
  }
  ASSERT_TRUE(jl.is_object());
  const auto jr = load(replay);
  EXPECT_EQ(jl["totals"]["applied"], jr["applied"]);
  EXPECT_EQ(jl["totals"]["late"].get<int>(), 0);
  EXPECT_EQ(jl["state_crc32"], jr["state_crc32"]);
  EXPECT_LT(jr["truth"]["rms_m"].get<double>(), 0.02);
  for (const auto& p : {rig, rec, err, live, replay}) std::remove(p.c_str());
}

TEST_F(Cli, BadInputsExitWithCodeTwo) {
  const std::string junk = temp_path("junk.cmrec");
  std::ofstream(junk) << "not a recording";
  EXPECT_EQ(run("replay " + junk + " --json " + temp_path("x.json")), 2);
  EXPECT_EQ(run("replay " + temp_path("missing.cmrec") + " --json " + temp_path("x.json")), 2);
  EXPECT_EQ(run("track --source tcp://127.0.0.1:1 --rig x.json"), 2);
  EXPECT_EQ(run("track --source udp://127.0.0.1:0 --rig " + temp_path("missing-rig.json")), 2);
  std::remove(junk.c_str());
}

}  // namespace
}  // namespace comocap::io
