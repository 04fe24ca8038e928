// `comocap bench uwb`: real UWB two-way ranges (8 anchors, 3 tags on a trolley, motion-capture
// truth) tracked as one user with the env-only filter, plain and with the tags' rigid distances
// as intra-user ranges, against per-epoch least-squares multilateration.
//
// Data quirks (samples/data/PROVENANCE.md) and how they are handled:
//  - the truth's quaternion order: both (w,x,y,z) and (x,y,z,w) are tried, and the one whose tag
//    positions fit the ranges better (median absolute residual) is used; both residuals are reported;
//  - bias: a per-link constant, the median of (range - true distance) over a calibration segment
//    at the start of the run (first --calibration-s seconds), subtracted from every range; the
//    calibration segment is not scored. The range sigma given to the estimators is the robust
//    (1.4826 x MAD) spread of the calibrated residuals in that segment;
//  - outliers: gated. The EKF gates innovations at NIS 16 (4 sigma, the tracker's default);
//    least squares drops ranges whose residual exceeds 3 sigma and solves again;
//  - dropouts: empty fields are missing ranges;
//  - height: all anchors stand at about one height, so height is almost unobservable from ranges;
//    least squares solves in the horizontal plane at the anchors' mean height, and the headline
//    numbers are horizontal RMS (3-D RMS is given too).
#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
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
#include "core/rig.hpp"
#include "filter/tracker.hpp"

namespace {

using comocap::Mat3;
using comocap::Status;
using comocap::Vec3;
namespace filter = comocap::filter;

constexpr int kAnchors = 8, kTags = 3;
// From the dataset's README (Planar_Dataset/Dynamic).
const Vec3 kAnchorPos[kAnchors] = {{-3.4203, 3.0053, 1.0442}, {0.0016, 3.0110, 1.0446}, {3.6056, 2.9795, 1.0463},
                                   {3.6011, -0.0008, 1.0422}, {3.5674, -3.0087, 1.0443}, {-0.0072, -2.9652, 1.0444},
                                   {-3.4673, -2.9587, 1.0445}, {-3.4858, -0.0098, 1.0457}};
const Vec3 kTagLocal[kTags] = {{-0.0689, -0.1423, 0.0011}, {-0.0750, 0.1402, 0.0016}, {0.2034, 0.1451, -0.0008}};

struct UwbArgs {
  std::string json_path, ranges, truth, plots_dir;
  double calibration_s = 10.0;
  double q = 0.0;  // 0 = the tracker's default
  double height_sigma = 0.1;  // m, the floor-plane prior
};

struct Epoch {
  double t;
  double r[kAnchors * kTags];  // NaN = dropout; index a * 3 + tag
};
struct Pose {
  double t;
  Vec3 p;
  double q[4];  // as in the file
};

Status parse_error(const std::string& file, int line, const std::string& what) {
  return {COMOCAP_ERROR_PARSE, file + ":" + std::to_string(line) + ": " + what};
}

// "YYYY-MM-DD H:MM:SS.mmm" -> seconds since that day's midnight (both files share one day).
bool parse_clock(const std::string& s, double* out) {
  const size_t sp = s.find(' ');
  if (sp == std::string::npos) return false;
  int h = 0, m = 0;
  double sec = 0;
  char tail = 0;
  if (std::sscanf(s.c_str() + sp + 1, "%d:%d:%lf%c", &h, &m, &sec, &tail) != 3) return false;
  if (h < 0 || h > 23 || m < 0 || m > 59 || sec < 0 || sec >= 61) return false;
  *out = h * 3600.0 + m * 60.0 + sec;
  return true;
}

bool parse_number(const std::string& s, double* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno != ERANGE && std::isfinite(*out);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    f.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') f.push_back("");
  return f;
}

Status load_ranges(const std::string& path, std::vector<Epoch>* out) {
  std::ifstream in(path);
  if (!in) return {COMOCAP_ERROR_FILE_IO, path + ": cannot open"};
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line == "\r") continue;
    const auto f = split(line);
    if (f.size() != 1 + kAnchors * kTags) {
      return parse_error(path, n, "expected 25 fields (time and 24 ranges), found " + std::to_string(f.size()));
    }
    Epoch e;
    if (!parse_clock(f[0], &e.t)) return parse_error(path, n, "time \"" + f[0] + "\" is not YYYY-MM-DD H:MM:SS.mmm");
    for (int k = 0; k < kAnchors * kTags; ++k) {
      const std::string& c = f[static_cast<size_t>(k + 1)];
      if (c.empty()) {
        e.r[k] = NAN;
      } else if (!parse_number(c, &e.r[k]) || e.r[k] < 0 || e.r[k] > 100) {
        return parse_error(path, n, "range " + std::to_string(k) + " \"" + c + "\" is not a distance in [0, 100] m");
      }
    }
    if (!out->empty() && e.t < out->back().t) return parse_error(path, n, "time goes backwards");
    out->push_back(e);
  }
  if (out->size() < 10) return parse_error(path, n, "fewer than 10 epochs");
  return Status::ok();
}

