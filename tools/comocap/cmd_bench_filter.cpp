// `comocap bench filter --json FILE`: filter speed and scale against a plain dense textbook EKF
// of the same method, measured in the same run. Not a timed test: it prints what it measured.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <numeric>
#include <nlohmann/json.hpp>
#include <thread>

#include "bench_scene.hpp"
#include "command.hpp"
#include "filter/motion_model.hpp"
#include "filter/tracker.hpp"

namespace comocap::bench {
namespace {

using filter::Method;
using filter::Structure;
using Clock = std::chrono::steady_clock;

constexpr double kSigma = 0.002, kCycle = 1.0 / 120.0;

struct Workload {
  std::string name;
  int users, anchors;
  bool broadcast;      // false: all pairs every cycle
  double duration_s;   // simulated
  std::vector<Method> methods;
};

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

void measurements_for_cycle(const Workload& w, const Room& room, int cycle, std::mt19937_64& rng,
                            std::vector<RangeMeasurement>* out) {
  const double t1 = (cycle + 1) * kCycle;
  if (w.broadcast) {
    broadcast(room, cycle * kCycle, t1, 30.0, kSigma, rng, out);
  } else {
    all_pairs(room, t1, kSigma, rng, out);
  }
}

// ---- the fast implementation, through filter::Tracker ------------------------------------------

struct FastResult {
  double cycle_us_median = 0, realtime_factor = 0, measurements_per_s = 0, rms_mm = 0;
  double wall_s = 0, simulated_s = 0;
  double kept_share = 1.0;  // ranges used / (used + deselected)
  int cycles = 0;
  std::vector<Eigen::VectorXd> estimates;  // per cycle, for the comparison with joint
  Eigen::VectorXd final_state;
};

// One workload through filter::Tracker in the given covariance structure (joint ignores it).
FastResult run_fast(const Workload& w, Method method, double wall_budget_s, bool keep_estimates,
                    Structure structure = Structure::Decoupled, unsigned threads = 0,
                    double selection_fraction = 2.0 / 3.0) {
  Room room = make_room(w.users, w.anchors);
  filter::TrackerConfig c;
  c.method = method;
  c.structure = structure;
  c.group_window = w.broadcast ? kCycle : 0.0;
  c.threads = threads;
  c.selection_fraction = selection_fraction;
  std::unique_ptr<filter::Tracker> t = started_tracker(room, c);
  std::vector<Vec3> p;
  std::mt19937_64 rng(42);
  std::vector<RangeMeasurement> ms;
  ms.reserve(1u << 20);
  std::vector<double> cycle_us;
  FastResult r;
  double sq = 0.0;
  long n = 0, total_measurements = 0;
  double used = 0.0, deselected = 0.0;
  const int cycles = static_cast<int>(std::lround(w.duration_s / kCycle));
  for (int k = 0; k < cycles; ++k) {
    measurements_for_cycle(w, room, k, rng, &ms);
    const auto start = Clock::now();
    for (const auto& m : ms) t->push_range(m);
    t->advance((k + 1) * kCycle);
    const double us = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    cycle_us.push_back(us);
    used += static_cast<double>(t->diagnostics().used);
    deselected += static_cast<double>(t->diagnostics().deselected);
    r.wall_s += us * 1e-6;
    total_measurements += static_cast<long>(ms.size());
    ++r.cycles;
    truth_at(room, (k + 1) * kCycle, &p);
    if ((k + 1) * kCycle >= 0.5) {
      for (size_t i = 0; i < p.size(); ++i) {
        sq += (t->state().segment<3>(6 * static_cast<Eigen::Index>(i)) - p[i]).squaredNorm();
        ++n;
      }
    }
    if (keep_estimates) r.estimates.push_back(t->state());
    if (r.wall_s > wall_budget_s) break;
  }
  r.final_state = t->state();
  r.kept_share = used / std::max(1.0, used + deselected);
  r.simulated_s = r.cycles * kCycle;
  r.cycle_us_median = median(cycle_us);
  r.realtime_factor = r.simulated_s / r.wall_s;
  r.measurements_per_s = total_measurements / r.simulated_s;
  r.rms_mm = n ? 1000.0 * std::sqrt(sq / n) : std::nan("");
  return r;
}

// ---- the baseline: a plain dense textbook EKF of the same method ------------------------------
//
// What a user would write from the paper: the aggregate state of eq 3, dense A and Q (eqs 4-9),
// per step (and per target user in turn for comocap) a stacked H (eq 15), S = H P H^T + R,
// K = P H^T S^-1 (Cholesky solve), the Joseph update; for ms-comocap the eigendecomposition of
// S ./ R of eq 24 before choosing the top fraction.

class DenseTextbook {
 public:
  DenseTextbook(const Room& room, Method method) : room_(room), method_(method) {
    const Eigen::Index n = static_cast<Eigen::Index>(6 * room.body_ids.size());
    x_ = Eigen::VectorXd::Zero(n);
    P_ = Eigen::MatrixXd::Zero(n, n);
    for (size_t i = 0; i < room.body_ids.size(); ++i) index_[room.body_ids[i]] = static_cast<int>(i);
    for (size_t e = 0; e < room.env_ids.size(); ++e) env_[room.env_ids[e]] = room.env_pos[e];
    std::vector<Vec3> p;
    truth_at(room, 0.0, &p);
    for (size_t i = 0; i < p.size(); ++i) {
      x_.segment<3>(6 * static_cast<Eigen::Index>(i)) = p[i];
      P_.block<3, 3>(6 * i, 6 * i) = Mat3::Identity() * 1e-4;
      P_.block<3, 3>(6 * i + 3, 6 * i + 3) = Mat3::Identity() * 0.09;
    }
  }

