// `comocap bench consistency`: does every method's reported covariance cover its error on scenes
// its design never saw? The filter's designs (the decoupled structure's inter-user fusion weight,
// the held-mode covariance) were chosen on the DESIGN set: `bench paper` (seeds 1 and 2),
// tests/filter/tracker_test.cpp's `Consistency` (seeds 1000-1023) and `bench stress` (seeds 1-3).
// This command scores every method on an EVALUATION set disjoint from it: synthetic walkers of
// 3, 4 and 8 people and the CMU pair, all pairs or acoustic broadcast, 13 or 8 transceivers per
// person, seeds 101-105. Per case and method: the position NEES of each body transceiver (3 dof)
// with the covariance the tracker reports (held modes included), averaged over the independent
// seeds at each scored time (ANEES), against the two-sided 95 % chi-square bounds of that average.
// Definitions: docs/consistency.md. Deterministic (apart from the timings).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.hpp"
#include "filter/tracker.hpp"
#include "lab/bench_scene.hpp"
#include "lab/evaluate.hpp"
#include "lab/handshake.hpp"
#include "motion/motion.hpp"
#include "motion/placement.hpp"
#include "sim/scenario.hpp"

namespace {

namespace sim = comocap::sim;
namespace filter = comocap::filter;
using comocap::Status;
using comocap::tool::kExitOk;
using nlohmann::json;

// ---- the evaluation set (fixed before any run; docs/consistency.md) ----------------------------

constexpr double kRateHz = 120.0;    // measurement cycles per second (the paper's)
constexpr double kNoiseMm = 2.0;     // range noise sigma
constexpr double kSettleS = 0.5;     // frames before this are not scored
constexpr double kProbability = 0.95;
constexpr double kMinInside = 0.90;  // the verdict's floor on the fraction of ANEES inside (95 % expected)
constexpr double kContactM = 0.12;   // the CMU pair's wrist contact, as in bench paper
const uint64_t kSeeds[] = {101, 102, 103, 104, 105};

// The design set: the seeds the filter's designs were tried on, which the evaluation must avoid.
struct DesignScene {
  const char* scene;
  uint64_t first, last;
};
const DesignScene kDesign[] = {{"bench paper (CMU pair, 13 per person)", 1, 2},
                               {"tests/filter/tracker_test.cpp Consistency (2 x 4 synthetic)", 1000, 1023},
                               {"bench stress (CMU pair 8 per person, walkers2/3 fast arms)", 1, 3}};

const char* kMethods[] = {"comocap", "ms-comocap", "env-only", "joint"};

struct CaseSpec {
  std::string motion;  // "cmu-pair" or "walkers"
  int users = 2, per_user = 13;
  sim::Timing timing = sim::Timing::AllPairs;
  double seconds = 0;  // walkers: the duration (the CMU pair: its clip)
  bool quick = false;  // also in --quick
  bool joint = true;   // joint runs here (without --joint-everywhere)
  std::string role;    // what the case varies from the base
};

// One factor at a time from the base (walkers3, 13 per person, all pairs), then the CMU pair and
// a few crossings. --quick runs the cases marked quick, with the same seeds: their rows are the
// full run's rows (scripts/update-consistency-doc.sh --check compares them).
std::vector<CaseSpec> case_list(bool quick) {
  using T = sim::Timing;
  const std::vector<CaseSpec> all = {
      {"walkers", 3, 13, T::AllPairs, 2.0, false, true, "base"},
      {"walkers", 4, 13, T::AllPairs, 2.0, false, false, "users"},
      {"walkers", 8, 13, T::AllPairs, 2.0, false, false, "users"},
      {"walkers", 3, 8, T::AllPairs, 2.0, true, true, "transceivers"},
      {"walkers", 3, 13, T::Broadcast, 2.0, false, true, "timing"},
      {"walkers", 3, 8, T::Broadcast, 2.0, true, true, "timing x transceivers"},
      {"cmu-pair", 2, 13, T::AllPairs, 0.0, true, true, "motion (the paper scene, new seeds)"},
      {"cmu-pair", 2, 8, T::AllPairs, 0.0, false, true, "motion x transceivers"},
      {"cmu-pair", 2, 13, T::Broadcast, 0.0, false, true, "motion x timing"},
  };
  std::vector<CaseSpec> out;
  for (const auto& c : all) {
    if (!quick || c.quick) out.push_back(c);
  }
  return out;
}

std::string case_name(const CaseSpec& c) {
  const std::string m = c.motion == "walkers" ? "walkers" + std::to_string(c.users) : c.motion;
  return m + "/" + std::to_string(c.per_user) + "/" + (c.timing == sim::Timing::AllPairs ? "all-pairs" : "broadcast");
}

struct ConsistencyArgs {
  std::string json_path, markdown_path;
  std::vector<std::string> only;  // --case: these cases alone
  bool quick = false, joint_everywhere = false;
  double speed_of_sound = 343.0;  // of the broadcast cases' flights (a diagnosis: a large value removes them)
};

int fail(const Status& s) { return comocap::tool::exit_for("comocap bench consistency", s); }

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double get(const json& j, const char* k) { return j.contains(k) && j[k].is_number() ? j[k].get<double>() : NAN; }

// The chi-square quantile for k dof at probability p: Wilson-Hilferty (relative error below 0.2 %
// from 10 dof on), with the standard-normal quantile by bisection on erfc.
double chi2_quantile(double k, double p) {
  double lo = -10, hi = 10;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi), c = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - c + z * std::sqrt(c), 3.0);
}