Status load_truth(const std::string& path, std::vector<Pose>* out) {
  std::ifstream in(path);
  if (!in) return {COMOCAP_ERROR_FILE_IO, path + ": cannot open"};
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line == "\r") continue;
    if (n == 1 && line.rfind("time", 0) == 0) continue;
    const auto f = split(line);
    if (f.size() != 8) return parse_error(path, n, "expected 8 fields (time, x, y, z, 4 quaternion numbers), found " + std::to_string(f.size()));
    Pose p;
    if (!parse_clock(f[0], &p.t)) return parse_error(path, n, "time \"" + f[0] + "\" is not YYYY-MM-DD H:MM:SS.mmm");
    for (int a = 0; a < 3; ++a) {
      if (!parse_number(f[static_cast<size_t>(1 + a)], &p.p[a])) return parse_error(path, n, "position \"" + f[static_cast<size_t>(1 + a)] + "\" is not a number");
    }
    for (int a = 0; a < 4; ++a) {
      if (!parse_number(f[static_cast<size_t>(4 + a)], &p.q[a])) return parse_error(path, n, "quaternion \"" + f[static_cast<size_t>(4 + a)] + "\" is not a number");
    }
    const double norm = std::sqrt(p.q[0] * p.q[0] + p.q[1] * p.q[1] + p.q[2] * p.q[2] + p.q[3] * p.q[3]);
    if (std::fabs(norm - 1.0) > 0.05) return parse_error(path, n, "quaternion is not of unit length");
    if (!out->empty() && p.t < out->back().t) return parse_error(path, n, "time goes backwards");
    out->push_back(p);
  }
  if (out->size() < 2) return parse_error(path, n, "fewer than 2 poses");
  return Status::ok();
}

// Tag positions from the truth at time t (linear position, normalised-lerp rotation); false
// outside the truth's time span or across a gap over 0.1 s.
// How the file's quaternion maps the tags' local coordinates: the component order, whether the
// rotation or its inverse, and a half-turn between the rigid body's frame and the README's tag frame.
struct QuatConvention {
  bool xyzw = false;
  bool inverse = false;
  int half_turn = 0;  // 0 none, 1/2/3 about local x/y/z
  std::string name() const {
    static const char* turns[] = {"", ", half turn about local x", ", half turn about local y", ", half turn about local z"};
    return std::string(xyzw ? "x,y,z,w" : "w,x,y,z") + (inverse ? ", inverse" : "") + turns[half_turn];
  }
};

bool truth_tags(const std::vector<Pose>& poses, double t, const QuatConvention& conv, Vec3 out[kTags]) {
  if (t < poses.front().t || t > poses.back().t) return false;
  const auto it = std::lower_bound(poses.begin(), poses.end(), t, [](const Pose& p, double x) { return p.t < x; });
  const size_t i1 = std::max<size_t>(1, static_cast<size_t>(it - poses.begin()));
  const Pose& a = poses[i1 - 1];
  const Pose& b = poses[std::min(i1, poses.size() - 1)];
  if (b.t - a.t > 0.1) return false;
  const double w = b.t > a.t ? (t - a.t) / (b.t - a.t) : 0.0;
  auto quat = [&](const Pose& p) {
    return conv.xyzw ? Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]) : Eigen::Quaterniond(p.q[0], p.q[1], p.q[2], p.q[3]);
  };
  const Eigen::Quaterniond qa = quat(a).normalized(), qb = quat(b).normalized();
  Eigen::Quaterniond q = qa.slerp(w, qb);
  if (conv.inverse) q = q.conjugate();
  Vec3 flip(1, 1, 1);
  if (conv.half_turn > 0) {
    flip = -flip;
    flip[conv.half_turn - 1] = 1;
  }
  const Vec3 p = (1 - w) * a.p + w * b.p;
  for (int k = 0; k < kTags; ++k) out[k] = p + q * Vec3(flip.cwiseProduct(kTagLocal[k]));
  return true;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  return v[m];
}

