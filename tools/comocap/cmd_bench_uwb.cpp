// `comocap bench uwb`: real UWB two-way ranges (8 anchors, 3 tags on a trolley, motion-capture
// truth) tracked as one user with the env-only filter, plain and with the tags' rigid distances
// as intra-user ranges, against per-epoch least-squares multilateration.
//
// Everything fitted (the truth's quaternion convention, the ranging-error model, the range sigma)
// is fitted on one calibration segment only (--calibration-start-s, --calibration-s; default the
// first 10 s) against the truth; every epoch outside it is scored. The JSON says which is which
// (fitted_on, scored_on).
//
// Data quirks (samples/data/PROVENANCE.md) and how they are handled:
//  - the truth's quaternion convention: 16 tried (both orders, inverse, a half turn of the body
//    frame); the one leaving the smallest calibrated residual spread on the segment is used;
//  - bias: a ranging-error model (--bias-model) fitted on the segment and applied to the ranges of
//    every estimator alike: per-device antenna delays (default; 8 anchors + 3 tags), per-link
//    constants, per-link affine in the distance, or device delays plus a common scale. The range
//    sigma given to the estimators is the robust (1.4826 x MAD) spread of the calibrated residuals
//    on the segment;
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
#include <map>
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
  double calibration_start_s = 0.0;  // the calibration segment's start, seconds from the first epoch
  std::string bias_model = "device";
  double gate_chi2 = 16.0;  // the EKFs' innovation gate (the tracker's default)
  double q = 0.0;  // 0 = the tracker's default
  double height_sigma = 0.1;  // m, the floor-plane prior
  double online_tau_s = 0.0;  // > 0: also estimate link biases online with this time constant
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