// ---- runs ------------------------------------------------------------------------------------

// One method over the seeds of a case: per scored time and body transceiver, the sum over seeds
// of the NEES (and how many seeds gave one), per (seed, scored time) the flag, and the error sums.
struct MethodAcc {
  std::vector<double> nees_sum;  // scored frames x body
  std::vector<int> nees_n;
  std::vector<unsigned char> flagged;  // seeds x scored frames
  std::vector<double> seed_nees;       // per seed: mean over its scored transceiver-frames
  double sq = 0, seconds = 0, flagged_nees = 0, unflagged_nees = 0;
  long n = 0, unscored = 0, flagged_n = 0, unflagged_n = 0;
  double used = 0;
};

Status make_motion(const CaseSpec& c, const sim::Placement& placement, sim::MotionSet* motion, sim::Layout* layout,
                   std::string* source) {
  if (c.motion == "cmu-pair") {
    COMOCAP_RETURN_IF_ERROR(comocap::lab::cmu_handshake_motion(COMOCAP_SOURCE_DIR "/samples/data/mocap/cmu", placement, kContactM, motion));
    *source = "samples/data/mocap/cmu/18_01.bvh + 19_01.bvh, right wrists aligned to 0.12 m (bench paper's scene)";
    return sim::make_layout("room4", layout);
  }
  COMOCAP_RETURN_IF_ERROR(comocap::bench::walkers_motion(c.users, c.seconds, kRateHz, placement, motion));
  *layout = comocap::bench::walkers_layout(4);
  *source = "synthetic walkers of bench filter (lab/bench_scene.hpp), sampled at 120 Hz";
  return Status::ok();
}

// joint where a case does not run it: its dense scalar updates cost O(N^2) per range and there are
// O(N^2) ranges per cycle; on this 2-core machine walkers8 (64 body transceivers, 8 per person,
// 2 s, 5 seeds) took 164 s of joint alone.
constexpr const char* kJointSkipped =
    "not run on this case (more than 40 body transceivers: joint costs O(N^4) per cycle); --joint-everywhere runs it";