// Horizontal least squares at height z0: Gauss-Newton from `start`, then one pass without ranges
// whose residual exceeds 3 sigma.
bool solve_ls(const double* ranges, int tag, double z0, double sigma, Eigen::Vector2d start, Eigen::Vector2d* out) {
  bool use[kAnchors];
  int n = 0;
  for (int a = 0; a < kAnchors; ++a) {
    use[a] = std::isfinite(ranges[a * kTags + tag]);
    n += use[a];
  }
  if (n < 3) return false;
  Eigen::Vector2d p = start;
  for (int pass = 0; pass < 2; ++pass) {
    for (int it = 0; it < 15; ++it) {
      Eigen::Matrix2d JtJ = Eigen::Matrix2d::Zero();
      Eigen::Vector2d Jtr = Eigen::Vector2d::Zero();
      for (int a = 0; a < kAnchors; ++a) {
        if (!use[a]) continue;
        const Vec3 d = Vec3(p.x(), p.y(), z0) - kAnchorPos[a];
        const double len = std::max(d.norm(), 1e-6);
        const Eigen::Vector2d j(d.x() / len, d.y() / len);
        JtJ += j * j.transpose();
        Jtr += j * (ranges[a * kTags + tag] - len);
      }
      const Eigen::Vector2d step = JtJ.ldlt().solve(Jtr);
      if (!step.allFinite()) return false;
      p += step;
      if (step.norm() < 1e-6) break;
    }
    if (pass == 1) break;
    int kept = 0;
    for (int a = 0; a < kAnchors; ++a) {
      if (!use[a]) continue;
      const double res = ranges[a * kTags + tag] - (Vec3(p.x(), p.y(), z0) - kAnchorPos[a]).norm();
      if (std::fabs(res) > 3.0 * sigma) use[a] = false;
      kept += use[a];
    }
    if (kept < 3) break;
  }
  *out = p;
  return p.allFinite();
}

struct Score {
  double sq_h = 0, sq_3 = 0;
  long n = 0;
  void add(const Vec3& e) {
    sq_h += e.x() * e.x() + e.y() * e.y();
    sq_3 += e.squaredNorm();
    ++n;
  }
  double h() const { return n ? std::sqrt(sq_h / n) : NAN; }
  double d3() const { return n ? std::sqrt(sq_3 / n) : NAN; }
};