  void step(double dt, const std::vector<RangeMeasurement>& ms) {
    const Eigen::Index n = x_.size();
    Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n), Q = Eigen::MatrixXd::Zero(n, n);
    for (Eigen::Index i = 0; i < n / 6; ++i) {
      A.block<6, 6>(6 * i, 6 * i) = filter::transceiver_transition(dt);
      Q.block<6, 6>(6 * i, 6 * i) = filter::transceiver_process_noise(10.0, dt);
    }
    x_ = A * x_;
    P_ = A * P_ * A.transpose() + Q;
    const int users = room_.users;
    if (method_ == Method::Joint || method_ == Method::EnvOnly) {
      std::vector<const RangeMeasurement*> rows;
      for (const auto& m : ms) {
        if (method_ == Method::EnvOnly && !env_.count(m.from) && !env_.count(m.to)) continue;
        rows.push_back(&m);
      }
      update(rows, false);
      return;
    }
    std::vector<bool> done(ms.size(), false);
    for (int target = 0; target < users; ++target) {
      drop_reference_blocks(target);
      std::vector<const RangeMeasurement*> rows;
      for (size_t i = 0; i < ms.size(); ++i) {
        if (done[i] || !(user_of(ms[i].from) == target || user_of(ms[i].to) == target)) continue;
        done[i] = true;
        rows.push_back(&ms[i]);
      }
      update(rows, method_ == Method::MsComocap);
      drop_reference_blocks(target);
    }
  }

