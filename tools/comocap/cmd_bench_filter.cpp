// `comocap bench filter --json FILE`: filter speed and scale. Each method in each covariance
// structure is timed against a dense version of the same structure and method (dense_baseline.hpp)
// in the same run, and the two are checked to give the same estimates; structures are compared
// with each other only next to their accuracy. Not a timed test: it prints what it measured.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <numeric>
#include <nlohmann/json.hpp>
#include <thread>

#include "command.hpp"
#include "filter/tracker.hpp"
#include "lab/bench_scene.hpp"
#include "lab/dense_baseline.hpp"
#include "run_info.hpp"

namespace comocap::bench {
namespace {

using filter::Method;
using filter::Structure;
using Clock = std::chrono::steady_clock;

constexpr double kSigma = 0.002, kCycle = 1.0 / 120.0;
constexpr double kScoredFrom = 0.5;  // s: errors are scored after the start-up

struct Variant {
  Method method;
  Structure structure;
};

struct Workload {
  std::string name;
  int users, anchors;
  bool broadcast;      // false: all pairs every cycle
  double duration_s;   // simulated
  std::vector<Variant> variants;
  int baseline_cycles;  // cycles the dense baselines are timed over (the first ones of the run)
};

// The q-quantile (0.5: the median) of v, by rank.
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
double median(const std::vector<double>& v) { return quantile(v, 0.5); }

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

void measurements_for_cycle(const Workload& w, const Room& room, int cycle, std::mt19937_64& rng,
                            std::vector<RangeMeasurement>* out) {
  const double t1 = (cycle + 1) * kCycle;
  if (w.broadcast) {
    broadcast(room, cycle * kCycle, t1, 30.0, kSigma, rng, out);
  } else {
    all_pairs(room, t1, kSigma, rng, out);
  }
}

int workload_cycles(const Workload& w) { return static_cast<int>(std::lround(w.duration_s / kCycle)); }

filter::TrackerConfig tracker_config(const Workload& w, Variant v, unsigned threads = 0,
                                     double selection_fraction = 2.0 / 3.0) {
  filter::TrackerConfig c;
  c.method = v.method;
  c.structure = v.structure;
  c.group_window = w.broadcast ? kCycle : 0.0;
  c.threads = threads;
  c.selection_fraction = selection_fraction;
  return c;
}

// ---- one run of a filter over a workload ------------------------------------------------------

struct RunResult {
  double cycle_us_median = 0, cycle_us_p25 = 0, cycle_us_p75 = 0;  // over every cycle measured
  double realtime_factor = 0, measurements_per_s = 0, rms_mm = 0;
  double wall_s = 0, simulated_s = 0;
  double kept_share = 1.0;   // ranges used / (used + deselected); tracker only
  double gated_share = 0.0;  // ranges gated / ranges offered (the baseline: / ranges it was given)
  double gated_share_to_snapshot = 0.0;  // the same over the cycles up to the snapshot; tracker only
  int cycles = 0;
  std::vector<Eigen::VectorXd> estimates;  // per cycle
  std::vector<double> cycle_sq;            // per cycle: squared position errors summed (m^2), NaN before scoring
  Eigen::MatrixXd snapshot_covariance;     // at cycle `snapshot` (0-based), when reached
  Eigen::VectorXd final_state;
};

// Runs `f` (push_range, advance, state, covariance) for at most `max_cycles` cycles or until
// `budget_s` of measured wall time; times push + advance per cycle.
template <class Filter, class AfterCycle>
RunResult drive(const Workload& w, const Room& room, Filter& f, int max_cycles, double budget_s,
                int snapshot, AfterCycle&& after_cycle) {
  std::mt19937_64 rng(42);
  std::vector<RangeMeasurement> ms;
  ms.reserve(1u << 20);
  std::vector<double> cycle_us;
  std::vector<Vec3> p;
  RunResult r;
  double sq = 0.0;
  long n = 0, total_measurements = 0;
  for (int k = 0; k < max_cycles; ++k) {
    measurements_for_cycle(w, room, k, rng, &ms);
    const auto start = Clock::now();
    for (const auto& m : ms) f.push_range(m);
    f.advance((k + 1) * kCycle);
    const double us = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    cycle_us.push_back(us);
    after_cycle();
    r.wall_s += us * 1e-6;
    total_measurements += static_cast<long>(ms.size());
    ++r.cycles;
    double cycle_sq = std::nan("");
    if ((k + 1) * kCycle >= kScoredFrom - 1e-9) {
      truth_at(room, (k + 1) * kCycle, &p);
      cycle_sq = 0.0;
      for (size_t i = 0; i < p.size(); ++i) {
        cycle_sq += (f.state().template segment<3>(6 * static_cast<Eigen::Index>(i)) - p[i]).squaredNorm();
        ++n;
      }
      sq += cycle_sq;
    }
    r.cycle_sq.push_back(cycle_sq);
    r.estimates.push_back(f.state());
    if (k == snapshot) r.snapshot_covariance = f.covariance();
    if (r.wall_s > budget_s) break;
  }
  r.final_state = f.state();
  r.simulated_s = r.cycles * kCycle;
  r.cycle_us_median = median(cycle_us);
  r.cycle_us_p25 = quantile(cycle_us, 0.25);
  r.cycle_us_p75 = quantile(cycle_us, 0.75);
  r.realtime_factor = r.simulated_s / r.wall_s;
  r.measurements_per_s = static_cast<double>(total_measurements) / r.simulated_s;
  r.rms_mm = n ? 1000.0 * std::sqrt(sq / static_cast<double>(n)) : std::nan("");
  return r;
}

// The tracker adapted to drive(): pushes and advances, counts the ranges used and deselected.
struct TrackerRun {
  std::unique_ptr<filter::Tracker> t;
  void push_range(const RangeMeasurement& m) { t->push_range(m); }
  void advance(double time) { t->advance(time); }
  const Eigen::VectorXd& state() const { return t->state(); }
  Eigen::MatrixXd covariance() const { return t->covariance(); }
};

RunResult run_fast(const Workload& w, Variant v, double wall_budget_s, int snapshot = -1, unsigned threads = 0,
                   double selection_fraction = 2.0 / 3.0) {
  const Room room = make_room(w.users, w.anchors);
  TrackerRun run{started_tracker(room, tracker_config(w, v, threads, selection_fraction))};
  double used = 0.0, deselected = 0.0, gated = 0.0, offered = 0.0, gated_early = 0.0, offered_early = 0.0;
  int cycle = 0;
  RunResult r = drive(w, room, run, workload_cycles(w), wall_budget_s, snapshot, [&] {
    const filter::StepDiagnostics& d = run.t->diagnostics();
    used += static_cast<double>(d.used);
    deselected += static_cast<double>(d.deselected);
    gated += static_cast<double>(d.gated);
    offered += static_cast<double>(d.offered);
    if (cycle++ <= snapshot) {
      gated_early += static_cast<double>(d.gated);
      offered_early += static_cast<double>(d.offered);
    }
  });
  r.kept_share = used / std::max(1.0, used + deselected);
  r.gated_share = gated / std::max(1.0, offered);
  r.gated_share_to_snapshot = gated_early / std::max(1.0, offered_early);
  return r;
}

RunResult run_dense(const Workload& w, Variant v, int cycles, std::string* description) {
  const Room room = make_room(w.users, w.anchors);
  DenseBaseline d(room.rig, DenseBaselineConfig::like(tracker_config(w, v)));
  std::vector<Vec3> p;
  truth_at(room, 0.0, &p);  // started as started_tracker starts the tracker
  for (size_t i = 0; i < p.size(); ++i) d.set_initial_state(room.body_ids[i], p[i], Vec3::Zero(), 0.01, 0.3);
  *description = d.description();
  double gated = 0.0, counted = 0.0;
  RunResult r = drive(w, room, d, cycles, 1e30, cycles - 1, [&] {
    gated += static_cast<double>(d.counts().gated);
    counted += static_cast<double>(d.counts().used + d.counts().gated + d.counts().deselected);
  });
  r.gated_share = gated / std::max(1.0, counted);
  return r;
}

// The smallest eigenvalue of a covariance (negative: it is not one any more); NaN when empty.
double min_eigenvalue(const Eigen::MatrixXd& P) {
  if (P.size() == 0) return std::nan("");
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P, Eigen::EigenvaluesOnly);
  return es.eigenvalues()(0);
}

// Largest difference between the two runs' positions over the cycles both ran (m), and between
// their covariances at the snapshot, relative to the largest entry.
struct Agreement {
  int cycles = 0;
  double position_m = std::nan(""), covariance_rel = std::nan("");
};

Agreement agreement(const RunResult& fast, const RunResult& dense) {
  Agreement a;
  a.cycles = static_cast<int>(std::min(fast.estimates.size(), dense.estimates.size()));
  a.position_m = 0.0;
  for (int k = 0; k < a.cycles; ++k) {
    const Eigen::VectorXd& x = fast.estimates[static_cast<size_t>(k)];
    const Eigen::VectorXd& y = dense.estimates[static_cast<size_t>(k)];
    for (Eigen::Index i = 0; i < x.size() / 6; ++i) {
      a.position_m = std::max(a.position_m, (x.segment<3>(6 * i) - y.segment<3>(6 * i)).cwiseAbs().maxCoeff());
    }
  }
  if (fast.snapshot_covariance.size() > 0 && fast.snapshot_covariance.size() == dense.snapshot_covariance.size()) {
    a.covariance_rel = (fast.snapshot_covariance - dense.snapshot_covariance).cwiseAbs().maxCoeff() /
                       dense.snapshot_covariance.cwiseAbs().maxCoeff();
  }
  return a;
}

// RMS of the position difference between two runs after the start-up, over the cycles both ran (mm).
double rms_between(const RunResult& a, const RunResult& b) {
  double sq = 0.0;
  long n = 0;
  for (size_t k = static_cast<size_t>(std::lround(kScoredFrom / kCycle)) - 1; k < std::min(a.estimates.size(), b.estimates.size()); ++k) {
    for (Eigen::Index i = 0; i < a.estimates[k].size() / 6; ++i) {
      sq += (a.estimates[k].segment<3>(6 * i) - b.estimates[k].segment<3>(6 * i)).squaredNorm();
      ++n;
    }
  }
  return n ? 1000.0 * std::sqrt(sq / static_cast<double>(n)) : std::nan("");
}

// RMS error against the truth over the scored part of the first `cycles` cycles (mm).
double rms_over(const RunResult& r, int cycles) {
  double sq = 0.0;
  long n = 0;
  const long bodies = r.estimates.empty() ? 0 : static_cast<long>(r.estimates.front().size() / 6);
  for (size_t k = 0; k < std::min(r.cycle_sq.size(), static_cast<size_t>(cycles)); ++k) {
    if (std::isnan(r.cycle_sq[k])) continue;
    sq += r.cycle_sq[k];
    n += bodies;
  }
  return n ? 1000.0 * std::sqrt(sq / static_cast<double>(n)) : std::nan("");
}

// A filter that has lost track gates most of what it is offered (or has left the numbers).
bool lost_track(const RunResult& r) { return r.gated_share > 0.5 || !r.final_state.allFinite(); }

std::string variant_label(Variant v) {
  return std::string(filter::method_name(v.method)) + "/" + structure_name(v.method, v.structure);
}

int run(const std::string& json_path, bool quick, const std::string& only, bool skip_dense) {
  const unsigned cores = std::thread::hardware_concurrency();
  const double scale = quick ? 0.2 : 1.0;
  const std::vector<Variant> all = {{Method::Comocap, Structure::Decoupled}, {Method::MsComocap, Structure::Decoupled},
                                    {Method::EnvOnly, Structure::Decoupled}, {Method::Joint, Structure::Decoupled},
                                    {Method::Comocap, Structure::Aggregate}, {Method::MsComocap, Structure::Aggregate}};
  // The dense baselines run every cycle of `paper` (their accuracy is measured too) and the first
  // cycles of the larger workloads: enough for a stable median, in a bench of a few minutes.
  const std::vector<Workload> workloads = {
      {"paper", 2, 4, false, 2.5 * scale, all, static_cast<int>(std::lround(2.5 * scale / kCycle))},
      {"room8", 8, 8, true, 1.0 * scale, all, quick ? 3 : 30},
      {"arena16", 16, 8, true, 0.5 * scale, {{Method::MsComocap, Structure::Decoupled}}, quick ? 6 : 60},
  };
  const auto run_start = Clock::now();
  nlohmann::json out;
  out["run"] = run_info();
  out["run"]["command"] = std::string("bench filter") + (quick ? " --quick" : "") + (only.empty() ? "" : " --only " + only) +
                          (skip_dense ? " --skip-dense" : "");
  out["cores"] = cores;
  out["threads_used"] = 1;
  out["sigma_mm"] = kSigma * 1000;
  out["cycle_s"] = kCycle;
  out["workloads"] = nlohmann::json::array();
  out["cross_structure"] = nlohmann::json::array();
  std::printf("comocap bench filter (one core, %u on the machine); dense = the same structure and method, dense\n", cores);
  std::printf("%-8s %-22s %5s %8s %10s %6s %11s %6s %8s %9s %8s %8s %9s %10s\n", "workload", "method/structure", "users",
              "meas/s", "cycle_us", "cycles", "dense_us", "cycles", "speedup", "realtime", "rms_mm", "vs_joint",
              "dense_rms", "agree_m");
  for (const Workload& w : workloads) {
    if (!only.empty() && only != w.name) continue;
    const int cycles = workload_cycles(w);
    const int baseline_cycles = std::min(cycles, w.baseline_cycles);
    std::map<std::string, RunResult> fast;  // by variant label, for the cross-structure table
    // joint first: the others are compared with its estimates
    std::vector<Variant> order = w.variants;
    std::stable_partition(order.begin(), order.end(), [](Variant v) { return v.method == Method::Joint; });
    const RunResult* joint = nullptr;
    for (Variant v : order) {
      RunResult r = run_fast(w, v, 60.0, skip_dense ? -1 : baseline_cycles - 1);
      // A filter that has lost track gates most of its ranges and skips their updates: its time
      // is not the method's, so it gets no speed-up, only its error (and its baseline's, to show
      // that the method diverges, not the code).
      const bool diverged = lost_track(r);
      const bool with_dense = !skip_dense;
      RunResult dense;
      std::string description = "not run (--skip-dense)";
      if (with_dense) dense = run_dense(w, v, baseline_cycles, &description);
      const Agreement agree = with_dense ? agreement(r, dense) : Agreement();
      const double dense_us = with_dense ? dense.cycle_us_median : std::nan("");
      const double min_eig = min_eigenvalue(r.snapshot_covariance), dense_min_eig = min_eigenvalue(dense.snapshot_covariance);
      const double vs_joint = joint ? rms_between(r, *joint) : (v.method == Method::Joint ? 0.0 : std::nan(""));
      const std::string structure = structure_name(v.method, v.structure);
      nlohmann::json j{{"name", w.name},
                       {"method", filter::method_name(v.method)},
                       {"structure", structure},
                       {"users", w.users},
                       {"schedule", w.broadcast ? "broadcast 30 Hz per transmitter, heard by all" : "all pairs every cycle"},
                       {"measurements_per_s", r.measurements_per_s},
                       {"cycle_us_median", r.cycle_us_median},
                       {"cycle_us_quartiles", {r.cycle_us_p25, r.cycle_us_p75}},
                       {"cycles_measured", r.cycles},
                       {"gated_share", r.gated_share},
                       {"diverged", diverged},
                       {"baseline", {{"structure", structure}, {"description", description}}},
                       {"dense_cycle_us_median", number_or_null(dense_us)},
                       {"dense_cycle_us_quartiles", with_dense ? nlohmann::json({dense.cycle_us_p25, dense.cycle_us_p75}) : nlohmann::json(nullptr)},
                       {"dense_cycles_measured", with_dense ? dense.cycles : 0},
                       {"dense_rms_mm", number_or_null(with_dense ? dense.rms_mm : std::nan(""))},
                       {"gated_share_over_dense_cycles", number_or_null(with_dense ? r.gated_share_to_snapshot : std::nan(""))},
                       {"dense_gated_share", number_or_null(with_dense ? dense.gated_share : std::nan(""))},
                       {"speedup_vs_dense", number_or_null(diverged ? std::nan("") : dense_us / r.cycle_us_median)},
                       {"covariance_min_eigenvalue", number_or_null(min_eig)},        // at the last baseline cycle
                       {"dense_covariance_min_eigenvalue", number_or_null(dense_min_eig)},
                       {"agreement", {{"cycles_compared", agree.cycles},
                                      {"max_position_diff_m", number_or_null(agree.position_m)},
                                      {"covariance_diff_rel", number_or_null(agree.covariance_rel)}}},
                       {"realtime_factor", r.realtime_factor},
                       {"rms_mm", number_or_null(r.rms_mm)},
                       {"rms_mm_vs_joint", number_or_null(vs_joint)},
                       {"rms_ratio_to_joint", number_or_null(joint ? r.rms_mm / joint->rms_mm : (v.method == Method::Joint ? 1.0 : std::nan("")))}};
      out["workloads"].push_back(j);
      if (diverged) {
        std::printf("%-8s %-22s %5d %8.0f %10.1f %6d  DIVERGED: %.0f %% of the ranges gated, rms %.4g mm, no speed-up", w.name.c_str(),
                    variant_label(v).c_str(), w.users, r.measurements_per_s, r.cycle_us_median, r.cycles, 100.0 * r.gated_share,
                    r.rms_mm);
        if (with_dense) {
          std::printf("; over the baseline's %d cycles %.1f %% gated (baseline %.1f %%), smallest covariance eigenvalue then %.3g "
                      "(baseline %.3g)",
                      dense.cycles, 100.0 * r.gated_share_to_snapshot, 100.0 * dense.gated_share, min_eig, dense_min_eig);
        }
        std::printf("\n");
      } else {
        std::printf("%-8s %-22s %5d %8.0f %10.1f %6d %11.0f %6d %8.1f %9.2f %8.3f %8.3f %9.3f %10.1e\n", w.name.c_str(),
                    variant_label(v).c_str(), w.users, r.measurements_per_s, r.cycle_us_median, r.cycles, dense_us,
                    with_dense ? dense.cycles : 0, dense_us / r.cycle_us_median, r.realtime_factor, r.rms_mm, vs_joint,
                    with_dense ? dense.rms_mm : std::nan(""), agree.position_m);
      }
      std::fflush(stdout);
      fast[variant_label(v)] = std::move(r);
      if (v.method == Method::Joint) joint = &fast[variant_label(v)];
    }
    if (joint) {
      // Structures against each other: the speed of a structure is quoted with what it costs in
      // accuracy (both runs' rms over the same cycles, the same measurements).
      for (Variant v : w.variants) {
        if (v.method == Method::Joint || v.method == Method::EnvOnly) continue;
        const RunResult& r = fast[variant_label(v)];
        const int common = std::min(r.cycles, joint->cycles);
        const double rms = rms_over(r, common), joint_rms = rms_over(*joint, common);
        nlohmann::json j{{"name", w.name},
                         {"method", filter::method_name(v.method)},
                         {"structure", structure_name(v.method, v.structure)},
                         {"against", {{"method", "joint"}, {"structure", "joint"}}},
                         {"cycle_us_median", r.cycle_us_median},
                         {"joint_cycle_us_median", joint->cycle_us_median},
                         {"speed_ratio", number_or_null(lost_track(r) ? std::nan("") : joint->cycle_us_median / r.cycle_us_median)},
                         {"diverged", lost_track(r)},
                         {"rms_mm", number_or_null(rms)},
                         {"joint_rms_mm", number_or_null(joint_rms)},
                         {"rms_ratio", number_or_null(rms / joint_rms)},
                         {"cycles", common}};
        out["cross_structure"].push_back(j);
      }
    }
    if (w.broadcast && cores > 1) {
      // The same ms-comocap run on worker threads (one per core): the users' updates of a step
      // are split across them. Same cycles (no wall budget cut), so the states must be identical.
      const unsigned threads = std::min(cores, 4u);
      const Variant ms{Method::MsComocap, Structure::Decoupled};
      RunResult one = run_fast(w, ms, 1e9);
      RunResult many = run_fast(w, ms, 1e9, -1, threads);
      const bool identical = one.cycles == many.cycles && one.final_state == many.final_state;
      nlohmann::json j{{"name", w.name},
                       {"method", "ms-comocap"},
                       {"structure", "decoupled"},
                       {"threads", threads},
                       {"cycle_us_median_one_thread", one.cycle_us_median},
                       {"cycle_us_median", many.cycle_us_median},
                       {"realtime_factor_one_thread", one.realtime_factor},
                       {"realtime_factor", many.realtime_factor},
                       {"speedup_vs_one_thread", one.cycle_us_median / many.cycle_us_median},
                       {"identical_to_one_thread", identical}};
      out["threaded"].push_back(j);
      std::printf("%-8s %-22s %5d %8.0f %10.1f  (%u threads: %.2f x one thread's %.1f us, realtime %.2f; results %s)\n",
                  w.name.c_str(), "ms-comocap/decoupled", w.users, many.measurements_per_s, many.cycle_us_median, threads,
                  one.cycle_us_median / many.cycle_us_median, one.cycle_us_median, many.realtime_factor,
                  identical ? "identical" : "DIFFER");
      std::fflush(stdout);
    }
    if (w.name == "paper" && joint) {
      // ms-comocap's accuracy against the share of ranges it keeps (the paper keeps 2/3): what
      // the selection costs, next to the information it leaves out.
      for (double fraction : {0.5, 2.0 / 3.0, 0.8, 0.9, 0.95, 1.0}) {
        RunResult r = run_fast(w, {Method::MsComocap, Structure::Decoupled}, 60.0, -1, 0, fraction);
        out["selection_fraction"].push_back({{"fraction", fraction},
                                             {"cycle_us_median", r.cycle_us_median},
                                             {"kept_share", r.kept_share},
                                             {"rms_mm", r.rms_mm},
                                             {"rms_ratio_to_joint", r.rms_mm / joint->rms_mm}});
        std::printf("%-8s %-22s %5d %8.0f %10.1f  (fraction %.2f keeps %.0f %% of the ranges: rms %.3f mm, %+.1f %% vs joint)\n",
                    w.name.c_str(), "ms-comocap/decoupled", w.users, r.measurements_per_s, r.cycle_us_median, fraction,
                    100.0 * r.kept_share, r.rms_mm, 100.0 * (r.rms_mm / joint->rms_mm - 1.0));
      }
    }
  }

  if (!out["cross_structure"].empty()) {
    std::printf("\ncross-structure: each structure against joint on the same measurements (speed with its accuracy)\n");
    std::printf("%-8s %-22s %10s %10s %8s %8s %9s %9s\n", "workload", "method/structure", "cycle_us", "joint_us",
                "speed", "rms_mm", "joint_rms", "rms_ratio");
    for (const auto& j : out["cross_structure"]) {
      const std::string label = j["method"].get<std::string>() + "/" + j["structure"].get<std::string>();
      std::printf("%-8s %-22s %10.1f %10.1f %7.1fx %8.4g %9.3f %9.4g%s\n", j["name"].get<std::string>().c_str(), label.c_str(),
                  j["cycle_us_median"].get<double>(), j["joint_cycle_us_median"].get<double>(),
                  j["speed_ratio"].is_null() ? std::nan("") : j["speed_ratio"].get<double>(),
                  j["rms_mm"].is_null() ? std::nan("") : j["rms_mm"].get<double>(),
                  j["joint_rms_mm"].is_null() ? std::nan("") : j["joint_rms_mm"].get<double>(),
                  j["rms_ratio"].is_null() ? std::nan("") : j["rms_ratio"].get<double>(),
                  j["diverged"].get<bool>() ? "  diverged: no speed quoted" : "");
    }
  }

  // Scaling: cost per simulated second against users, broadcast schedule, 8 anchors.
  nlohmann::json scaling = nlohmann::json::object();
  if (only.empty() || only == "scaling") {
    std::printf("\nscaling (broadcast, decoupled, cost = wall seconds per simulated second)\n");
    for (Method m : {Method::MsComocap, Method::Comocap}) {
      std::vector<double> lx, ly;
      nlohmann::json points = nlohmann::json::array();
      for (int users : {2, 4, 8, 16}) {
        Workload w{"sweep", users, 8, true, 0.25 * (quick ? 0.5 : 1.0), {}, 0};
        RunResult r = run_fast(w, {m, Structure::Decoupled}, 30.0);
        const double cost = 1.0 / r.realtime_factor;
        lx.push_back(std::log(users));
        ly.push_back(std::log(cost));
        points.push_back({{"users", users}, {"cost_s_per_s", cost}, {"measurements_per_s", r.measurements_per_s}});
        std::printf("  %-11s users %2d  cost %.4f s/s  (%.0f measurements/s)\n", filter::method_name(m), users, cost,
                    r.measurements_per_s);
      }
      const double mx = std::accumulate(lx.begin(), lx.end(), 0.0) / static_cast<double>(lx.size());
      const double my = std::accumulate(ly.begin(), ly.end(), 0.0) / static_cast<double>(ly.size());
      double sxy = 0, sxx = 0;
      for (size_t i = 0; i < lx.size(); ++i) {
        sxy += (lx[i] - mx) * (ly[i] - my);
        sxx += (lx[i] - mx) * (lx[i] - mx);
      }
      scaling[filter::method_name(m)] = {{"exponent", sxy / sxx}, {"points", points}};
      std::printf("  %-11s scaling exponent %.2f\n", filter::method_name(m), sxy / sxx);
    }
  }
  out["scaling_exponent"] = scaling;
  out["run"]["loadavg_end"] = load_average();
  out["run"]["wall_seconds"] = std::chrono::duration<double>(Clock::now() - run_start).count();
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    if (!f) {
      std::fprintf(stderr, "bench filter: cannot write %s\n", json_path.c_str());
      return tool::kExitBadInput;
    }
    f << out.dump(2) << "\n";
    std::printf("wrote %s\n", json_path.c_str());
  }
  return tool::kExitOk;
}

struct Options {
  std::string json;
  bool quick = false;
  std::string only;
  bool skip_dense = false;
};

const tool::Register kBenchFilter("bench", "filter", "filter speed and scale against dense versions of the same structures",
                                  [](CLI::App& app) {
                                    auto o = std::make_shared<Options>();
                                    app.add_option("--json", o->json, "write the results as JSON");
                                    app.add_flag("--quick", o->quick, "short runs (a smoke test, not for figures)");
                                    app.add_option("--only", o->only, "run one part: paper, room8, arena16 or scaling")
                                        ->check(CLI::IsMember({"paper", "room8", "arena16", "scaling"}));
                                    app.add_flag("--skip-dense", o->skip_dense, "do not run the dense baselines (for profiling the fast filter)");
                                    return std::function<int()>([o] { return run(o->json, o->quick, o->only, o->skip_dense); });
                                  });

}  // namespace
}  // namespace comocap::bench