// Online link bias: the part of each tag's range residuals (against the EKF's own estimate) that no
// shift of the tag can explain, i.e. e - H (H^T H)^-1 H^T e with H the line-of-sight rows, is
// folded into a slowly moving per-link bias. A common offset of all links, the main NLOS effect,
// is almost orthogonal to H for a tag inside the anchor ring, so it is seen; a position error is
// not mistaken for a bias.
void update_online_bias(const filter::Tracker& tracker, const double* r, double alpha, double* bias) {
  for (int k = 0; k < kTags; ++k) {
    filter::TransceiverEstimate est;
    tracker.estimate(100 + static_cast<uint32_t>(k), &est);
    if (!est.initialised) continue;
    Eigen::Matrix<double, kAnchors, 3> H;
    Eigen::Matrix<double, kAnchors, 1> res;
    int n = 0;
    int idx[kAnchors];
    for (int a = 0; a < kAnchors; ++a) {
      const double ra = r[a * kTags + k];
      if (!std::isfinite(ra)) continue;
      const Vec3 d = est.position - kAnchorPos[a];
      const double len = d.norm();
      if (len < 1e-6) continue;
      H.row(n) = (d / len).transpose();
      res(n) = ra - bias[a * kTags + k] - len;
      idx[n++] = a;
    }
    if (n < 5) continue;
    const auto Hn = H.topRows(n);
    const Mat3 HtH = Hn.transpose() * Hn + 1e-9 * Mat3::Identity();
    const Vec3 shift = HtH.ldlt().solve(Hn.transpose() * res.head(n));
    const Eigen::VectorXd unexplained = res.head(n) - Hn * shift;
    for (int i = 0; i < n; ++i) {
      const double e = std::clamp(unexplained(i), -0.9, 0.9);  // an outlier moves it a little only
      bias[idx[i] * kTags + k] += alpha * e;
    }
  }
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

// The ranging-error model fitted on the calibration segment: range = d + c[l] + k[l] d for link l
// (anchor a, tag t: l = a * 3 + t) and true distance d; the calibrated range is (range - c) / (1 + k).
//  - constant: c per link, the median of range - d (24 numbers), k = 0;
//  - affine: c and k per link (48 numbers), a range-dependent bias per link;
//  - device: c = anchor delay + tag delay (8 + 3 numbers, one of them a gauge), k = 0;
//  - device-scale: device plus one common scale error k (12 numbers).
// Everything but constant is a robust (Huber, then Tukey) linear fit of range - d.
enum class BiasKind { Constant, Affine, Device, DeviceScale };
const char* bias_kind_name(BiasKind k) {
  switch (k) {
    case BiasKind::Constant: return "constant";
    case BiasKind::Affine: return "affine";
    case BiasKind::Device: return "device";
    case BiasKind::DeviceScale: return "device-scale";
  }
  return "?";
}

struct BiasModel {
  BiasKind kind = BiasKind::Constant;
  double c[kAnchors * kTags] = {}, k[kAnchors * kTags] = {};
  double anchor_delay[kAnchors] = {}, tag_delay[kTags] = {}, scale = 0;  // device, device-scale
  int parameters = 0;
  double correct(int l, double r) const { return (r - c[l]) / (1.0 + k[l]); }
};

struct CalSample {
  int link;
  double t, d, res;  // seconds from the first epoch, true distance, range - d
};

BiasModel fit_bias(BiasKind kind, const std::vector<CalSample>& samples) {
  BiasModel m;
  m.kind = kind;
  if (kind == BiasKind::Constant) {
    std::vector<std::vector<double>> per(kAnchors * kTags);
    for (const CalSample& s : samples) per[static_cast<size_t>(s.link)].push_back(s.res);
    for (int l = 0; l < kAnchors * kTags; ++l) m.c[l] = per[static_cast<size_t>(l)].empty() ? 0.0 : median(per[static_cast<size_t>(l)]);
    m.parameters = kAnchors * kTags;
    return m;
  }
  const int np = kind == BiasKind::Affine ? 2 * kAnchors * kTags : kAnchors + kTags + (kind == BiasKind::DeviceScale ? 1 : 0);
  m.parameters = kind == BiasKind::Affine ? np : np - 1;  // device delays: one common offset is a gauge
  // One sample's design row: at most three non-zeros.
  auto row = [&](const CalSample& s, int idx[3], double val[3]) {
    const int a = s.link / kTags, t = s.link % kTags;
    if (kind == BiasKind::Affine) {
      idx[0] = 2 * s.link, val[0] = 1, idx[1] = 2 * s.link + 1, val[1] = s.d;
      return 2;
    }
    idx[0] = a, val[0] = 1, idx[1] = kAnchors + t, val[1] = 1;
    if (kind == BiasKind::DeviceScale) {
      idx[2] = kAnchors + kTags, val[2] = s.d;
      return 3;
    }
    return 2;
  };
  // Start from the per-link medians' residuals for the scale, then iterate reweighted least squares.
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(np);
  std::vector<double> w(samples.size(), 1.0), res(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) res[i] = samples[i].res;
  {
    const BiasModel c = fit_bias(BiasKind::Constant, samples);
    for (size_t i = 0; i < samples.size(); ++i) res[i] = samples[i].res - c.c[samples[i].link];
  }
  for (int iter = 0; iter < 20; ++iter) {
    std::vector<double> absr(res.size());
    for (size_t i = 0; i < res.size(); ++i) absr[i] = std::fabs(res[i]);
    const double s = std::max(1e-3, 1.4826 * median(absr));
    for (size_t i = 0; i < res.size(); ++i) {
      const double u = res[i] / s;
      if (iter < 5) {
        w[i] = std::fabs(u) <= 1.345 ? 1.0 : 1.345 / std::fabs(u);  // Huber
      } else {
        const double v = u / 4.685;  // Tukey bisquare: the heavy NLOS tail gets no weight
        w[i] = std::fabs(v) < 1.0 ? (1 - v * v) * (1 - v * v) : 0.0;
      }
    }
    Eigen::MatrixXd A = 1e-6 * Eigen::MatrixXd::Identity(np, np);  // the ridge fixes the device gauge
    Eigen::VectorXd b = Eigen::VectorXd::Zero(np);
    for (size_t i = 0; i < samples.size(); ++i) {
      int idx[3];
      double val[3];
      const int n = row(samples[i], idx, val);
      for (int p = 0; p < n; ++p) {
        b(idx[p]) += w[i] * val[p] * samples[i].res;
        for (int q = 0; q < n; ++q) A(idx[p], idx[q]) += w[i] * val[p] * val[q];
      }
    }
    theta = A.ldlt().solve(b);
    for (size_t i = 0; i < samples.size(); ++i) {
      int idx[3];
      double val[3];
      const int n = row(samples[i], idx, val);
      double pred = 0;
      for (int p = 0; p < n; ++p) pred += val[p] * theta(idx[p]);
      res[i] = samples[i].res - pred;
    }
  }
  for (int l = 0; l < kAnchors * kTags; ++l) {
    const int a = l / kTags, t = l % kTags;
    if (kind == BiasKind::Affine) {
      m.c[l] = theta(2 * l), m.k[l] = theta(2 * l + 1);
    } else {
      m.c[l] = theta(a) + theta(kAnchors + t);
      m.k[l] = kind == BiasKind::DeviceScale ? theta(kAnchors + kTags) : 0.0;
    }
  }
  if (kind != BiasKind::Affine) {
    // Report the delays with the tags' mean delay at zero (the gauge).
    const double tag_mean = (theta(kAnchors) + theta(kAnchors + 1) + theta(kAnchors + 2)) / kTags;
    for (int a = 0; a < kAnchors; ++a) m.anchor_delay[a] = theta(a) + tag_mean;
    for (int t = 0; t < kTags; ++t) m.tag_delay[t] = theta(kAnchors + t) - tag_mean;
    if (kind == BiasKind::DeviceScale) m.scale = theta(kAnchors + kTags);
  }
  return m;
}

bool parse_bias_kind(const std::string& s, BiasKind* out) {
  for (BiasKind k : {BiasKind::Constant, BiasKind::Affine, BiasKind::Device, BiasKind::DeviceScale}) {
    if (s == bias_kind_name(k)) {
      *out = k;
      return true;
    }
  }
  return false;
}

// The robust spread (1.4826 x median absolute value) of the calibrated residuals.
double calibrated_sigma(const BiasModel& m, const std::vector<CalSample>& samples) {
  std::vector<double> spread;
  spread.reserve(samples.size());
  for (const CalSample& s : samples) spread.push_back(std::fabs(m.correct(s.link, s.d + s.res) - s.d));
  return 1.4826 * median(spread);
}

int run_uwb(const UwbArgs& args) {
  const std::string dir = COMOCAP_SOURCE_DIR "/samples/data/uwb/lias_cuhksz/";
  const std::string ranges_path = args.ranges.empty() ? dir + "UWB_dynamic_exp_mid.csv" : args.ranges;
  const std::string truth_path = args.truth.empty() ? dir + "motion_capture_dynamic_exp_mid.csv" : args.truth;
  auto fail = [](const Status& s) {
    std::cerr << "comocap bench uwb: " << s.message() << "\n";
    return s.code() == COMOCAP_ERROR_PARSE || s.code() == COMOCAP_ERROR_FILE_IO ? comocap::tool::kExitBadInput
                                                                                 : comocap::tool::kExitFailure;
  };
  if (!(args.calibration_s > 0.0)) return fail({COMOCAP_ERROR_PARSE, "--calibration-s must be > 0"});
  if (!(args.calibration_start_s >= 0.0)) return fail({COMOCAP_ERROR_PARSE, "--calibration-start-s must be >= 0"});
  BiasKind bias_kind;
  if (!parse_bias_kind(args.bias_model, &bias_kind)) {
    return fail({COMOCAP_ERROR_PARSE, "--bias-model \"" + args.bias_model + "\" is not constant, affine, device or device-scale"});
  }
  std::vector<Epoch> epochs;
  std::vector<Pose> poses;
  if (Status s = load_ranges(ranges_path, &epochs); !s) return fail(s);
  if (Status s = load_truth(truth_path, &poses); !s) return fail(s);

  // Everything fitted (quaternion convention, ranging-error model, range sigma) is fitted on the
  // calibration segment [cal_begin, cal_end] (seconds from the first UWB epoch); every epoch outside
  // it is scored.
  const double t_start = epochs.front().t;
  const double cal_begin = args.calibration_start_s, cal_end = args.calibration_start_s + args.calibration_s;
  const double run_end = epochs.back().t - t_start;
  if (cal_end > run_end) {
    return fail({COMOCAP_ERROR_PARSE, ranges_path + ": the calibration segment ends at " + std::to_string(cal_end) +
                                          " s, after the run (" + std::to_string(run_end) + " s)"});
  }
  auto in_calibration = [&](const Epoch& e) { return e.t - t_start >= cal_begin && e.t - t_start <= cal_end; };
  auto calibration_samples = [&](const QuatConvention& conv) {
    std::vector<CalSample> out;
    for (const Epoch& e : epochs) {
      if (!in_calibration(e)) continue;
      Vec3 tags[kTags];
      if (!truth_tags(poses, e.t, conv, tags)) continue;
      for (int l = 0; l < kAnchors * kTags; ++l) {
        if (!std::isfinite(e.r[l])) continue;
        const double d = (tags[l % kTags] - kAnchorPos[l / kTags]).norm();
        out.push_back({l, e.t - t_start, d, e.r[l] - d});
      }
    }
    return out;
  };

  // 1. Quaternion convention (PROVENANCE.md: the README's (w,x,y,z) order is in doubt): 16 are tried
  // (both orders, the rotation or its inverse, a half turn between the rigid body's frame and the
  // README's tag frame). For each, the per-link constant bias is fitted on the calibration segment
  // and the convention that leaves the smallest robust residual spread there is used, i.e. the
  // convention and the link biases are fitted together. (The raw residual, without the bias fit,
  // is dominated by the ~0.18 m mean bias and picks the wrong order on some segments.)
  std::vector<QuatConvention> conventions;
  for (int order = 0; order < 2; ++order)
    for (int inv = 0; inv < 2; ++inv)
      for (int turn = 0; turn < 4; ++turn) conventions.push_back({order == 1, inv == 1, turn});
  std::vector<double> residual(conventions.size());
  for (size_t c = 0; c < conventions.size(); ++c) {
    const std::vector<CalSample> cs = calibration_samples(conventions[c]);
    residual[c] = cs.empty() ? HUGE_VAL : calibrated_sigma(fit_bias(BiasKind::Constant, cs), cs);
  }
  const size_t best_conv = static_cast<size_t>(std::min_element(residual.begin(), residual.end()) - residual.begin());
  const QuatConvention conv = conventions[best_conv];
  if (!std::isfinite(residual[best_conv])) {
    return fail({COMOCAP_ERROR_PARSE, truth_path + ": no truth pose inside the calibration segment"});
  }

  // 2. Ranging-error model and range sigma from the calibration segment.
  const std::vector<CalSample> cal = calibration_samples(conv);
  double z0 = 0;
  for (const Vec3& a : kAnchorPos) z0 += a.z() / kAnchors;
  // Two-fold cross-validation inside the calibration segment (first half against second half): each
  // model fitted on one half, least squares run on the other half with it, horizontal RMS against
  // the truth. The basis for choosing a model without looking at the scored part.
  std::map<std::string, double> cv;
  {
    const double mid = 0.5 * (cal_begin + cal_end);
    std::vector<CalSample> half[2];
    for (const CalSample& c : cal) half[c.t < mid ? 0 : 1].push_back(c);
    for (BiasKind k : {BiasKind::Constant, BiasKind::Affine, BiasKind::Device, BiasKind::DeviceScale}) {
      Score sc;
      for (int fold = 0; fold < 2; ++fold) {
        if (half[fold].empty()) continue;
        const BiasModel m = fit_bias(k, half[fold]);
        const double s = std::max(0.02, calibrated_sigma(m, half[fold]));
        Eigen::Vector2d prev[kTags] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
        for (const Epoch& e : epochs) {
          const double te = e.t - t_start;
          if (!in_calibration(e) || (te < mid) != (fold == 1)) continue;
          Vec3 tags[kTags];
          if (!truth_tags(poses, e.t, conv, tags)) continue;
          double r[kAnchors * kTags];
          for (int l = 0; l < kAnchors * kTags; ++l) r[l] = m.correct(l, e.r[l]);
          for (int t = 0; t < kTags; ++t) {
            Eigen::Vector2d p;
            if (!solve_ls(r, t, z0, s, prev[t], &p)) continue;
            prev[t] = p;
            sc.add(Vec3(p.x(), p.y(), z0) - tags[t]);
          }
        }
      }
      cv[bias_kind_name(k)] = sc.h();
    }
  }
  const BiasModel bias = fit_bias(bias_kind, cal);
  const double sigma = std::max(0.02, calibrated_sigma(bias, cal));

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
    cfg.gate_chi2 = args.gate_chi2;
    return filter::Tracker::create(rig, cfg, out);
  };

  struct Variant {
    bool calibrated;
    Score ls, ekf, ekf_rigid;
  };
  Variant variants[2] = {{true, {}, {}, {}}, {false, {}, {}, {}}};
  for (Variant& v : variants) {
    std::unique_ptr<filter::Tracker> plain, rigid;
    if (Status s = make_tracker(filter::Method::EnvOnly, &plain); !s) return fail(s);
    if (Status s = make_tracker(filter::Method::Comocap, &rigid); !s) return fail(s);
    double next_height_fix = -1.0;
    double online_plain[kAnchors * kTags] = {}, online_rigid[kAnchors * kTags] = {};
    double last_t = epochs.front().t;
    bool started = false;
    Eigen::Vector2d ls_prev[kTags];
    for (int k = 0; k < kTags; ++k) ls_prev[k] = Eigen::Vector2d(0, 0);
    std::ofstream plot;
    if (v.calibrated && !args.plots_dir.empty()) {
      std::filesystem::create_directories(args.plots_dir + "/uwb_data");
      plot.open(args.plots_dir + "/uwb_data/uwb_series.dat");
      plot << "# t_s truth_x truth_y ls_x ls_y ekf_x ekf_y ekf_rigid_x ekf_rigid_y ls_err_h ekf_err_h ekf_rigid_err_h (tag 0, scored epochs)\n";
    }
    for (const Epoch& e : epochs) {
      double r[kAnchors * kTags];
      for (int l = 0; l < kAnchors * kTags; ++l) r[l] = v.calibrated ? bias.correct(l, e.r[l]) : e.r[l];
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
          m.sigma = sigma;
          m.range = std::max(0.0, r[a * kTags + k] - online_plain[a * kTags + k]);
          plain->push_range(m);
          m.range = std::max(0.0, r[a * kTags + k] - online_rigid[a * kTags + k]);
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
      if (args.online_tau_s > 0.0) {
        const double alpha = std::min(1.0, (e.t - last_t) / args.online_tau_s);
        update_online_bias(*plain, r, alpha, online_plain);
        update_online_bias(*rigid, r, alpha, online_rigid);
      }
      last_t = e.t;
      if (in_calibration(e)) continue;
      Vec3 tags[kTags];
      if (!truth_tags(poses, e.t, conv, tags)) continue;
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

  const Variant& calv = variants[0];
  const Variant& raw = variants[1];
  nlohmann::json j;
  j["ranges_file"] = ranges_path;
  j["truth_file"] = truth_path;
  j["epochs"] = epochs.size();
  j["fitted_on"] = {{"start_s", cal_begin}, {"end_s", cal_end}};
  nlohmann::json scored = nlohmann::json::array();
  if (cal_begin > 0.0) scored.push_back({{"start_s", 0.0}, {"end_s", cal_begin}});
  if (cal_end < run_end) scored.push_back({{"start_s", cal_end}, {"end_s", run_end}});
  j["scored_on"] = scored;
  j["fitted"] = {"quaternion_convention", "per_link_bias_m (bias_model)", "range_sigma_m"};
  j["calibration_samples"] = cal.size();
  j["scored_tag_epochs"] = calv.ekf.n;
  j["quaternion_convention"] = conv.name();
  nlohmann::json check = nlohmann::json::object();
  for (size_t c = 0; c < conventions.size(); ++c) check[conventions[c].name()] = residual[c];
  j["quaternion_check_calibrated_sigma_m"] = check;
  j["rms_kind"] = "ls_rms_m, ekf_rms_m, ekf_rigid_rms_m: horizontal (x, y) RMS over the three tags and every epoch outside the calibration segment (scored_on); *_3d_m: 3-D RMS";
  j["bias_model"] = bias_kind_name(bias_kind);
  j["bias_parameters"] = bias.parameters;
  j["bias_model_cv_ls_rms_m"] = cv;
  j["bias_handling"] = std::string("ranging-error model '") + bias_kind_name(bias_kind) +
                       "' fitted on the calibration segment (fitted_on) against the truth, applied to every range of "
                       "least squares and both EKFs alike" +
                       (args.online_tau_s > 0 ? "; the EKFs also estimate a per-link bias online (the residual part no tag shift explains, time constant online_bias_s)" : "");
  j["online_bias_s"] = args.online_tau_s;
  j["outlier_handling"] = "gated: EKF innovation gate NIS gate_chi2; least squares drops ranges with a residual over 3 sigma and solves again";
  j["gate_chi2"] = args.gate_chi2;
  j["height_handling"] = "anchors are coplanar (z about 1.044 m): least squares solves x, y at the anchors' mean height; the EKF estimates 3-D";
  j["calibration_s"] = args.calibration_s;
  j["calibration_start_s"] = args.calibration_start_s;
  j["range_sigma_m"] = sigma;
  j["per_link_bias_m"] = std::vector<double>(bias.c, bias.c + kAnchors * kTags);
  j["per_link_scale"] = std::vector<double>(bias.k, bias.k + kAnchors * kTags);
  if (bias_kind == BiasKind::Device || bias_kind == BiasKind::DeviceScale) {
    j["anchor_delay_m"] = std::vector<double>(bias.anchor_delay, bias.anchor_delay + kAnchors);
    j["tag_delay_m"] = std::vector<double>(bias.tag_delay, bias.tag_delay + kTags);
    j["range_scale"] = bias.scale;
  }
  j["process_noise_q"] = q;
  j["height_prior"] = "both EKFs: a position fix of each tag's height at the anchors' mean height, 10 Hz, sigma 0.1 m, x/y free (sigma 100 m)";
  j["rigid_method"] = "the rigid variant runs the comocap method (env-only drops intra-user ranges by design); with one user it is the same EKF plus the three tag-to-tag distances at 5 mm";
  j["initialisation"] = "first least-squares fix, 0.5 m and 0.5 m/s sigma";
  j["ls_rms_m"] = calv.ls.h();
  j["ekf_rms_m"] = calv.ekf.h();
  j["ekf_rigid_rms_m"] = calv.ekf_rigid.h();
  j["ls_rms_3d_m"] = calv.ls.d3();
  j["ekf_rms_3d_m"] = calv.ekf.d3();
  j["ekf_rigid_rms_3d_m"] = calv.ekf_rigid.d3();
  j["ekf_over_ls"] = calv.ekf.h() / calv.ls.h();
  j["ekf_rigid_over_ls"] = calv.ekf_rigid.h() / calv.ls.h();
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
       << "set output '" << args.plots_dir << "/uwb_track.png'\nset multiplot layout 1,2 title 'LIAS-CUHKSZ planar dynamic (mid), tag 0, scored epochs'\n"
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
  std::printf("bench uwb: %zu epochs; fitted on %.1f-%.1f s, scored on the rest (%ld tag-epochs)\n", epochs.size(),
              cal_begin, cal_end, calv.ekf.n);
  std::printf("quaternion convention %s (calibrated residual spread %.4f m; plain w,x,y,z %.4f m, plain x,y,z,w %.4f m)\n",
              conv.name().c_str(), residual[best_conv], residual[0], residual[8]);
  std::printf("bias model %s (%d parameters); sigma %.3f m; outliers gated\n", bias_kind_name(bias_kind), bias.parameters, sigma);
  std::printf("calibration-segment cross-validation (held-out least-squares horizontal RMS, m):");
  for (const auto& [name, value] : cv) std::printf(" %s %.4f", name.c_str(), value);
  std::printf("\n");
  std::printf("%-22s %12s %10s %12s %10s\n", "estimator", "horiz_rms_m", "3d_rms_m", "raw_horiz_m", "raw_3d_m");
  std::printf("%-22s %12.3f %10.3f %12.3f %10.3f\n", "least squares", calv.ls.h(), calv.ls.d3(), raw.ls.h(), raw.ls.d3());
  std::printf("%-22s %12.3f %10.3f %12.3f %10.3f\n", "ekf (env-only)", calv.ekf.h(), calv.ekf.d3(), raw.ekf.h(), raw.ekf.d3());
  std::printf("%-22s %12.3f %10.3f %12.3f %10.3f\n", "ekf + rigid distances", calv.ekf_rigid.h(), calv.ekf_rigid.d3(), raw.ekf_rigid.h(), raw.ekf_rigid.d3());
  std::printf("ekf/ls %.2f, ekf_rigid/ls %.2f (horizontal); raw: no bias correction\n", calv.ekf.h() / calv.ls.h(),
              calv.ekf_rigid.h() / calv.ls.h());
  return comocap::tool::kExitOk;
}

const comocap::tool::Register kBenchUwb(
    "bench", "uwb", "real UWB ranges: env-only EKF, with rigid tag distances, against least squares",
    [](CLI::App& sub) {
      auto a = std::make_shared<UwbArgs>();
      sub.add_option("--json", a->json_path, "write the results here")->required();
      sub.add_option("--ranges", a->ranges, "UWB CSV (default: the shipped LIAS-CUHKSZ mid run)");
      sub.add_option("--truth", a->truth, "motion-capture CSV for the same run");
      sub.add_option("--calibration-s", a->calibration_s, "length (s) of the calibration segment: everything fitted is fitted there, the rest is scored");
      sub.add_option("--calibration-start-s", a->calibration_start_s, "start of the calibration segment, seconds from the first epoch (default 0)");
      sub.add_option("--bias-model", a->bias_model, "ranging-error model: constant, affine, device or device-scale");
      sub.add_option("--gate-chi2", a->gate_chi2, "the EKFs' 1-dof innovation gate (NIS); default 16 (4 sigma)");
      sub.add_option("--online-bias-s", a->online_tau_s, "also estimate link biases online, time constant (s); 0 = off");
      sub.add_option("--height-sigma", a->height_sigma, "sigma of the floor-plane height prior (m)");
      sub.add_option("--q", a->q, "process noise q (m^2/s^3); default: the tracker's default");
      sub.add_option("--plots", a->plots_dir, "write PNG figures (gnuplot) into this directory");
      return std::function<int()>([a] { return run_uwb(*a); });
    });

}  // namespace