 private:
  int user_of(uint32_t id) const {
    auto it = index_.find(id);
    return it == index_.end() ? -1 : it->second / room_.per_user;
  }
  void drop_reference_blocks(int target) {
    const Eigen::Index b = 6 * room_.per_user;
    for (int u = 0; u < room_.users; ++u)
      for (int v = 0; v < room_.users; ++v)
        if (u != v && u != target && v != target) P_.block(u * b, v * b, b, b).setZero();
  }
  Vec3 pos(uint32_t id) const {
    auto it = index_.find(id);
    return it != index_.end() ? Vec3(x_.segment<3>(6 * it->second)) : env_.at(id);
  }
  void update(std::vector<const RangeMeasurement*> rows, bool select) {
    if (rows.empty()) return;
    const Eigen::Index n = x_.size();
    auto build = [&](const std::vector<const RangeMeasurement*>& rs, Eigen::MatrixXd* H, Eigen::VectorXd* y) {
      const Eigen::Index m = static_cast<Eigen::Index>(rs.size());
      *H = Eigen::MatrixXd::Zero(m, n);
      *y = Eigen::VectorXd(m);
      for (Eigen::Index i = 0; i < m; ++i) {
        const RangeMeasurement& r = *rs[static_cast<size_t>(i)];
        const Vec3 d = pos(r.from) - pos(r.to);
        if (index_.count(r.from)) H->block<1, 3>(i, 6 * index_.at(r.from)) = d.normalized().transpose();
        if (index_.count(r.to)) H->block<1, 3>(i, 6 * index_.at(r.to)) = -d.normalized().transpose();
        (*y)(i) = r.range - d.norm();
      }
    };
    Eigen::MatrixXd H;
    Eigen::VectorXd y;
    build(rows, &H, &y);
    if (select) {
      // Eq 24 as the paper describes it: eigen-decompose S ./ R, then keep the top fraction.
      const Eigen::MatrixXd S = H * P_ * H.transpose() / (kSigma * kSigma);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S);
      eigen_sink_ += es.eigenvalues().sum();
      std::vector<std::pair<double, size_t>> score;
      for (size_t i = 0; i < rows.size(); ++i) score.emplace_back(S(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i)), i);
      std::sort(score.begin(), score.end(), [](auto& a, auto& b) { return a.first > b.first; });
      std::vector<const RangeMeasurement*> kept;
      for (size_t i = 0; i < static_cast<size_t>(std::ceil(rows.size() * 2.0 / 3.0)); ++i) kept.push_back(rows[score[i].second]);
      build(kept, &H, &y);
    }
    const Eigen::Index m = H.rows();
    const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(m, m) * (kSigma * kSigma);
    const Eigen::MatrixXd PHt = P_ * H.transpose();
    const Eigen::MatrixXd S = H * PHt + R;
    const Eigen::MatrixXd K = S.llt().solve(PHt.transpose()).transpose();
    x_ += K * y;
    const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(n, n) - K * H;
    P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
  }

  const Room& room_;
  Method method_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;
  std::map<uint32_t, int> index_;
  std::map<uint32_t, Vec3> env_;

 public:
  double eigen_sink_ = 0.0;  // keeps the eigendecomposition from being optimised away
  const Eigen::VectorXd& state() const { return x_; }
};

// Median cycle of the dense baseline over at most `max_cycles` cycles (or `budget_s` wall).
// Median cycle of the dense baseline over at most `max_cycles` cycles (or `budget_s` wall), and
// its RMS error against the truth after 0.5 s (NaN when the run stops before then).
double run_dense(const Workload& w, Method method, int max_cycles, double budget_s, int* measured,
                 double* rms_mm = nullptr) {
  Room room = make_room(w.users, w.anchors);
  DenseTextbook d(room, method);
  std::mt19937_64 rng(42);
  std::vector<RangeMeasurement> ms;
  std::vector<double> us;
  std::vector<Vec3> p;
  double wall = 0.0, sq = 0.0;
  long n = 0;
  for (int k = 0; k < max_cycles; ++k) {
    measurements_for_cycle(w, room, k, rng, &ms);
    const auto start = Clock::now();
    d.step(kCycle, ms);
    const double t = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    us.push_back(t);
    wall += t * 1e-6;
    if ((k + 1) * kCycle >= 0.5) {
      truth_at(room, (k + 1) * kCycle, &p);
      for (size_t i = 0; i < p.size(); ++i) {
        sq += (d.state().segment<3>(6 * static_cast<Eigen::Index>(i)) - p[i]).squaredNorm();
        ++n;
      }
    }
    if (wall > budget_s) break;
  }
  *measured = static_cast<int>(us.size());
  if (rms_mm) *rms_mm = n ? 1000.0 * std::sqrt(sq / static_cast<double>(n)) : std::nan("");
  return median(us);
}

