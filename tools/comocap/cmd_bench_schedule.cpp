// `comocap bench schedule [--json FILE] [--quick]`: transmitter scheduling by expected
// information gain against round-robin at the same slot budget (one firing per slot, heard by
// every receiver), in a room of 8 users x 13 transceivers + 8 anchors tracked by ms-comocap.
// It prints what it measured; no target is asserted.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "filter/schedule.hpp"
#include "filter/tracker.hpp"
#include "lab/bench_scene.hpp"
#include "run_info.hpp"

namespace comocap::bench {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kSigma = 0.002, kCycle = 1.0 / 120.0, kWarmUp = 0.5;

enum class Policy { RoundRobin, InfoGainChain, InfoGainSum };
const char* policy_name(Policy p) {
  switch (p) {
    case Policy::RoundRobin: return "round-robin";
    case Policy::InfoGainChain: return "info-gain";
    case Policy::InfoGainSum: return "info-gain-sum";
  }
  return "?";
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

struct RunResult {
  double rms_mm = 0, worst_rms_mm = 0, decision_us = 0, decision_per_slot_us = 0;
  double tracker_cycle_us = 0;  // push + advance of one cycle, for scale
  double anchor_share = 0;      // fraction of firings by room anchors
  long firings = 0, anchor_firings = 0;
};

RunResult run_one(Policy policy, double slots_per_s, uint64_t seed, double duration_s) {
  Room room = make_room(8, 8);
  filter::TrackerConfig c;
  c.method = filter::Method::MsComocap;
  c.group_window = kCycle;
  c.default_range_sigma = kSigma;
  std::unique_ptr<filter::Tracker> t = started_tracker(room, c);
  std::vector<Vec3> p;
  std::unique_ptr<filter::Scheduler> scheduler;
  Status s = filter::Scheduler::create(*t, &scheduler);
  if (!s) throw std::runtime_error(s.message());

  const size_t nb = room.body_ids.size(), nt = nb + room.env_ids.size();
  std::vector<uint32_t> all_ids(room.body_ids);
  all_ids.insert(all_ids.end(), room.env_ids.begin(), room.env_ids.end());
  std::vector<size_t> index_of_slot;
  std::vector<filter::ScheduledFiring> plan(static_cast<size_t>(std::ceil(slots_per_s * kCycle)) + 2);
  std::mt19937_64 rng(seed);
  std::vector<RangeMeasurement> ms;
  ms.reserve(1u << 16);
  std::vector<double> per_tx_sq(nb, 0.0), decision_us, tracker_us;
  long samples = 0, slot = 0;
  RunResult r;
  const int cycles = static_cast<int>(std::lround(duration_s / kCycle));
  // Round-robin starts at a seed-dependent transmitter so that seeds differ in phase too.
  const long rr_offset = static_cast<long>(seed % nt);
  for (int k = 0; k < cycles; ++k) {
    const double t0 = k * kCycle, t1 = (k + 1) * kCycle;
    // The slots whose firing time falls in [t0, t1).
    const long first = slot, last = static_cast<long>(std::ceil(t1 * slots_per_s - 1e-9)) - 1;
    const uint32_t count = static_cast<uint32_t>(std::max(0L, last - first + 1));
    ms.clear();
    if (count > 0 && policy != Policy::RoundRobin) {
      filter::ScheduleRequest q;
      q.slots = count;
      q.model = policy == Policy::InfoGainChain ? filter::GainModel::Chain : filter::GainModel::Sum;
      const auto start = Clock::now();
      s = scheduler->choose(q, plan.data(), plan.size());
      decision_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - start).count());
      if (!s) throw std::runtime_error(s.message());
    }
    for (uint32_t i = 0; i < count; ++i, ++slot) {
      const double tf = static_cast<double>(slot) / slots_per_s;
      size_t tx = 0;
      if (policy == Policy::RoundRobin) {
        tx = static_cast<size_t>((slot + rr_offset) % static_cast<long>(nt));
      } else {
        const uint32_t id = plan[i].id;
        tx = static_cast<size_t>(std::find(all_ids.begin(), all_ids.end(), id) - all_ids.begin());
      }
      fire_one(room, tx, tf, kSigma, rng, &ms);
      ++r.firings;
      r.anchor_firings += tx >= nb ? 1 : 0;
    }
    (void)t0;
    const auto start = Clock::now();
    for (const auto& m : ms) t->push_range(m);
    t->advance(t1);
    tracker_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - start).count());
    if (t1 >= kWarmUp) {
      truth_at(room, t1, &p);
      for (size_t i = 0; i < nb; ++i) {
        per_tx_sq[i] += (t->state().segment<3>(6 * static_cast<Eigen::Index>(i)) - p[i]).squaredNorm();
      }
      ++samples;
    }
  }
  double total = 0.0, worst = 0.0;
  for (double sq : per_tx_sq) {
    total += sq;
    worst = std::max(worst, sq);
  }
  r.rms_mm = 1000.0 * std::sqrt(total / (static_cast<double>(samples) * static_cast<double>(nb)));
  r.worst_rms_mm = 1000.0 * std::sqrt(worst / static_cast<double>(samples));
  r.decision_us = median(decision_us);
  r.decision_per_slot_us = r.decision_us / (slots_per_s * kCycle);
  r.tracker_cycle_us = median(tracker_us);
  r.anchor_share = static_cast<double>(r.anchor_firings) / static_cast<double>(std::max(1L, r.firings));
  return r;
}

