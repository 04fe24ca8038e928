// `comocap bench paper`: the seed paper's three experiments (accuracy, relative wrist error in the
// handshake, occlusion) on real motion capture, every method, with Cramér-Rao bounds, a JSON
// report, a terminal table and gnuplot figures like the paper's Figures 3-5.
#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.hpp"
#include "filter/tracker.hpp"
#include "lab/bounds.hpp"
#include "lab/evaluate.hpp"
#include "motion/motion.hpp"
#include "motion/placement.hpp"
#include "sim/scenario.hpp"

namespace {

namespace sim = comocap::sim;
namespace filter = comocap::filter;
using comocap::Status;
using comocap::tool::kExitBadInput;
using comocap::tool::kExitFailure;
using comocap::tool::kExitOk;

struct PaperArgs {
  std::string json_path, plots_dir, csv, env = "room4", wrists = "right_wrist", placement, timing = "all-pairs";
  std::vector<std::string> mocap;
  double noise_mm = 2.0, rate = 120.0, contact_m = 0.12, nlos = 0.0, nlos_mean_mm = 100.0, dropout = 0.0;
  uint64_t seed = 1;
  bool headset = false, body_occlusion = false;
};

int fail(const Status& s) { return comocap::tool::exit_for("comocap bench paper", s); }

double finite_or(double v) { return std::isfinite(v) ? v : -1.0; }
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Whether the tracker can multilaterate its own start: four or more environment transceivers
// in general position, all heard.
bool can_multilaterate(const sim::Layout& layout, bool occluded) {
  if (occluded || layout.transceivers.size() < 4) return false;
  comocap::Vec3 c = comocap::Vec3::Zero();
  for (const auto& e : layout.transceivers) c += e.position;
  c /= static_cast<double>(layout.transceivers.size());
  comocap::Mat3 s = comocap::Mat3::Zero();
  for (const auto& e : layout.transceivers) s += (e.position - c) * (e.position - c).transpose();
  Eigen::SelfAdjointEigenSolver<comocap::Mat3> es(s);
  return es.eigenvalues()(0) > 1e-3 * es.eigenvalues()(2);
}

struct Bounds {
  double crlb_mm = 0, pcrlb_mm = 0;
  int null_modes_max = 0;
  double seconds = 0;
};

Status compute_bounds(sim::Scenario* scenario, const filter::TrackerConfig& cfg, double settle, Bounds* out) {
  const auto t0 = std::chrono::steady_clock::now();
  sim::BoundCalculator calc(*scenario);
  calc.pcrlb_reset(cfg.process_noise_q, cfg.initial_position_sigma, cfg.initial_velocity_sigma);
  scenario->reset();
  double crlb_sum = 0, pcrlb_sq = 0;
  long frames = 0;
  while (scenario->step()) {
    const double t = scenario->time();
    calc.pcrlb_step(t, scenario->ranges(), scenario->fixes(), scenario->truth());
    if (t < settle - 1e-9) continue;
    const sim::SnapshotBound b = calc.snapshot(scenario->ranges(), scenario->fixes(), scenario->truth());
    crlb_sum += b.rms_m;
    out->null_modes_max = std::max(out->null_modes_max, b.null_modes);
    const double p = calc.pcrlb_rms_m();
    pcrlb_sq += p * p;
    ++frames;
  }
  out->crlb_mm = frames ? 1000.0 * crlb_sum / frames : NAN;
  out->pcrlb_mm = frames ? 1000.0 * std::sqrt(pcrlb_sq / frames) : NAN;
  out->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return Status::ok();
}

void write_series(const std::string& path, const sim::EvalSeries& s) {
  std::ofstream f(path);
  f << "# frame t_s wrist_true_m wrist_est_m err_mm shape_mm rel_err_mm wrist_dist_m\n";
  for (size_t i = 0; i < s.t.size(); ++i) {
    auto v = [](double x) { return std::isfinite(x) ? std::to_string(x) : std::string("NaN"); };
    f << i << ' ' << v(s.t[i]) << ' ' << v(s.wrist_true[i]) << ' ' << v(s.wrist_est[i]) << ' '
      << v(s.err_mm[i]) << ' ' << v(s.shape_mm[i]) << ' ' << v(s.rel_err_mm[i]) << ' '
      << v(s.wrist_dist_m[i]) << '\n';
  }
}

const char* kMethods[] = {"comocap", "ms-comocap", "env-only", "joint"};
const char* kColours[] = {"#d62728", "#2ca02c", "#1f77b4", "#9467bd"};

Status write_plots(const std::string& dir, const std::string& title) {
  const std::string d = dir + "/paper_data";
  std::ostringstream gp;
  gp << "set terminal pngcairo size 1400,520 font 'DejaVu Sans,11'\n"
     << "set datafile missing 'NaN'\nset grid\nset key top left\n";
  auto plot_methods = [&](const std::string& prefix, int ycol, const std::string& truth_col, bool with_joint) {
    std::string s = "plot ";
    if (!truth_col.empty()) s += "'" + d + "/" + prefix + "_comocap.dat' using 1:" + truth_col + " with lines lw 2 lc rgb 'black' title 'truth', ";
    for (int m = 0; m < (with_joint ? 4 : 3); ++m) {
      s += "'" + d + "/" + prefix + "_" + kMethods[m] + ".dat' using 1:" + std::to_string(ycol) +
           " with lines lw 1.5 lc rgb '" + kColours[m] + "' title '" + kMethods[m] + "'";
      s += m + 1 < (with_joint ? 4 : 3) ? ", " : "\n";
    }
    return s;
  };
  // Figure 3: A's right wrist along the approach axis, and the zoom window (frames 100-200).
  gp << "set output '" << dir << "/paper_fig3_wrist.png'\nset multiplot layout 1,2 title '" << title
     << ": person A right wrist along the approach axis'\n"
     << "set xlabel 'frame (120 Hz)'\nset ylabel 'position along approach axis (m)'\n"
     << "set object 1 rect from 100, graph 0 to 200, graph 1 fs empty border lc rgb 'gray40' dt 2\n"
     << plot_methods("base", 4, "3", false) << "unset object 1\nset xrange [100:200]\nset title 'zoom: frames 100-200'\n"
     << plot_methods("base", 4, "3", false) << "unset xrange\nunset title\nunset multiplot\n";
  // Figure 4: error over time; relative wrist error against the wrists' distance.
  gp << "set output '" << dir << "/paper_fig4_errors.png'\nset multiplot layout 1,2 title '" << title << "'\n"
     << "set logscale y\nset xlabel 'frame (120 Hz)'\nset ylabel 'RMS error over body transceivers (mm)'\n"
     << "set title 'absolute error'\n" << plot_methods("base", 5, "", true)
     << "set title 'relative right-wrist error (B - A) against distance'\nset xlabel 'true wrist distance (m)'\n"
     << "set ylabel 'error of the wrist-to-wrist vector (mm)'\nset key top right\n"
     << "plot for [i=1:3] '" << d << "/base_'.word('comocap ms-comocap env-only', i).'.dat' using 8:7 with points pt 7 ps 0.4 lc rgb word('"
     << kColours[0] << " " << kColours[1] << " " << kColours[2] << "', i) title word('comocap ms-comocap env-only', i)\n"
     << "unset logscale y\nunset multiplot\nset key top left\n";
  // Figure 5: occlusion (three of four environment links dropped).
  gp << "set output '" << dir << "/paper_fig5_occlusion.png'\nset multiplot layout 1,2 title '" << title
     << ", occlusion: one environment link group left'\n"
     << "set xlabel 'frame (120 Hz)'\nset ylabel 'A right wrist along approach axis (m)'\nset title 'wrist estimate'\n"
     << plot_methods("occluded", 4, "3", false)
     << "set logscale y\nset ylabel 'error (mm)'\nset title 'absolute (solid) and shape (dashed) error'\n"
     << "plot for [i=1:3] '" << d << "/occluded_'.word('comocap ms-comocap env-only', i).'.dat' using 1:5 with lines lw 1.5 lc rgb word('"
     << kColours[0] << " " << kColours[1] << " " << kColours[2] << "', i) title word('comocap ms-comocap env-only', i), "
     << "for [i=1:3] '" << d << "/occluded_'.word('comocap ms-comocap env-only', i).'.dat' using 1:6 with lines dt 2 lw 1.5 lc rgb word('"
     << kColours[0] << " " << kColours[1] << " " << kColours[2] << "', i) notitle, "
     << "'" << d << "/headset_occluded_comocap.dat' using 1:5 with lines lw 2 lc rgb 'black' title 'comocap + headset fixes'\n"
     << "unset logscale y\nunset multiplot\n";
  const std::string script = d + "/paper_plots.gp";
  std::ofstream(script) << gp.str();
  const std::string cmd = "gnuplot '" + script + "'";
  if (std::system(cmd.c_str()) != 0) return {COMOCAP_ERROR_RUNTIME_FAILURE, "gnuplot failed on " + script};
  return Status::ok();
}

int run_paper(const PaperArgs& a) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (a.json_path.empty()) return fail({COMOCAP_ERROR_INVALID_ARGUMENT, "--json FILE is required"});
  if (!a.csv.empty() && !a.mocap.empty()) {
    return fail({COMOCAP_ERROR_INVALID_ARGUMENT, "give either --mocap A.bvh B.bvh or --trajectories F.csv"});
  }
  sim::ScenarioOptions so;
  so.rate_hz = a.rate;
  so.noise_sigma_m = a.noise_mm / 1000.0;
  so.seed = a.seed;
  so.headset = a.headset;
  so.nlos_probability = a.nlos;
  so.nlos_mean_m = a.nlos_mean_mm / 1000.0;
  so.dropout_probability = a.dropout;
  so.geometric_occlusion = a.body_occlusion;
  if (a.timing == "all-pairs") {
    so.timing = sim::Timing::AllPairs;
  } else if (a.timing == "broadcast") {
    so.timing = sim::Timing::Broadcast;
  } else {
    return fail({COMOCAP_ERROR_INVALID_ARGUMENT, "--timing must be all-pairs or broadcast"});
  }
  if (Status s = so.validate(); !s) return fail(s);