// A rough cost model of one dense cycle, to say how long a baseline that is not run would take.
double dense_flops(int bodies, double measurements_per_cycle) {
  const double n = 6.0 * bodies, m = measurements_per_cycle;
  return 4.0 * n * n * n + 2.0 * m * n * n + 2.0 * m * m * n + m * m * m / 3.0;
}

int run(const std::string& json_path, bool quick, const std::string& only, bool skip_dense) {
  const unsigned cores = std::thread::hardware_concurrency();
  const double scale = quick ? 0.2 : 1.0;
  const std::vector<Workload> workloads = {
      {"paper", 2, 4, false, 2.5 * scale, {Method::Comocap, Method::MsComocap, Method::EnvOnly, Method::Joint}},
      {"room8", 8, 8, true, 1.0 * scale, {Method::Comocap, Method::MsComocap, Method::EnvOnly, Method::Joint}},
      {"arena16", 16, 8, true, 0.5 * scale, {Method::MsComocap}},
  };
  nlohmann::json out;
  out["cores"] = cores;
  out["threads_used"] = 1;
  out["sigma_mm"] = kSigma * 1000;
  out["cycle_s"] = kCycle;
  out["workloads"] = nlohmann::json::array();
  std::printf("comocap bench filter (one core, %u on the machine)\n", cores);
  std::printf("%-8s %-11s %5s %10s %12s %14s %9s %10s %8s %10s %9s\n", "workload", "method", "users",
              "meas/s", "cycle_us", "dense_us", "speedup", "realtime", "rms_mm", "vs_joint", "dense_rms");
  double flops_per_s = 0.0;  // measured dense rate, for the cost model
  for (const Workload& w : workloads) {
    if (!only.empty() && only != w.name) continue;
    std::map<Method, FastResult> fast;
    const bool compare_with_joint = w.name == "paper";
    FastResult joint;
    if (compare_with_joint) joint = run_fast(w, Method::Joint, 60.0, true);
    for (Method m : w.methods) {
      FastResult r = (m == Method::Joint && compare_with_joint) ? joint : run_fast(w, m, m == Method::Joint ? 8.0 : 60.0, compare_with_joint);
      int dense_cycles = 0;
      double dense_us = std::nan("");
      bool dense_estimated = false;
      double dense_rms = std::nan("");
      const double est_s = flops_per_s > 0 ? dense_flops(w.users * 13, r.measurements_per_s * kCycle) / flops_per_s : 0.0;
      if (skip_dense) {
        // nothing: the dense baseline is not run
      } else if (est_s < 30.0) {
        // On `paper` the baseline runs the whole workload, so that its accuracy is measured too.
        const int max_cycles = w.name == "paper" ? static_cast<int>(std::lround(w.duration_s / kCycle)) : 4;
        dense_us = run_dense(w, m, max_cycles, 30.0, &dense_cycles, &dense_rms);
        if (w.name == "paper" && m == Method::Joint) {
          flops_per_s = dense_flops(26, r.measurements_per_s * kCycle) / (dense_us * 1e-6);
        }
      } else {
        dense_us = est_s * 1e6;
        dense_estimated = true;
      }
      double vs_joint = std::nan("");
      if (compare_with_joint && !joint.estimates.empty()) {
        double sq = 0.0;
        long n = 0;
        for (size_t k = static_cast<size_t>(0.5 / kCycle); k < std::min(r.estimates.size(), joint.estimates.size()); ++k) {
          for (Eigen::Index i = 0; i < r.estimates[k].size() / 6; ++i) {
            sq += (r.estimates[k].segment<3>(6 * i) - joint.estimates[k].segment<3>(6 * i)).squaredNorm();
            ++n;
          }
        }
        vs_joint = n ? 1000.0 * std::sqrt(sq / n) : std::nan("");
      }
      nlohmann::json j{{"name", w.name},
                       {"method", filter::method_name(m)},
                       {"structure", m == Method::Joint ? "joint" : "decoupled"},
                       {"users", w.users},
                       {"schedule", w.broadcast ? "broadcast 30 Hz per transmitter, heard by all" : "all pairs every cycle"},
                       {"measurements_per_s", r.measurements_per_s},
                       {"cycle_us_median", r.cycle_us_median},
                       {"cycles_measured", r.cycles},
                       {"dense_cycle_us_median", dense_us},
                       {"dense_cycles_measured", dense_cycles},
                       {"dense_rms_mm", std::isnan(dense_rms) ? nlohmann::json(nullptr) : nlohmann::json(dense_rms)},
                       {"dense_estimated_from_flops", dense_estimated},
                       {"speedup_vs_dense", dense_us / r.cycle_us_median},
                       {"realtime_factor", r.realtime_factor},
                       {"rms_mm", r.rms_mm},
                       {"rms_mm_vs_joint", std::isnan(vs_joint) ? nlohmann::json(nullptr) : nlohmann::json(vs_joint)},
                       {"rms_ratio_to_joint", compare_with_joint ? nlohmann::json(r.rms_mm / joint.rms_mm) : nlohmann::json(nullptr)}};
      out["workloads"].push_back(j);
      std::printf("%-8s %-11s %5d %10.0f %12.1f %13.0f%s %9.1f %10.2f %8.3f %10.3f %9.3f\n", w.name.c_str(),
                  filter::method_name(m), w.users, r.measurements_per_s, r.cycle_us_median, dense_us,
                  dense_estimated ? "~" : " ", dense_us / r.cycle_us_median, r.realtime_factor, r.rms_mm, vs_joint,
                  dense_rms);
      std::fflush(stdout);
    }
    if (w.broadcast && cores > 1) {
      // The same ms-comocap run on worker threads (one per core): the users' updates of a step
      // are split across them. Same cycles (no wall budget cut), so the states must be identical.
      Workload fixed = w;
      const unsigned threads = std::min(cores, 4u);
      FastResult one = run_fast(fixed, Method::MsComocap, 1e9, false);
      FastResult many = run_fast(fixed, Method::MsComocap, 1e9, false, Structure::Decoupled, threads);
      const bool identical = one.cycles == many.cycles && one.final_state == many.final_state;
      nlohmann::json j{{"name", w.name},
                       {"method", "ms-comocap"},
                       {"threads", threads},
                       {"cycle_us_median_one_thread", one.cycle_us_median},
                       {"cycle_us_median", many.cycle_us_median},
                       {"realtime_factor_one_thread", one.realtime_factor},
                       {"realtime_factor", many.realtime_factor},
                       {"speedup_vs_one_thread", one.cycle_us_median / many.cycle_us_median},
                       {"identical_to_one_thread", identical}};
      out["threaded"].push_back(j);
      std::printf("%-8s %-11s %5d %10.0f %12.1f %14s %9s %10.2f  (%u threads: %.2f x one thread's %.1f us; results %s)\n",
                  w.name.c_str(), "ms-comocap", w.users, many.measurements_per_s, many.cycle_us_median, "-", "-",
                  many.realtime_factor, threads, one.cycle_us_median / many.cycle_us_median, one.cycle_us_median,
                  identical ? "identical" : "DIFFER");
      std::fflush(stdout);
    }
    if (w.name == "paper") {
      // ms-comocap's accuracy against the share of ranges it keeps (the paper keeps 2/3): what
      // the selection costs, next to the information it leaves out.
      for (double fraction : {0.5, 2.0 / 3.0, 0.8, 0.9, 0.95, 1.0}) {
        FastResult r = run_fast(w, Method::MsComocap, 60.0, false, Structure::Decoupled, 0, fraction);
        out["selection_fraction"].push_back({{"fraction", fraction},
                                             {"cycle_us_median", r.cycle_us_median},
                                             {"kept_share", r.kept_share},
                                             {"rms_mm", r.rms_mm},
                                             {"rms_ratio_to_joint", r.rms_mm / joint.rms_mm}});
        std::printf("%-8s %-11s %5d %10.0f %12.1f %14s %9s %10.2f %8.3f  (fraction %.2f keeps %.0f %% of the ranges: %+.1f %% rms vs joint)\n",
                    w.name.c_str(), "ms-comocap", w.users, r.measurements_per_s, r.cycle_us_median, "-", "-",
                    r.realtime_factor, r.rms_mm, fraction, 100.0 * r.kept_share, 100.0 * (r.rms_mm / joint.rms_mm - 1.0));
      }
      // The paper's own covariance structure (aggregate, scalar updates), for comparison.
      for (Method m : {Method::Comocap, Method::MsComocap}) {
        FastResult r = run_fast(w, m, 60.0, false, Structure::Aggregate);
        nlohmann::json j{{"name", w.name},         {"method", filter::method_name(m)},
                         {"structure", "aggregate"}, {"users", w.users},
                         {"measurements_per_s", r.measurements_per_s},
                         {"cycle_us_median", r.cycle_us_median},
                         {"realtime_factor", r.realtime_factor},
                         {"rms_mm", r.rms_mm},
                         {"rms_ratio_to_joint", r.rms_mm / joint.rms_mm}};
        out["aggregate_structure"].push_back(j);
        std::printf("%-8s %-11s %5d %10.0f %12.1f %14s %9s %10.2f %8.3f  (aggregate structure)\n", w.name.c_str(),
                    filter::method_name(m), w.users, r.measurements_per_s, r.cycle_us_median, "-", "-",
                    r.realtime_factor, r.rms_mm);
      }
    }
  }

  // Scaling: cost per simulated second against users, broadcast schedule, 8 anchors.
  std::printf("\nscaling (broadcast, cost = wall seconds per simulated second)\n");
  nlohmann::json scaling = nlohmann::json::object();
  for (Method m : {Method::MsComocap, Method::Comocap}) {
    if (!only.empty() && only != "scaling") break;
    std::vector<double> lx, ly;
    nlohmann::json points = nlohmann::json::array();
    for (int users : {2, 4, 8, 16}) {
      Workload w{"sweep", users, 8, true, 0.25 * (quick ? 0.5 : 1.0), {m}};
      FastResult r = run_fast(w, m, 30.0, false);
      const double cost = 1.0 / r.realtime_factor;
      lx.push_back(std::log(users));
      ly.push_back(std::log(cost));
      points.push_back({{"users", users}, {"cost_s_per_s", cost}, {"measurements_per_s", r.measurements_per_s}});
      std::printf("  %-11s users %2d  cost %.4f s/s  (%.0f measurements/s)\n", filter::method_name(m), users, cost,
                  r.measurements_per_s);
    }
    const double mx = std::accumulate(lx.begin(), lx.end(), 0.0) / lx.size(), my = std::accumulate(ly.begin(), ly.end(), 0.0) / ly.size();
    double sxy = 0, sxx = 0;
    for (size_t i = 0; i < lx.size(); ++i) {
      sxy += (lx[i] - mx) * (ly[i] - my);
      sxx += (lx[i] - mx) * (lx[i] - mx);
    }
    scaling[filter::method_name(m)] = {{"exponent", sxy / sxx}, {"points", points}};
    std::printf("  %-11s scaling exponent %.2f\n", filter::method_name(m), sxy / sxx);
  }
  out["scaling_exponent"] = scaling;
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

const tool::Register kBenchFilter("bench", "filter", "filter speed and scale against a dense textbook EKF",
                                  [](CLI::App& app) {
                                    auto o = std::make_shared<Options>();
                                    app.add_option("--json", o->json, "write the results as JSON");
                                    app.add_flag("--quick", o->quick, "short runs (a smoke test, not for figures)");
                                    app.add_option("--only", o->only, "run one part: paper, room8, arena16 or scaling")
                                        ->check(CLI::IsMember({"paper", "room8", "arena16", "scaling"}));
                                    app.add_flag("--skip-dense", o->skip_dense, "do not run the dense baseline (for profiling the fast filter)");
                                    return std::function<int()>([o] { return run(o->json, o->quick, o->only, o->skip_dense); });
                                  });

}  // namespace
}  // namespace comocap::bench
