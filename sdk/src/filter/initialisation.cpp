#include "filter/initialisation.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>

#include "filter/range_model.hpp"

namespace comocap::filter {

namespace {
// Multilateration: anchors whose geometry matrix has its smallest eigenvalue under
// kCoplanarRatio x its largest (or under kCoplanarRatio x kCoplanarFloor, m^2, for anchors all in
// one spot) count as coplanar (no fix).
constexpr double kCoplanarRatio = 1e-3;
constexpr double kCoplanarFloor = 1e-12;
// At most this many anchors enter one fit (a fixed array: no allocation); the lowest node indices
// heard within the window. Far more than the four a fit needs.
constexpr int kMaxAnchors = 64;
constexpr int kMinAnchors = 4;  // three ranges leave a mirror ambiguity
// Gauss-Newton on the ranges after the linear start: at most this many iterations, stopping once
// a step is under kGaussNewtonStop (m; far below any range sigma). It converges in two or three
// from the linear start.
constexpr int kGaussNewtonIterations = 10;
constexpr double kGaussNewtonStop = 1e-9;
// The fit's initial position sigma is at least this many times its RMS range residual: the
// residual measures the fit's own error only roughly (few anchors, correlated geometry).
constexpr double kResidualSigmaFactor = 3.0;
}  // namespace

void Initialisation::reset(const TrackerConfig* config, size_t bodies) {
  config_ = config;
  init_ranges_.resize(bodies * limits::kInitialisationRanges);
  init_count_.assign(bodies, 0);
  lock_.assign(bodies, Lock{});
}

void Initialisation::record_ranges(const FilterState& state, const std::vector<QueuedRange>& ranges,
                                   size_t begin, size_t end, double t) {
  for (size_t i = begin; i < end; ++i) {
    const QueuedRange& q = ranges[i];
    for (int side = 0; side < 2; ++side) {
      const int self = side == 0 ? q.a : q.b, other = side == 0 ? q.b : q.a;
      const int body = state.node[static_cast<size_t>(self)].body;
      if (body < 0 || !state.node_known(other)) continue;
      if (state.initialised[static_cast<size_t>(body)] && std::isnan(lock_[static_cast<size_t>(body)].doubt_since)) continue;
      record(body, other, q.m.range, q.m.time, t);
    }
  }
}

void Initialisation::record(int body, int node, double range, double time, double t_step) {
  // The latest range from the body to each known node, kept in ascending node order (the order
  // multilateration takes them in). When the list is full, ranges too old to be used again go
  // first; then the highest node index, if the new one is lower (multilateration takes the
  // lowest fresh ones), else the new range is not kept.
  InitRange* e = init_ranges_.data() + static_cast<size_t>(body) * limits::kInitialisationRanges;
  uint16_t& n = init_count_[static_cast<size_t>(body)];
  auto below = [](const InitRange& r, int k) { return r.node < k; };
  size_t i = static_cast<size_t>(std::lower_bound(e, e + n, node, below) - e);
  if (i < n && e[i].node == node) {
    if (e[i].time > time) return;  // keep the latest
    e[i].range = range;
    e[i].time = time;
    return;
  }
  if (n == limits::kInitialisationRanges) {
    uint16_t kept = 0;
    for (uint16_t r = 0; r < n; ++r) {
      if (!(t_step - e[r].time > config_->init_window)) e[kept++] = e[r];
    }
    n = kept;
    i = static_cast<size_t>(std::lower_bound(e, e + n, node, below) - e);
    if (n == limits::kInitialisationRanges) {
      if (i == n) return;
      --n;
    }
  }
  std::copy_backward(e + i, e + n, e + n + 1);
  e[i] = {node, range, time};
  ++n;
}

bool Initialisation::multilaterate(const FilterState& state, int body, double t, Vec3* p_out,
                                   double* p_sigma) const {
  // Least squares on |p - a_i| = r_i over known anchors heard recently. Linear start
  // (differences of squared ranges), then Gauss-Newton on the ranges themselves.
  Vec3 anchors[kMaxAnchors];
  double ranges[kMaxAnchors];
  int n = 0;
  const InitRange* heard = init_ranges_.data() + static_cast<size_t>(body) * limits::kInitialisationRanges;
  for (size_t k = 0; k < init_count_[static_cast<size_t>(body)] && n < kMaxAnchors; ++k) {
    const InitRange& e = heard[k];  // ascending node index
    if (t - e.time > config_->init_window || !state.node_known(e.node)) continue;
    anchors[n] = state.node_position(e.node);
    ranges[n] = e.range;
    ++n;
  }
  if (n < kMinAnchors) return false;
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Vec3 Atb = Vec3::Zero();
  for (int i = 1; i < n; ++i) {
    const Vec3 row = 2.0 * (anchors[i] - anchors[0]);
    const double rhs = ranges[0] * ranges[0] - ranges[i] * ranges[i] + anchors[i].squaredNorm() -
                       anchors[0].squaredNorm();
    AtA += row * row.transpose();
    Atb += row * rhs;
  }
  Eigen::SelfAdjointEigenSolver<Mat3> es(AtA, Eigen::EigenvaluesOnly);
  if (es.eigenvalues()(0) < kCoplanarRatio * std::max(es.eigenvalues()(2), kCoplanarFloor)) return false;  // coplanar anchors
  Vec3 p = AtA.ldlt().solve(Atb);
  for (int it = 0; it < kGaussNewtonIterations; ++it) {
    Mat3 JtJ = Mat3::Zero();
    Vec3 Jtr = Vec3::Zero();
    for (int i = 0; i < n; ++i) {
      const RangePrediction pr = predict_range(p, anchors[i]);
      if (!pr.valid) continue;
      JtJ += pr.unit * pr.unit.transpose();
      Jtr += pr.unit * (ranges[i] - pr.range);
    }
    const Vec3 step = JtJ.ldlt().solve(Jtr);
    p += step;
    if (step.norm() < kGaussNewtonStop) break;
  }
  double sq = 0.0;
  for (int i = 0; i < n; ++i) {
    const double e = (p - anchors[i]).norm() - ranges[i];
    sq += e * e;
  }
  const double rms = std::sqrt(sq / n);
  if (!p.allFinite() || rms > config_->multilateration_max_residual) return false;
  *p_out = p;
  *p_sigma = std::max(config_->initial_position_sigma, kResidualSigmaFactor * rms);
  return true;
}

}  // namespace comocap::filter