  sim::Layout layout;
  if (Status s = sim::make_layout(a.env, &layout); !s) return fail(s);
  sim::MotionSet motion;
  std::string source;
  if (!a.csv.empty()) {
    if (Status s = sim::load_trajectory_csv(a.csv, &motion); !s) return fail(s);
    source = a.csv;
  } else {
    const std::string dir = COMOCAP_SOURCE_DIR "/samples/data/mocap/cmu/";
    const std::string pa = a.mocap.empty() ? dir + "18_01.bvh" : a.mocap[0];
    const std::string pb = a.mocap.empty() ? dir + "19_01.bvh" : a.mocap[1];
    sim::Placement placement = sim::default_placement();
    if (!a.placement.empty()) {
      if (Status s = sim::load_placement_json(a.placement, &placement); !s) return fail(s);
    }
    if (Status s = sim::motion_from_bvh_pair(pa, pb, sim::kCmuUnitM, placement, &motion); !s) return fail(s);
    if (Status s = sim::align_pair(&motion, a.wrists, a.contact_m); !s) return fail(s);
    source = pa + " + " + pb;
  }
  if (motion.users.size() < 2) {
    return fail({COMOCAP_ERROR_INVALID_ARGUMENT, source + ": the paper's experiments need two users, found " +
                                                     std::to_string(motion.users.size())});
  }
  for (int u = 0; u < 2; ++u) {
    if (motion.point_index(u, a.wrists) < 0) {
      return fail({COMOCAP_ERROR_INVALID_ARGUMENT, source + ": --wrists \"" + a.wrists +
                                                       "\" is not a transceiver of user \"" + motion.users[static_cast<size_t>(u)].name + "\""});
    }
  }
  comocap::Vec3 axis = motion.alignment.applied ? motion.alignment.axis : comocap::Vec3::UnitZ();
  const bool has_head = motion.point_index(0, "head") >= 0 && motion.point_index(1, "head") >= 0;

