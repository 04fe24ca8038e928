// The bench commands refuse bad input with exit code 2 and a message naming the file and line.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace {

const std::string kTool = COMOCAP_BINARY_DIR "/bin/comocap";
const std::string kData = COMOCAP_TEST_DATA_DIR "/sim/";
const std::string kCmu = COMOCAP_SAMPLE_DATA_DIR "/mocap/cmu/";

struct ToolRun {
  int code;
  std::string err;
};

ToolRun run(const std::string& args) {
  const std::string err_path = ::testing::TempDir() + "/comocap_cli_err.txt";
  const std::string cmd = kTool + " " + args + " > /dev/null 2> " + err_path;
  const int status = std::system(cmd.c_str());
  std::ifstream in(err_path);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::ifstream(kTool).good()) GTEST_SKIP() << "build the comocap_tool target first";
  }
  std::string json() const { return " --json " + ::testing::TempDir() + "/comocap_cli.json"; }
};

TEST_F(Cli, BadBvhFilesExitWithCode2) {
  struct Case {
    const char* file;
    const char* where;
  } cases[] = {{"truncated_motion.bvh", ":20:"}, {"unknown_channel.bvh", ":9:"}, {"non_numeric.bvh", ":20:"},
               {"frame_count_more.bvh", ":20:"}, {"frame_count_fewer.bvh", ":20:"}};
  for (const auto& c : cases) {
    const ToolRun r = run("bench paper" + json() + " --mocap " + kData + c.file + " " + kCmu + "19_01.bvh");
    EXPECT_EQ(r.code, 2) << c.file << ": " << r.err;
    EXPECT_NE(r.err.find(std::string(c.file) + c.where), std::string::npos) << r.err;
  }
}

TEST_F(Cli, BadCsvPlacementAndLayoutExitWithCode2) {
  ToolRun r = run("bench paper" + json() + " --trajectories " + kData + "traj_missing_sample.csv");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("traj_missing_sample.csv:"), std::string::npos) << r.err;
  r = run("bench paper" + json() + " --placement " + kData + "placement_missing_joint.json");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("placement_missing_joint.json:4:"), std::string::npos) << r.err;
  r = run("bench paper" + json() + " --env " + kData + "layout_bad.json");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("layout_bad.json:2:"), std::string::npos) << r.err;
  r = run("bench paper" + json() + " --trajectories " + kData + "traj_good.csv --wrists foot");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("foot"), std::string::npos) << r.err;
  r = run("bench uwb" + json() + " --ranges " + kData + "traj_good.csv");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("traj_good.csv:1:"), std::string::npos) << r.err;
}

}  // namespace
