#include "run_info.hpp"

#include <ctime>
#include <fstream>
#include <sstream>
#include <thread>

#ifndef COMOCAP_BUILD_TYPE
#define COMOCAP_BUILD_TYPE ""
#endif
#ifndef COMOCAP_ARCH
#define COMOCAP_ARCH ""
#endif

namespace comocap::bench {
namespace {

// The value after "KEY" and a separator (':' or '=') on the first line starting with KEY.
std::string field(const char* path, const std::string& key) {
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    if (line.compare(0, key.size(), key) != 0) continue;
    const size_t sep = line.find_first_of(":=", key.size());
    if (sep == std::string::npos) continue;
    std::string v = line.substr(sep + 1);
    const size_t a = v.find_first_not_of(" \t\""), b = v.find_last_not_of(" \t\"");
    return a == std::string::npos ? "" : v.substr(a, b - a + 1);
  }
  return "";
}

}  // namespace

std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  if (!(f >> a >> b >> c)) return "";
  return a + " " + b + " " + c;
}

nlohmann::json run_info() {
  char date[32] = "";
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  const std::string mem = field("/proc/meminfo", "MemTotal");
  const std::string arch = *COMOCAP_ARCH ? std::string("-march=") + COMOCAP_ARCH : "compiler default (no -march)";
  return {{"date_utc", date},
          {"cpu", field("/proc/cpuinfo", "model name")},
          {"cores", std::thread::hardware_concurrency()},
          {"memory", mem},
          {"os", field("/etc/os-release", "PRETTY_NAME")},
#if defined(__clang__)
          {"compiler", std::string("clang ") + __clang_version__},
#elif defined(__GNUC__)
          {"compiler", std::string("GCC ") + __VERSION__},
#else
          {"compiler", "unknown"},
#endif
          {"build_type", COMOCAP_BUILD_TYPE},
          {"arch", arch},
#ifdef NDEBUG
          {"assertions", false},
#else
          {"assertions", true},
#endif
          {"loadavg_start", load_average()}};
}

}  // namespace comocap::bench