  sim::EvalSetup setup;
  setup.wrist_point = a.wrists;
  setup.axis = axis;
  const filter::TrackerConfig defaults;

  auto make = [&](bool occluded, bool headset, std::unique_ptr<sim::Scenario>* out) {
    sim::ScenarioOptions o = so;
    o.paper_occlusion = occluded;
    o.headset = headset;
    return sim::Scenario::create(motion, layout, o, out);
  };

  nlohmann::json j;
  j["source"] = source;
  j["alignment_shift_m"] = motion.alignment.applied ? motion.alignment.shift_m : 0.0;
  j["alignment"] = {{"applied", motion.alignment.applied},
                    {"axis", {axis.x(), axis.y(), axis.z()}},
                    {"closest_wrist_distance_before_m", motion.alignment.closest_before_m},
                    {"closest_wrist_distance_after_m", motion.alignment.contact_m},
                    {"contact_m", a.contact_m}};
  j["env_layout"] = a.env;
  j["noise_mm"] = a.noise_mm;
  j["rate_hz"] = a.rate;
  j["seed"] = a.seed;
  j["timing"] = a.timing;
  j["headset"] = a.headset;
  j["process_noise_q"] = defaults.process_noise_q;
  j["settle_s"] = setup.settle_s;

  std::unique_ptr<sim::Scenario> base;
  if (Status s = make(false, a.headset, &base); !s) return fail(s);
  j["frames"] = base->cycles();
  j["transceivers_per_user"] = motion.users[0].points.size();
  j["environment_transceivers"] = layout.transceivers.size();

