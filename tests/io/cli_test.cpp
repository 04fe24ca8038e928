// The io commands of the `comocap` tool, run as a user runs them (skipped when the tool has not
// been built in this build tree).
#include <Eigen/Cholesky>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "io/recording.hpp"
#include "lab/synthetic.hpp"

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

// The RMS position error the tracker's own covariance predicts at the end of a replay:
// sqrt(mean over transceivers of trace P), from the "sigma" (sqrt(trace P / 3)) of each estimate.
double predicted_rms(const nlohmann::json& j) {
  double sum = 0;
  int n = 0;
  for (const auto& e : j["estimates"]) {
    if (!e["initialised"].get<bool>()) continue;
    sum += 3.0 * e["sigma"].get<double>() * e["sigma"].get<double>();
    ++n;
  }
  return n ? std::sqrt(sum / n) : NAN;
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
  // The synthetic paths are smooth (accelerations well under what the tracker's q = 10 allows) and
  // the covariance reaches its steady state within a few of the 120 frames, so the RMS over the
  // run is at most what the final covariance predicts, about 2.7 mm for 2 mm ranges. On session
  // seeds 2-20 the ratio was 0.90-0.98 (seed 1, this one: 2.56 mm, 0.93); the bound is 1.1.
  // The covariance itself is bounded by physics: with the body ranges, the earlier frames and the
  // prior the tracker knows at least what the last frame's four anchor ranges alone say, so the
  // prediction is below their Cramer-Rao bound, sigma^2 trace (H^T H)^-1 per transceiver (measured
  // 2.7 mm against 4.0 mm).
  const SyntheticConfig config;
  SyntheticSession s(config);
  double crlb_sq = 0;
  for (size_t i = 0; i < s.body_ids().size(); ++i) {
    const Vec3 p = s.position(i, s.frame_time(120));
    Mat3 fisher = Mat3::Zero();
    for (const auto& tr : s.rig().transceivers()) {
      if (!tr.is_environment()) continue;
      const Vec3 h = (p - tr.position).normalized();
      fisher += h * h.transpose() / (config.sigma * config.sigma);
    }
    crlb_sq += fisher.ldlt().solve(Mat3::Identity()).trace();
  }
  const double predicted = predicted_rms(ja);
  const double crlb = std::sqrt(crlb_sq / static_cast<double>(s.body_ids().size()));
  std::printf("replay: rms %.2f mm, covariance predicts %.2f mm, anchor-only bound %.2f mm\n",
              1000 * ja["truth"]["rms_m"].get<double>(), 1000 * predicted, 1000 * crlb);
  EXPECT_LT(predicted, crlb);
  EXPECT_LT(ja["truth"]["rms_m"].get<double>(), 1.1 * predicted);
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
  // Tracked against the truth. The start (multilateration at the first frame, errors up to 2.5 cm)
  // is part of the 0.5 s, so the RMS is above what the final covariance predicts (1.6 mm): 1.04-1.18
  // times it on sim seeds 2-20 (1.07 on this one, seed 1); the bound is 1.3. The median error is not
  // moved by the start: for a consistent covariance |e| / sigma per axis is chi with 3 degrees
  // of freedom, median 1.538, i.e. 0.888 x the predicted RMS (0.79-0.85 x measured on those seeds);
  // the bound is 1.0 x. The truth compared a frame late gives 6.0 and 4.8 x: both fail.
  const double predicted = predicted_rms(jr);
  EXPECT_LT(jr["truth"]["rms_m"].get<double>(), 1.3 * predicted);
  EXPECT_LT(jr["truth"]["p50_m"].get<double>(), 1.0 * predicted);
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