Status run_case(const CaseSpec& spec, const sim::Placement& placement, const std::vector<uint64_t>& seeds,
                bool joint_everywhere, double speed_of_sound, json* out) {
  sim::MotionSet motion;
  sim::Layout layout;
  std::string source;
  COMOCAP_RETURN_IF_ERROR(make_motion(spec, placement, &motion, &layout, &source));
  const bool broadcast = spec.timing == sim::Timing::Broadcast;
  sim::EvalSetup setup;
  setup.settle_s = kSettleS;
  setup.keep_nees = true;
  setup.start_from_truth = false;  // four room transceivers in general position: it multilaterates
  // Broadcast: a step per measurement cycle (as bench filter and bench schedule run it). The
  // decoupled step linearises each range at its own time within the step; joint applies each at
  // the step's time.
  setup.config.group_window = broadcast ? 1.0 / kRateHz : 0.0;

  json c;
  c["name"] = case_name(spec);
  c["motion"] = spec.motion;
  c["role"] = spec.role;
  c["source"] = source;
  c["users"] = motion.users.size();
  c["transceivers_per_user"] = motion.users[0].points.size();
  c["timing"] = broadcast ? "broadcast" : "all-pairs";
  c["group_window_s"] = setup.config.group_window;
  c["layout"] = layout.name;
  c["environment_transceivers"] = layout.transceivers.size();
  c["duration_s"] = motion.duration();
  c["seeds"] = seeds;
  auto runs = [&](size_t mi) { return spec.joint || joint_everywhere || std::string(kMethods[mi]) != "joint"; };

  std::vector<MethodAcc> acc(std::size(kMethods));
  long scored = -1;
  size_t nb = 0;
  for (uint64_t seed : seeds) {
    sim::ScenarioOptions so;
    so.rate_hz = kRateHz;
    so.noise_sigma_m = kNoiseMm / 1000.0;
    so.seed = seed;
    so.timing = spec.timing;
    so.speed_of_sound = speed_of_sound;
    COMOCAP_RETURN_IF_ERROR(so.validate());
    std::unique_ptr<sim::Scenario> sc;
    COMOCAP_RETURN_IF_ERROR(sim::Scenario::create(motion, layout, so, &sc));
    nb = sc->body_ids().size();
    for (size_t mi = 0; mi < std::size(kMethods); ++mi) {
      if (!runs(mi)) continue;
      filter::method_from_name(kMethods[mi], &setup.config.method);
      sim::EvalResult r;
      COMOCAP_RETURN_IF_ERROR(sim::evaluate(sc.get(), setup, &r));
      const auto& t = r.series.t;
      size_t first = 0;
      while (first < t.size() && t[first] < kSettleS - 1e-9) ++first;
      const long frames = static_cast<long>(t.size() - first);
      if (scored < 0) scored = frames;
      if (frames != scored) return {COMOCAP_ERROR_RUNTIME_FAILURE, c["name"].get<std::string>() + ": seeds differ in frames"};
      MethodAcc& a = acc[mi];
      a.nees_sum.resize(static_cast<size_t>(frames) * nb, 0.0);
      a.nees_n.resize(static_cast<size_t>(frames) * nb, 0);
      double seed_sum = 0;
      long seed_n = 0;
      for (size_t k = first; k < t.size(); ++k) {
        const bool flag = r.series.flagged[k] != 0;
        a.flagged.push_back(flag ? 1 : 0);
        for (size_t i = 0; i < nb; ++i) {
          const double v = r.series.nees[k * nb + i];
          if (!std::isfinite(v)) continue;
          const size_t at = (k - first) * nb + i;
          a.nees_sum[at] += v;
          ++a.nees_n[at];
          seed_sum += v;
          ++seed_n;
          (flag ? a.flagged_nees : a.unflagged_nees) += v;
          ++(flag ? a.flagged_n : a.unflagged_n);
        }
      }
      a.seed_nees.push_back(seed_n ? seed_sum / seed_n : NAN);
      const long n = frames * static_cast<long>(nb) - r.unscored;
      a.sq += r.rms_mm * r.rms_mm * static_cast<double>(n);
      a.n += n;
      a.unscored += r.unscored;
      a.seconds += r.seconds;
      a.used += r.measurements_per_cycle;
    }
  }
  const double S = static_cast<double>(seeds.size());
  const double lo = chi2_quantile(3.0 * S, 0.5 * (1.0 - kProbability)) / S;
  const double hi = chi2_quantile(3.0 * S, 0.5 * (1.0 + kProbability)) / S;
  c["frames_scored"] = scored;
  c["body_transceivers"] = nb;
  c["anees_bounds"] = {lo, hi};

  json jm = json::object();
  double seconds = 0;
  for (size_t mi = 0; mi < std::size(kMethods); ++mi) {
    if (!runs(mi)) {
      jm[kMethods[mi]] = {{"run", false}, {"inside", false}, {"verdict", "not run"}, {"reason", kJointSkipped}};
      continue;
    }
    const MethodAcc& a = acc[mi];
    long inside = 0, above = 0, below = 0, values = 0, incomplete = 0;
    double sum = 0;
    for (size_t at = 0; at < a.nees_sum.size(); ++at) {
      if (a.nees_n[at] != static_cast<int>(seeds.size())) {
        ++incomplete;  // some seed had no estimate or no positive definite covariance there
        continue;
      }
      const double anees = a.nees_sum[at] / S;
      ++values;
      sum += anees;
      inside += anees >= lo && anees <= hi ? 1 : 0;
      above += anees > hi ? 1 : 0;
      below += anees < lo ? 1 : 0;
    }
    long flagged = 0;
    for (unsigned char f : a.flagged) flagged += f;
    const double mean = values ? sum / values : NAN;
    const double fin = values ? static_cast<double>(inside) / values : NAN;
    std::string verdict;
    if (!values) {
      verdict = "missed: no NEES";
    } else if (mean >= lo && mean <= hi && fin >= kMinInside) {
      verdict = "inside";
    } else if (mean > hi) {
      verdict = "missed: over-confident";
    } else if (mean < lo) {
      verdict = "missed: conservative";
    } else {
      verdict = "missed: dispersed";  // the mean inside, too many ANEES outside on either side
    }
    json r;
    r["run"] = true;
    r["rms_mm"] = num(a.n ? std::sqrt(a.sq / a.n) : NAN);
    r["nees_mean"] = num(mean);
    r["nees_mean_per_seed"] = json::array();
    for (double v : a.seed_nees) r["nees_mean_per_seed"].push_back(num(v));
    r["anees_values"] = values;
    r["anees_incomplete"] = incomplete;
    r["fraction_inside"] = num(fin);
    r["fraction_above"] = num(values ? static_cast<double>(above) / values : NAN);
    r["fraction_below"] = num(values ? static_cast<double>(below) / values : NAN);
    r["flagged_fraction"] = a.flagged.empty() ? 0.0 : static_cast<double>(flagged) / static_cast<double>(a.flagged.size());
    r["nees_mean_flagged"] = num(a.flagged_n ? a.flagged_nees / a.flagged_n : NAN);
    r["nees_mean_unflagged"] = num(a.unflagged_n ? a.unflagged_nees / a.unflagged_n : NAN);
    r["verdict"] = verdict;
    r["inside"] = verdict == "inside";
    r["unscored"] = a.unscored;
    r["measurements_per_cycle"] = a.used / S;
    r["tracker_seconds"] = a.seconds;
    seconds += a.seconds;
    jm[kMethods[mi]] = r;
  }
  c["methods"] = jm;
  c["tracker_seconds"] = seconds;
  *out = std::move(c);
  return Status::ok();
}