  Bounds bounds;
  filter::TrackerConfig cfg = defaults;
  if (Status s = compute_bounds(base.get(), cfg, setup.settle_s, &bounds); !s) return fail(s);
  j["crlb_rms_mm"] = num(bounds.crlb_mm);
  j["crlb_null_modes"] = bounds.null_modes_max;
  j["pcrlb_rms_mm"] = num(bounds.pcrlb_mm);
  j["bounds_note"] =
      "crlb: snapshot Fisher information of one cycle's measurements at the truth, sqrt(mean trace) per frame, "
      "averaged over scored frames; null modes (eigenvalue < 1e-9 of the largest) are held fixed (pseudo-inverse), "
      "crlb_null_modes counts them. pcrlb: posterior CRLB of the PV model with the tracker's default q, "
      "from the tracker's initial covariance, RMS over scored frames; never singular (prior).";

  // Multilateration needs four environment ranges per transceiver; body occlusion takes them away.
  const bool multilat = can_multilaterate(layout, false) && !a.body_occlusion;
  j["initialisation"] = multilat ? "multilateration by the tracker"
                                 : "from the truth at t=0 with the tracker's initial sigmas (the layout or body occlusion leaves fewer than four environment ranges)";
  j["occluded_initialisation"] = "from the truth at t=0 with the tracker's initial sigmas (one environment transceiver cannot multilaterate)";