int run(const std::string& json_path, bool quick) {
  // An unwritable output is bad input: refuse it before the runs, not after.
  std::ofstream json_file;
  if (!json_path.empty()) {
    json_file.open(json_path);
    if (!json_file) {
      std::fprintf(stderr, "bench schedule: cannot write %s\n", json_path.c_str());
      return tool::kExitBadInput;
    }
  }
  const std::vector<double> budgets = {500.0, 1000.0, 2000.0};
  const std::vector<uint64_t> seeds = quick ? std::vector<uint64_t>{1, 2} : std::vector<uint64_t>{1, 2, 3, 4, 5};
  const double duration = quick ? 0.75 : 2.0;
  const std::vector<Policy> policies = {Policy::RoundRobin, Policy::InfoGainChain, Policy::InfoGainSum};
  std::printf("comocap bench schedule: 8 users x 13 + 8 anchors (112 transceivers), ms-comocap, group window %.4f s,\n"
              "sigma %.1f mm, %zu seeds x %.2f s simulated, errors after %.1f s; medians over seeds\n",
              kCycle, kSigma * 1000, seeds.size(), duration, kWarmUp);
  std::printf("%8s %14s %9s %13s %10s %12s %8s %10s %12s %13s\n", "slots/s", "policy", "rms_mm", "worst_rms_mm",
              "rms_vs_rr", "worst_vs_rr", "anchors", "cycle_us", "decision_us", "per_slot_us");
  const auto run_start = Clock::now();
  nlohmann::json out;
  out["run"] = run_info();
  out["run"]["command"] = quick ? "bench schedule --quick" : "bench schedule";
  out["users"] = 8;
  out["transceivers"] = 112;
  out["method"] = "ms-comocap";
  out["group_window_s"] = kCycle;
  out["sigma_mm"] = kSigma * 1000;
  out["seeds"] = seeds;
  out["duration_s"] = duration;
  out["warm_up_s"] = kWarmUp;
  out["results"] = nlohmann::json::array();
  for (double budget : budgets) {
    double rr_rms = 0, rr_worst = 0;
    for (Policy policy : policies) {
      std::vector<double> rms, worst, dec, dec_slot, cycle, anchors;
      for (uint64_t seed : seeds) {
        const RunResult r = run_one(policy, budget, seed, duration);
        rms.push_back(r.rms_mm);
        worst.push_back(r.worst_rms_mm);
        cycle.push_back(r.tracker_cycle_us);
        anchors.push_back(r.anchor_share);
        if (policy != Policy::RoundRobin) {
          dec.push_back(r.decision_us);
          dec_slot.push_back(r.decision_per_slot_us);
        }
      }
      const double m_rms = median(rms), m_worst = median(worst);
      if (policy == Policy::RoundRobin) rr_rms = m_rms, rr_worst = m_worst;
      const double m_dec = median(dec), m_dec_slot = median(dec_slot), m_cycle = median(cycle),
                   m_anchors = median(anchors);
      std::printf("%8.0f %14s %9.3f %13.3f %10.3f %12.3f %8.2f %10.1f", budget, policy_name(policy), m_rms, m_worst,
                  m_rms / rr_rms, m_worst / rr_worst, m_anchors, m_cycle);
      if (policy == Policy::RoundRobin) {
        std::printf(" %12s\n", "-");
      } else {
        std::printf(" %12.1f %13.1f\n", m_dec, m_dec_slot);
      }
      std::fflush(stdout);
      out["results"].push_back({{"slots_per_s", budget},
                                {"policy", policy_name(policy)},
                                {"rms_mm_median", m_rms},
                                {"worst_transceiver_rms_mm_median", m_worst},
                                {"rms_mm_per_seed", rms},
                                {"worst_rms_mm_per_seed", worst},
                                {"rms_ratio_to_round_robin", m_rms / rr_rms},
                                {"worst_ratio_to_round_robin", m_worst / rr_worst},
                                {"anchor_firing_share_median", m_anchors},
                                {"tracker_cycle_us_median", m_cycle},
                                {"decision_us_median", policy == Policy::RoundRobin ? nlohmann::json(nullptr) : nlohmann::json(m_dec)},
                                {"decision_us_per_slot_median", policy == Policy::RoundRobin ? nlohmann::json(nullptr) : nlohmann::json(m_dec_slot)}});
    }
  }
  out["run"]["loadavg_end"] = load_average();
  out["run"]["wall_seconds"] = std::chrono::duration<double>(Clock::now() - run_start).count();
  if (!json_path.empty()) {
    json_file << out.dump(2) << "\n";
    json_file.close();
    if (!json_file) {
      std::fprintf(stderr, "bench schedule: writing %s failed\n", json_path.c_str());
      return tool::kExitFailure;
    }
    std::printf("wrote %s\n", json_path.c_str());
  }
  return tool::kExitOk;
}

struct Options {
  std::string json;
  bool quick = false;
};

const tool::Register kBenchSchedule("bench", "schedule",
                                    "transmitter scheduling by information gain against round-robin",
                                    [](CLI::App& app) {
                                      auto o = std::make_shared<Options>();
                                      app.add_option("--json", o->json, "write the results as JSON");
                                      app.add_flag("--quick", o->quick, "short runs (a smoke test, not for figures)");
                                      return std::function<int()>([o] { return run(o->json, o->quick); });
                                    });

}  // namespace
}  // namespace comocap::bench