// ---- output ----------------------------------------------------------------------------------

std::string fmt(double v, int prec) {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// One row of the results table: a function of the case alone (no timings), so that --quick's rows
// are the full run's rows.
std::string result_row(const json& c, const char* m) {
  const json& r = c["methods"][m];
  const bool in = r["inside"].get<bool>();
  std::ostringstream o;
  if (!r["run"].get<bool>()) {
    o << "| " << c["name"].get<std::string>() << " | " << m << " | | | | | | | | not run |\n";
    return o.str();
  }
  o << "| " << c["name"].get<std::string>() << " | " << m << " | " << fmt(get(r, "rms_mm"), 3) << " | "
    << fmt(get(r, "nees_mean"), 2) << " | " << fmt(c["anees_bounds"][0].get<double>(), 2) << "-"
    << fmt(c["anees_bounds"][1].get<double>(), 2) << " | " << fmt(100.0 * get(r, "fraction_inside"), 1) << " | "
    << fmt(100.0 * get(r, "fraction_above"), 1) << " | " << fmt(100.0 * get(r, "fraction_below"), 1) << " | "
    << fmt(100.0 * get(r, "flagged_fraction"), 1) << " | " << (in ? "inside" : "**" + r["verdict"].get<std::string>() + "**")
    << " |\n";
  return o.str();
}

// The Markdown tables of docs/consistency.md, from the JSON alone.
std::string markdown(const json& j) {
  std::ostringstream o;
  o << "Cases (sigma " << fmt(get(j, "noise_mm"), 1) << " mm, " << fmt(get(j, "rate_hz"), 0) << " Hz, seeds";
  for (const auto& s : j["seeds"]) o << " " << s.get<uint64_t>();
  o << ", scored from " << fmt(get(j, "settle_s"), 1) << " s):\n\n"
    << "| case | varies | users | per person | timing | room | s | scored frames |\n"
    << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& c : j["cases"]) {
    o << "| " << c["name"].get<std::string>() << " | " << c["role"].get<std::string>() << " | " << c["users"].get<int>()
      << " | " << c["transceivers_per_user"].get<int>() << " | " << c["timing"].get<std::string>() << " | "
      << c["layout"].get<std::string>() << " | " << fmt(get(c, "duration_s"), 2) << " | "
      << c["frames_scored"].get<long>() << " |\n";
  }
  o << "\n| case | method | rms mm | NEES mean | 95 % bounds | inside % | above % | below % | flagged % | verdict |\n"
    << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& c : j["cases"]) {
    for (const char* m : kMethods) o << result_row(c, m);
  }
  const json& s = j["summary"];
  o << "\nInside: " << s["inside"].get<int>() << " of " << s["runs"].get<int>() << " case-method pairs.";
  if (!s["missed"].empty()) {
    o << " Missed:";
    bool first = true;
    for (const auto& m : s["missed"]) {
      o << (first ? " " : "; ") << m["case"].get<std::string>() << " " << m["method"].get<std::string>() << " (NEES "
        << fmt(get(m, "nees_mean"), 2) << ", " << fmt(100.0 * get(m, "fraction_inside"), 1) << " % inside)";
      first = false;
    }
    o << ".";
  }
  o << "\n";
  return o.str();
}