  if (!a.plots_dir.empty()) std::filesystem::create_directories(a.plots_dir + "/paper_data");
  nlohmann::json methods = nlohmann::json::object();
  double tracker_seconds = 0;
  for (const char* name : kMethods) {
    filter::Method m;
    filter::method_from_name(name, &m);
    nlohmann::json jm;
    setup.config = defaults;
    setup.config.method = m;
    setup.start_from_truth = !multilat;
    sim::EvalResult r;
    if (Status s = sim::evaluate(base.get(), setup, &r); !s) return fail(s);
    tracker_seconds += r.seconds;
    jm["rms_mm"] = num(r.rms_mm);
    jm["shape_rms_mm"] = num(r.shape_rms_mm);
    jm["wrist_rms_mm"] = num(r.wrist_rms_mm);
    jm["rel_wrist_rms_mm_near"] = num(r.rel_wrist_rms_mm_near);
    jm["near_frames"] = r.near_frames;
    jm["measurements_per_cycle"] = r.measurements_per_cycle;
    jm["nees_mean"] = num(r.nees_mean);
    // RMS over the transceivers at the first frame: how far off the tracker starts.
    jm["first_frame_rms_mm"] = r.series.err_mm.empty() ? nlohmann::json(nullptr) : num(r.series.err_mm.front());
    jm["flagged_fraction"] = r.flagged_fraction;
    jm["unscored"] = r.unscored;
    jm["tracker_seconds"] = r.seconds;
    if (!a.plots_dir.empty()) write_series(a.plots_dir + "/paper_data/base_" + name + ".dat", r.series);

    // Occlusion: the paper's three of four environment links dropped for the whole run.
    std::unique_ptr<sim::Scenario> occ;
    if (Status s = make(true, false, &occ); !s) return fail(s);
    setup.start_from_truth = true;
    sim::EvalResult ro;
    if (Status s = sim::evaluate(occ.get(), setup, &ro); !s) return fail(s);
    tracker_seconds += ro.seconds;
    jm["occluded_rms_mm"] = num(ro.rms_mm);
    jm["occluded_shape_rms_mm"] = num(ro.shape_rms_mm);
    jm["occluded_rel_wrist_rms_mm_near"] = num(ro.rel_wrist_rms_mm_near);
    jm["occluded_nees_mean"] = num(ro.nees_mean);
    jm["occluded_flagged"] = ro.flagged_fraction >= 0.5;
    jm["occluded_flagged_fraction"] = ro.flagged_fraction;
    if (!a.plots_dir.empty()) write_series(a.plots_dir + "/paper_data/occluded_" + name + ".dat", ro.series);

    if (has_head) {
      std::unique_ptr<sim::Scenario> hocc;
      if (Status s = make(true, true, &hocc); !s) return fail(s);
      sim::EvalResult rh;
      if (Status s = sim::evaluate(hocc.get(), setup, &rh); !s) return fail(s);
      tracker_seconds += rh.seconds;
      jm["headset_occluded_rms_mm"] = num(rh.rms_mm);
      jm["headset_occluded_shape_rms_mm"] = num(rh.shape_rms_mm);
      jm["headset_occluded_rel_wrist_rms_mm_near"] = num(rh.rel_wrist_rms_mm_near);
      jm["headset_occluded_nees_mean"] = num(rh.nees_mean);
      if (!a.plots_dir.empty()) write_series(a.plots_dir + "/paper_data/headset_occluded_" + name + ".dat", rh.series);
    } else {
      jm["headset_occluded_rms_mm"] = nullptr;
      jm["headset_note"] = "no transceiver named \"head\" on both users";
    }
    methods[name] = jm;
  }
  j["methods"] = methods;
  const auto& c = base->counters();
  j["simulated"] = {{"ranges", c.ranges}, {"dropouts", c.dropouts}, {"nlos", c.nlos},
                    {"body_occluded", c.body_occluded}, {"fixes", c.fixes}};
  j["occlusion_mapping"] =
      layout.transceivers.size() == 2
          ? "two environment transceivers: the four environment-reference links are user x tripod; only user A - tripod1 is kept"
          : "all environment transceivers but the first are dropped for every user (room4: three of four)";
  j["tracker_seconds"] = tracker_seconds;
  j["bounds_seconds"] = bounds.seconds;
  j["wall_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  {
    std::ofstream out(a.json_path);
    if (!out) return fail({COMOCAP_ERROR_FILE_IO, a.json_path + ": cannot write"});
    out << j.dump(2) << "\n";
  }
  if (!a.plots_dir.empty()) {
    if (Status s = write_plots(a.plots_dir, a.env + ", sigma " + std::to_string(a.noise_mm).substr(0, 4) + " mm"); !s) {
      return fail(s);
    }
  }

