// What a timed benchmark ran on, for its JSON: the machine, the build, the date and the load
// (timings are only comparable with these beside them).
#pragma once

#include <nlohmann/json.hpp>

namespace comocap::bench {

// /proc/loadavg's first three fields ("" where there is none).
std::string load_average();

// {date_utc, cpu, cores, memory_kib, os, compiler, build_type, arch, optimised, assertions,
// loadavg_start}; the command adds loadavg_end and wall_seconds when it is done.
nlohmann::json run_info();

}  // namespace comocap::bench
