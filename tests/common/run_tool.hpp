// Runs the comocap command line (build/bin/comocap) for the tests of the command line and captures
// its exit code and standard error. Each test writes its own stderr file: CTest runs the tests of
// one file in parallel processes.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace comocap::testing {

inline const std::string kTool = COMOCAP_BINARY_DIR "/bin/comocap";

struct ToolRun {
  int code;         // the exit code, -1 when the process did not exit normally
  std::string err;  // what it wrote to standard error
};

// A folder of the running test's own under the test temp dir ("<suite>.<test>").
inline std::string test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return ::testing::TempDir() + "/comocap_" + info->test_suite_name() + "." + info->name();
}

inline ToolRun run_tool(const std::string& args) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string err_path = ::testing::TempDir() + "/comocap_err_" + info->test_suite_name() + "." +
                               info->name() + ".txt";
  const std::string cmd = kTool + " " + args + " > /dev/null 2> " + err_path;
  const int status = std::system(cmd.c_str());
  std::ifstream in(err_path);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

inline bool tool_built() { return std::ifstream(kTool).good(); }

}  // namespace comocap::testing