int run_uwb(const UwbArgs& args) {
  const std::string dir = COMOCAP_SOURCE_DIR "/samples/data/uwb/lias_cuhksz/";
  const std::string ranges_path = args.ranges.empty() ? dir + "UWB_dynamic_exp_mid.csv" : args.ranges;
  const std::string truth_path = args.truth.empty() ? dir + "motion_capture_dynamic_exp_mid.csv" : args.truth;
  auto fail = [](const Status& s) {
    std::cerr << "comocap bench uwb: " << s.message() << "\n";
    return s.code() == COMOCAP_ERROR_PARSE || s.code() == COMOCAP_ERROR_FILE_IO ? comocap::tool::kExitBadInput
                                                                                 : comocap::tool::kExitFailure;
  };
  if (!(args.calibration_s >= 0.0)) return fail({COMOCAP_ERROR_PARSE, "--calibration-s must be >= 0"});
  std::vector<Epoch> epochs;
  std::vector<Pose> poses;
  if (Status s = load_ranges(ranges_path, &epochs); !s) return fail(s);
  if (Status s = load_truth(truth_path, &poses); !s) return fail(s);

  // 1. Quaternion convention: which one makes the truth fit the ranges best.
  std::vector<QuatConvention> conventions;
  for (int order = 0; order < 2; ++order)
    for (int inv = 0; inv < 2; ++inv)
      for (int turn = 0; turn < 4; ++turn) conventions.push_back({order == 1, inv == 1, turn});
  std::vector<double> residual(conventions.size());
  for (size_t c = 0; c < conventions.size(); ++c) {
    std::vector<double> res;
    for (size_t i = 0; i < epochs.size(); i += 5) {
      Vec3 tags[kTags];
      if (!truth_tags(poses, epochs[i].t, conventions[c], tags)) continue;
      for (int a = 0; a < kAnchors; ++a)
        for (int k = 0; k < kTags; ++k) {
          const double r = epochs[i].r[a * kTags + k];
          if (std::isfinite(r)) res.push_back(std::fabs(r - (tags[k] - kAnchorPos[a]).norm()));
        }
    }
    residual[c] = median(res);
  }
  const size_t best_conv = static_cast<size_t>(std::min_element(residual.begin(), residual.end()) - residual.begin());
  const QuatConvention xyzw = conventions[best_conv];

  // 2. Bias per link and sigma from the calibration segment.
  const double t_start = epochs.front().t, t_cal = t_start + args.calibration_s;
  std::vector<std::vector<double>> link_res(kAnchors * kTags);
  for (const Epoch& e : epochs) {
    if (e.t > t_cal) break;
    Vec3 tags[kTags];
    if (!truth_tags(poses, e.t, xyzw, tags)) continue;
    for (int a = 0; a < kAnchors; ++a)
      for (int k = 0; k < kTags; ++k)
        if (std::isfinite(e.r[a * kTags + k])) link_res[static_cast<size_t>(a * kTags + k)].push_back(e.r[a * kTags + k] - (tags[k] - kAnchorPos[a]).norm());
  }
  double bias[kAnchors * kTags];
  std::vector<double> spread;
  for (int l = 0; l < kAnchors * kTags; ++l) {
    bias[l] = link_res[static_cast<size_t>(l)].empty() ? 0.0 : median(link_res[static_cast<size_t>(l)]);
    for (double r : link_res[static_cast<size_t>(l)]) spread.push_back(std::fabs(r - bias[l]));
  }
  const double sigma = std::max(0.02, 1.4826 * median(spread));
  double z0 = 0;
  for (const Vec3& a : kAnchorPos) z0 += a.z() / kAnchors;

  // 3. The rig: one user (the trolley) with three tags, eight anchors; the tags' rigid distances.
  comocap::Rig rig;
  rig.add_user({1, "trolley"});
  for (int k = 0; k < kTags; ++k) {
    comocap::TransceiverDesc t;
    t.id = 100 + static_cast<uint32_t>(k);
    t.user = 1;
    t.name = "tag" + std::to_string(k);
    rig.add_transceiver(t);
  }
  for (int a = 0; a < kAnchors; ++a) {
    comocap::TransceiverDesc t;
    t.id = 1000 + static_cast<uint32_t>(a);
    t.name = "anchor" + std::to_string(a);
    t.position = kAnchorPos[a];
    rig.add_transceiver(t);
  }
  const filter::TrackerConfig defaults;
  const double q = args.q > 0 ? args.q : defaults.process_noise_q;
  // env-only drops intra-user ranges by design, so the variant with the rigid distances runs the
  // comocap method (with one user: environment and intra-user ranges, the same filter otherwise).
  auto make_tracker = [&](filter::Method method, std::unique_ptr<filter::Tracker>* out) {
    filter::TrackerConfig cfg = defaults;
    cfg.method = method;
    cfg.process_noise_q = q;
    cfg.default_range_sigma = sigma;
    return filter::Tracker::create(rig, cfg, out);
  };

  struct Variant {
    bool calibrated;
    Score ls, ekf, ekf_rigid;
  };
  Variant variants[2] = {{true, {}, {}, {}}, {false, {}, {}, {}}};
  nlohmann::json series = nlohmann::json::array();
  for (Variant& v : variants) {
    std::unique_ptr<filter::Tracker> plain, rigid;
    if (Status s = make_tracker(filter::Method::EnvOnly, &plain); !s) return fail(s);
    if (Status s = make_tracker(filter::Method::Comocap, &rigid); !s) return fail(s);
    double next_height_fix = -1.0;
    bool started = false;
    Eigen::Vector2d ls_prev[kTags];
    for (int k = 0; k < kTags; ++k) ls_prev[k] = Eigen::Vector2d(0, 0);
    std::ofstream plot;
    if (v.calibrated && !args.plots_dir.empty()) {
      std::filesystem::create_directories(args.plots_dir + "/uwb_data");
      plot.open(args.plots_dir + "/uwb_data/uwb_series.dat");
      plot << "# t_s truth_x truth_y ls_x ls_y ekf_x ekf_y ekf_rigid_x ekf_rigid_y ls_err_h ekf_err_h ekf_rigid_err_h (tag 0)\n";
    }
    for (const Epoch& e : epochs) {
      double r[kAnchors * kTags];
      for (int l = 0; l < kAnchors * kTags; ++l) r[l] = e.r[l] - (v.calibrated ? bias[l] : 0.0);
      Eigen::Vector2d ls[kTags];
      bool ls_ok[kTags];
      for (int k = 0; k < kTags; ++k) {
        ls_ok[k] = solve_ls(r, k, z0, sigma, ls_prev[k], &ls[k]);
        if (ls_ok[k]) ls_prev[k] = ls[k];
      }
      if (!started) {
        if (!(ls_ok[0] && ls_ok[1] && ls_ok[2])) continue;
        // Start from the first least-squares fix (not from the truth), 0.5 m uncertain.
        for (int k = 0; k < kTags; ++k) {
          const Vec3 p0(ls[k].x(), ls[k].y(), z0);
          plain->set_initial_state(100 + static_cast<uint32_t>(k), p0, Vec3::Zero(), 0.5, 0.5);
          rigid->set_initial_state(100 + static_cast<uint32_t>(k), p0, Vec3::Zero(), 0.5, 0.5);
        }
        started = true;
      }
      for (int a = 0; a < kAnchors; ++a)
        for (int k = 0; k < kTags; ++k) {
          if (!std::isfinite(r[a * kTags + k])) continue;
          comocap::RangeMeasurement m;
          m.time = e.t - t_start;
          m.from = 100 + static_cast<uint32_t>(k);
          m.to = 1000 + static_cast<uint32_t>(a);
          m.range = std::max(0.0, r[a * kTags + k]);
          m.sigma = sigma;
          plain->push_range(m);
          rigid->push_range(m);
        }
      // The tags' known distances: intra-user ranges, 5 mm (the survey's precision).
      for (int k = 0; k < kTags; ++k)
        for (int j = k + 1; j < kTags; ++j) {
          comocap::RangeMeasurement m;
          m.time = e.t - t_start;
          m.from = 100 + static_cast<uint32_t>(k);
          m.to = 100 + static_cast<uint32_t>(j);
          m.range = (kTagLocal[k] - kTagLocal[j]).norm();
          m.sigma = 0.005;
          rigid->push_range(m);
        }
      // The trolley rolls on the floor: a weak height prior at the anchors' mean height (the same
      // plane least squares assumes), 10 Hz, 0.1 m; x and y are left free (100 m).
      if (e.t - t_start >= next_height_fix) {
        for (int k = 0; k < kTags; ++k) {
          comocap::PositionFix f;
          f.time = e.t - t_start;
          f.transceiver = 100 + static_cast<uint32_t>(k);
          filter::TransceiverEstimate cur;
          plain->estimate(f.transceiver, &cur);
          f.position = Vec3(cur.position.x(), cur.position.y(), z0);
          f.covariance = Vec3(1e4, 1e4, args.height_sigma * args.height_sigma).asDiagonal();
          plain->push_fix(f);
          rigid->estimate(f.transceiver, &cur);
          f.position = Vec3(cur.position.x(), cur.position.y(), z0);
          rigid->push_fix(f);
        }
        next_height_fix = e.t - t_start + 0.1;
      }
      plain->advance(e.t - t_start);
      rigid->advance(e.t - t_start);
      if (e.t <= t_cal) continue;
      Vec3 tags[kTags];
      if (!truth_tags(poses, e.t, xyzw, tags)) continue;
      Vec3 row[3] = {Vec3::Constant(NAN), Vec3::Constant(NAN), Vec3::Constant(NAN)};
      for (int k = 0; k < kTags; ++k) {
        if (ls_ok[k]) {
          v.ls.add(Vec3(ls[k].x(), ls[k].y(), z0) - tags[k]);
          if (k == 0) row[0] = Vec3(ls[k].x(), ls[k].y(), z0);
        }
        filter::TransceiverEstimate pe, re;
        plain->estimate(100 + static_cast<uint32_t>(k), &pe);
        rigid->estimate(100 + static_cast<uint32_t>(k), &re);
        v.ekf.add(pe.position - tags[k]);
        v.ekf_rigid.add(re.position - tags[k]);
        if (k == 0) row[1] = pe.position, row[2] = re.position;
      }
      if (plot.is_open()) {
        auto eh = [&](const Vec3& x) { return std::hypot(x.x() - tags[0].x(), x.y() - tags[0].y()); };
        plot << e.t - t_start << ' ' << tags[0].x() << ' ' << tags[0].y();
        for (const Vec3& x : row) plot << ' ' << x.x() << ' ' << x.y();
        for (const Vec3& x : row) plot << ' ' << eh(x);
        plot << '\n';
      }
    }
  }

  const Variant& cal = variants[0];
  const Variant& raw = variants[1];
  nlohmann::json j;
  j["ranges_file"] = ranges_path;
  j["truth_file"] = truth_path;
  j["epochs"] = epochs.size();
  j["scored_tag_epochs"] = cal.ekf.n;
  j["quaternion_convention"] = xyzw.name();
  nlohmann::json check = nlohmann::json::object();
  for (size_t c = 0; c < conventions.size(); ++c) check[conventions[c].name()] = residual[c];
  j["quaternion_check_median_abs_residual_m"] = check;
  j["rms_kind"] = "ls_rms_m, ekf_rms_m, ekf_rigid_rms_m: horizontal (x, y) RMS over the three tags and every epoch after the calibration segment; *_3d_m: 3-D RMS";
  j["bias_handling"] = "per-link constant bias from a calibration segment (median of range minus true distance over the first calibration_s seconds, not scored), subtracted from every range";
  j["outlier_handling"] = "gated: EKF innovation gate NIS 16 (4 sigma); least squares drops ranges with a residual over 3 sigma and solves again";
  j["height_handling"] = "anchors are coplanar (z about 1.044 m): least squares solves x, y at the anchors' mean height; the EKF estimates 3-D";
  j["calibration_s"] = args.calibration_s;
  j["range_sigma_m"] = sigma;
  std::vector<double> b(bias, bias + kAnchors * kTags);
  j["per_link_bias_m"] = b;
  j["process_noise_q"] = q;
  j["height_prior"] = "both EKFs: a position fix of each tag's height at the anchors' mean height, 10 Hz, sigma 0.1 m, x/y free (sigma 100 m)";
  j["rigid_method"] = "the rigid variant runs the comocap method (env-only drops intra-user ranges by design); with one user it is the same EKF plus the three tag-to-tag distances at 5 mm";
  j["initialisation"] = "first least-squares fix, 0.5 m and 0.5 m/s sigma";
  j["ls_rms_m"] = cal.ls.h();
  j["ekf_rms_m"] = cal.ekf.h();
  j["ekf_rigid_rms_m"] = cal.ekf_rigid.h();
  j["ls_rms_3d_m"] = cal.ls.d3();
  j["ekf_rms_3d_m"] = cal.ekf.d3();
  j["ekf_rigid_rms_3d_m"] = cal.ekf_rigid.d3();
  j["ekf_over_ls"] = cal.ekf.h() / cal.ls.h();
  j["ekf_rigid_over_ls"] = cal.ekf_rigid.h() / cal.ls.h();
  j["uncalibrated"] = {{"ls_rms_m", raw.ls.h()}, {"ekf_rms_m", raw.ekf.h()}, {"ekf_rigid_rms_m", raw.ekf_rigid.h()},
                       {"ls_rms_3d_m", raw.ls.d3()}, {"ekf_rms_3d_m", raw.ekf.d3()}, {"ekf_rigid_rms_3d_m", raw.ekf_rigid.d3()}};
  if (!args.json_path.empty()) {
    std::ofstream out(args.json_path);
    if (!out) return fail({COMOCAP_ERROR_FILE_IO, args.json_path + ": cannot write"});
    out << j.dump(2) << "\n";
  }
  if (!args.plots_dir.empty()) {
    const std::string d = args.plots_dir + "/uwb_data/uwb_series.dat";
    std::ofstream gp(args.plots_dir + "/uwb_data/uwb_plots.gp");
    gp << "set terminal pngcairo size 1400,560 font 'DejaVu Sans,11'\nset grid\n"
       << "set output '" << args.plots_dir << "/uwb_track.png'\nset multiplot layout 1,2 title 'LIAS-CUHKSZ planar dynamic (mid), tag 0'\n"
       << "set size ratio -1\nset xlabel 'x (m)'\nset ylabel 'y (m)'\nset title 'horizontal track'\n"
       << "plot '" << d << "' using 4:5 with dots lc rgb '#aaaaaa' title 'least squares', '" << d
       << "' using 6:7 with lines lc rgb '#1f77b4' title 'EKF (env-only)', '" << d
       << "' using 8:9 with lines lc rgb '#d62728' title 'EKF + rigid distances', '" << d
       << "' using 2:3 with lines lw 2 lc rgb 'black' title 'motion capture'\n"
       << "set size noratio\nset xlabel 'time (s)'\nset ylabel 'horizontal error (m)'\nset title 'error'\nset logscale y\n"
       << "plot '" << d << "' using 1:10 with dots lc rgb '#aaaaaa' title 'least squares', '" << d
       << "' using 1:11 with lines lc rgb '#1f77b4' title 'EKF (env-only)', '" << d
       << "' using 1:12 with lines lc rgb '#d62728' title 'EKF + rigid distances'\nunset multiplot\n";
    gp.close();
    const std::string cmd = "gnuplot '" + args.plots_dir + "/uwb_data/uwb_plots.gp'";
    if (std::system(cmd.c_str()) != 0) return fail({COMOCAP_ERROR_RUNTIME_FAILURE, "gnuplot failed"});
  }
  std::printf("bench uwb: %zu epochs, quaternion convention %s (median |range residual| %.3f m; "
              "plain w,x,y,z %.3f m, plain x,y,z,w %.3f m)\n",
              epochs.size(), xyzw.name().c_str(), residual[best_conv], residual[0], residual[8]);
  std::printf("bias: per-link median over the first %.0f s (not scored); sigma %.3f m; outliers gated\n",
              args.calibration_s, sigma);
  std::printf("%-22s %12s %10s %12s %10s\n", "estimator", "horiz_rms_m", "3d_rms_m", "raw_horiz_m", "raw_3d_m");
  std::printf("%-22s %12.3f %10.3f %12.3f %10.3f\n", "least squares", cal.ls.h(), cal.ls.d3(), raw.ls.h(), raw.ls.d3());
  std::printf("%-22s %12.3f %10.3f %12.3f %10.3f\n", "ekf (env-only)", cal.ekf.h(), cal.ekf.d3(), raw.ekf.h(), raw.ekf.d3());
  std::printf("%-22s %12.3f %10.3f %12.3f %10.3f\n", "ekf + rigid distances", cal.ekf_rigid.h(), cal.ekf_rigid.d3(), raw.ekf_rigid.h(), raw.ekf_rigid.d3());
  std::printf("ekf/ls %.2f, ekf_rigid/ls %.2f (horizontal); raw: no bias correction\n", cal.ekf.h() / cal.ls.h(),
              cal.ekf_rigid.h() / cal.ls.h());
  return comocap::tool::kExitOk;
}

const comocap::tool::Register kBenchUwb(
    "bench", "uwb", "real UWB ranges: env-only EKF, with rigid tag distances, against least squares",
    [](CLI::App& sub) {
      auto a = std::make_shared<UwbArgs>();
      sub.add_option("--json", a->json_path, "write the results here")->required();
      sub.add_option("--ranges", a->ranges, "UWB CSV (default: the shipped LIAS-CUHKSZ mid run)");
      sub.add_option("--truth", a->truth, "motion-capture CSV for the same run");
      sub.add_option("--calibration-s", a->calibration_s, "seconds at the start used to estimate link biases");
      sub.add_option("--height-sigma", a->height_sigma, "sigma of the floor-plane height prior (m)");
      sub.add_option("--q", a->q, "process noise q (m^2/s^3); default: the tracker's default");
      sub.add_option("--plots", a->plots_dir, "write PNG figures (gnuplot) into this directory");
      return std::function<int()>([a] { return run_uwb(*a); });
    });

}  // namespace