  std::printf("bench paper: %s, %s, %d frames at %.0f Hz, sigma %.2f mm, seed %llu, B shifted %.3f m\n",
              source.c_str(), a.env.c_str(), base->cycles(), a.rate, a.noise_mm,
              static_cast<unsigned long long>(a.seed), j["alignment_shift_m"].get<double>());
  std::printf("crlb_rms_mm %.3f (null modes %d)  pcrlb_rms_mm %.3f  (q = %.1f)\n", finite_or(bounds.crlb_mm),
              bounds.null_modes_max, finite_or(bounds.pcrlb_mm), defaults.process_noise_q);
  std::printf("%-11s %8s %8s %8s %9s %7s %7s | %8s %8s %8s %7s %5s | %8s %8s\n", "method", "rms", "shape",
              "wrist", "rel_near", "meas/c", "nees", "occ_rms", "occ_shp", "occ_rel", "occ_nees", "flag",
              "hs_rms", "hs_shape");
  for (const char* name : kMethods) {
    const auto& m = j["methods"][name];
    auto g = [&](const char* k) { return m[k].is_number() ? m[k].get<double>() : NAN; };
    std::printf("%-11s %8.3f %8.3f %8.3f %9.3f %7.1f %7.2f | %8.2f %8.3f %8.3f %7.2f %5s | %8.3f %8.3f\n", name,
                g("rms_mm"), g("shape_rms_mm"), g("wrist_rms_mm"), g("rel_wrist_rms_mm_near"),
                g("measurements_per_cycle"), g("nees_mean"), g("occluded_rms_mm"), g("occluded_shape_rms_mm"),
                g("occluded_rel_wrist_rms_mm_near"), g("occluded_nees_mean"),
                m["occluded_flagged"].get<bool>() ? "yes" : "no", g("headset_occluded_rms_mm"),
                g("headset_occluded_shape_rms_mm"));
  }
  std::printf("mm; rms/shape/wrist after %.1f s; rel_near: A-B right-wrist vector where closer than 0.30 m;\n"
              "occ: three of four environment links dropped; hs: occ with 90 Hz headset fixes. %.1f s wall.\n",
              setup.settle_s, j["wall_seconds"].get<double>());
  return kExitOk;
}

const comocap::tool::Register kBenchPaper(
    "bench", "paper", "the paper's three experiments on real motion capture, every method, with bounds",
    [](CLI::App& sub) {
      auto a = std::make_shared<PaperArgs>();
      sub.add_option("--json", a->json_path, "write the results here")->required();
      sub.add_option("--plots", a->plots_dir, "write PNG figures (gnuplot) into this directory");
      sub.add_option("--mocap", a->mocap, "two BVH files, person A and person B")->expected(2);
      sub.add_option("--trajectories", a->csv, "CSV time_s,user,transceiver,x,y,z instead of BVH");
      sub.add_option("--env", a->env, "paper2, room4, room8 or a JSON layout file");
      sub.add_option("--noise-mm", a->noise_mm, "range noise sigma (mm)");
      sub.add_option("--rate", a->rate, "measurement cycles per second");
      sub.add_option("--seed", a->seed, "random seed");
      sub.add_option("--contact-m", a->contact_m, "closest wrist distance after the pair alignment (m)");
      sub.add_option("--wrists", a->wrists, "transceiver name used for the relative-wrist metric");
      sub.add_flag("--headset", a->headset, "headset position fixes (90 Hz, 1 mm) on the head transceivers");
      sub.add_option("--placement", a->placement, "JSON placement file (BVH input)");
      sub.add_option("--timing", a->timing, "all-pairs or broadcast (acoustic time of flight)");
      sub.add_option("--nlos", a->nlos, "probability of an NLOS (longer) range");
      sub.add_option("--nlos-mean-mm", a->nlos_mean_mm, "mean excess length of an NLOS range (mm)");
      sub.add_option("--dropout", a->dropout, "probability of a dropped range");
      sub.add_flag("--body-occlusion", a->body_occlusion, "drop links whose line passes through a body");
      return std::function<int()>([a] { return run_paper(*a); });
    });

}  // namespace