json summary(const json& cases) {
  json missed = json::array();
  int runs = 0, inside = 0;
  for (const auto& c : cases) {
    for (const char* m : kMethods) {
      const json& r = c["methods"][m];
      if (!r["run"].get<bool>()) continue;
      ++runs;
      if (r["inside"].get<bool>()) {
        ++inside;
      } else {
        missed.push_back({{"case", c["name"]}, {"method", m}, {"verdict", r["verdict"]}, {"nees_mean", r["nees_mean"]},
                          {"fraction_inside", r["fraction_inside"]}});
      }
    }
  }
  return {{"runs", runs}, {"inside", inside}, {"missed", missed}};
}

int run_consistency(const ConsistencyArgs& a) {
  const auto wall0 = std::chrono::steady_clock::now();
  const std::vector<uint64_t> seeds(std::begin(kSeeds), std::end(kSeeds));
  for (uint64_t s : seeds) {
    for (const auto& d : kDesign) {
      if (s >= d.first && s <= d.last) {
        return fail({COMOCAP_ERROR_RUNTIME_FAILURE, "seed " + std::to_string(s) + " belongs to the design set (" + d.scene + ")"});
      }
    }
  }
  sim::Placement upper;
  if (Status s = sim::load_placement_json(COMOCAP_SOURCE_DIR "/tools/comocap/data/upper_body_8.json", &upper); !s) {
    return fail(s);
  }
  const sim::Placement full = sim::default_placement();
  const filter::TrackerConfig defaults;

  json j;
  j["quick"] = a.quick;
  j["rate_hz"] = kRateHz;
  j["noise_mm"] = kNoiseMm;
  j["settle_s"] = kSettleS;
  j["seeds"] = seeds;
  json design = json::array();
  for (const auto& d : kDesign) design.push_back({{"scene", d.scene}, {"seeds", {d.first, d.last}}});
  j["design_set"] = design;
  j["placements"] = {{"13", "the default placement (the paper's Figure 2)"},
                     {"8", "tools/comocap/data/upper_body_8.json"}};
  j["tracker"] = {{"process_noise_q", defaults.process_noise_q}, {"gate_chi2", defaults.gate_chi2},
                  {"structure", "decoupled (comocap, ms-comocap, env-only); joint keeps every block"},
                  {"initialisation", "multilateration by the tracker"}};
  j["statistic"] = {
      {"nees", "per body transceiver and frame: e^T P^-1 e of the position error (3 dof) with the covariance the tracker reports (estimate(): the filter's plus the held modes while a group is weakly anchored)"},
      {"anees", "per scored time and transceiver: the NEES averaged over the seeds (independent runs): chi-square(3 S) / S when consistent"},
      {"anees_bounds", "two-sided 95 % bounds of that average: chi2_quantile(3 S, 0.025) / S and chi2_quantile(3 S, 0.975) / S (Wilson-Hilferty)"},
      {"nees_mean", "mean of the ANEES over scored times and transceivers (= the mean NEES over seeds, scored frames and transceivers); 3 when consistent"},
      {"fraction_inside", "of the ANEES values, inside the bounds (0.95 expected when consistent; times and transceivers are correlated, so this is not a count of independent trials)"},
      {"verdict", "inside: nees_mean inside the bounds and fraction_inside >= 0.90; otherwise missed: over-confident (nees_mean above the bounds), conservative (below them) or dispersed (nees_mean inside, fraction_inside below 0.90: the covariance too small at some times and too large at others)"},
      {"flagged_fraction", "of the (seed, scored time) frames, those where the tracker reported some user's translation or rotation unobservable; kept in the verdict (the reported covariance holds the held modes), their NEES also given apart"},
      {"rms_mm", "RMS of the position error over seeds, scored frames and body transceivers"}};

  std::vector<CaseSpec> specs;
  for (const CaseSpec& spec : case_list(a.quick && a.only.empty())) {
    if (a.only.empty() || std::find(a.only.begin(), a.only.end(), case_name(spec)) != a.only.end()) specs.push_back(spec);
  }
  if (specs.size() < std::max<size_t>(a.only.size(), 1)) {
    std::string names;
    for (const CaseSpec& spec : case_list(false)) names += " " + case_name(spec);
    return fail({COMOCAP_ERROR_INVALID_ARGUMENT, "--case: the cases are" + names});
  }
  j["only"] = a.only;
  j["joint_everywhere"] = a.joint_everywhere;
  j["speed_of_sound_mps"] = a.speed_of_sound;
  json cases = json::array();
  double tracker_seconds = 0;
  for (const CaseSpec& spec : specs) {
    json c;
    if (Status s = run_case(spec, spec.per_user == 13 ? full : upper, seeds, a.joint_everywhere, a.speed_of_sound, &c); !s) return fail(s);
    tracker_seconds += c["tracker_seconds"].get<double>();
    std::fprintf(stderr, "bench consistency: %s done (%.1f s of trackers)\n", c["name"].get<std::string>().c_str(),
                 c["tracker_seconds"].get<double>());
    cases.push_back(std::move(c));
  }
  j["cases"] = cases;
  j["summary"] = summary(cases);
  j["tracker_seconds"] = tracker_seconds;
  j["wall_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  if (Status s = comocap::tool::write_results(a.json_path, j.dump(1) + "\n", a.markdown_path,
                                              a.markdown_path.empty() ? std::string() : markdown(j));
      !s) {
    return fail(s);
  }

  std::printf("bench consistency: %zu cases x %zu seeds (%llu-%llu), sigma %.1f mm, %.0f Hz%s\n", cases.size(),
              seeds.size(), static_cast<unsigned long long>(seeds.front()), static_cast<unsigned long long>(seeds.back()),
              kNoiseMm, kRateHz, a.quick ? " (quick)" : "");
  std::printf("%-26s %-11s %8s %7s %11s %7s %6s %6s %6s  %s\n", "case", "method", "rms_mm", "nees", "bounds", "inside%",
              "above%", "below%", "flag%", "verdict");
  for (const auto& c : cases) {
    for (const char* m : kMethods) {
      const json& r = c["methods"][m];
      if (!r["run"].get<bool>()) {
        std::printf("%-26s %-11s %s\n", c["name"].get<std::string>().c_str(), m, "not run");
        continue;
      }
      std::printf("%-26s %-11s %8.3f %7.2f %5.2f-%5.2f %7.1f %6.1f %6.1f %6.1f  %s\n", c["name"].get<std::string>().c_str(), m,
                  get(r, "rms_mm"), get(r, "nees_mean"), c["anees_bounds"][0].get<double>(),
                  c["anees_bounds"][1].get<double>(), 100.0 * get(r, "fraction_inside"), 100.0 * get(r, "fraction_above"),
                  100.0 * get(r, "fraction_below"), 100.0 * get(r, "flagged_fraction"), r["verdict"].get<std::string>().c_str());
    }
  }
  std::printf("inside %d of %d; %.1f s wall (trackers %.1f s)\n", j["summary"]["inside"].get<int>(),
              j["summary"]["runs"].get<int>(), j["wall_seconds"].get<double>(), tracker_seconds);
  return kExitOk;
}

const comocap::tool::Register kBenchConsistency(
    "bench", "consistency", "every method's NEES against its 95 % bounds on scenes disjoint from the design set",
    [](CLI::App& sub) {
      auto a = std::make_shared<ConsistencyArgs>();
      sub.add_option("--json", a->json_path, "write the results here")->required();
      sub.add_option("--markdown", a->markdown_path, "write the docs tables (Markdown, from the JSON) here");
      sub.add_flag("--quick", a->quick, "three of the cases (rows as in the full run), the same seeds");
      sub.add_flag("--joint-everywhere", a->joint_everywhere, "run joint on the large rooms too (minutes)");
      sub.add_option("--speed-of-sound", a->speed_of_sound,
                     "m/s, for the broadcast cases' flights (default 343; to diagnose the time of flight's part)");
      sub.add_option("--case", a->only, "run only this case (repeatable; names as in the tables)");
      return std::function<int()>([a] { return run_consistency(*a); });
    });

}  // namespace
