#include "filter/aggregate_filter.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "filter/initialisation.hpp"
#include "filter/motion_model.hpp"
#include "filter/observability.hpp"
#include "filter/range_model.hpp"

namespace comocap::filter {

namespace {
// With this many users or fewer there is no reference-reference block: every block is kept.
constexpr int kUsersWithoutReferencePairs = 2;
}  // namespace

AggregateFilter::AggregateFilter(const FilterContext& c)
    : c_(c), config_(*c.config), policy_(*c.policy), s_(*c.state) {
  const Eigen::Index n = s_.x.size();
  P_ = Eigen::MatrixXd::Zero(n, n);
  h_ = Eigen::VectorXd::Zero(n);
  done_.assign(config_.max_pending, 0);
  scores_.reserve(config_.max_pending);
}

void AggregateFilter::start_body(int body, double p_sigma, double v_sigma) {
  const Eigen::Index o = 6 * body;
  P_.middleRows(o, 6).setZero();
  P_.middleCols(o, 6).setZero();
  P_.block<3, 3>(o, o).diagonal().setConstant(p_sigma * p_sigma);
  P_.block<3, 3>(o + 3, o + 3).diagonal().setConstant(v_sigma * v_sigma);
}

void AggregateFilter::predict(double dt) {
  predict_in_place(s_.x, P_, dt, config_.process_noise_q, s_.initialised.data());
}

void AggregateFilter::step(const StepSpan& span, double, uint64_t step) {
  const std::vector<QueuedRange>& ranges = c_.queue->ranges();
  const std::vector<QueuedFix>& fixes = c_.queue->fixes();
  const size_t r_begin = span.r_begin, r_end = span.r_end, f_begin = span.f_begin, f_end = span.f_end;
  const size_t count = r_end - r_begin;
  std::fill(done_.begin(), done_.begin() + static_cast<std::ptrdiff_t>(count), 0);
  const int users = static_cast<int>(s_.users());

  if (!policy_.targets_in_turn) {
    for (size_t i = f_begin; i < f_end; ++i) process_fix(fixes[i], -1);
    for (size_t i = r_begin; i < r_end; ++i) process_range(ranges[i], -1);
    return;
  }

  // Each user is the target in turn, starting with a rotating one.
  for (int k = 0; k < users; ++k) {
    const int target = MethodPolicy::target(step, k, users);
    drop_reference_blocks(target);
    for (size_t i = f_begin; i < f_end; ++i) {
      if (s_.user_of(fixes[i].body) == target) process_fix(fixes[i], target);
    }
    // The target's candidates: ranges with an end on the target not yet used this step.
    scores_.clear();
    for (size_t i = r_begin; i < r_end; ++i) {
      if (done_[i - r_begin]) continue;
      const QueuedRange& q = ranges[i];
      const int ba = s_.node[static_cast<size_t>(q.a)].body, bb = s_.node[static_cast<size_t>(q.b)].body;
      const bool mine = (ba >= 0 && s_.user_of(ba) == target) || (bb >= 0 && s_.user_of(bb) == target);
      if (!mine) continue;
      done_[i - r_begin] = 1;
      scores_.emplace_back(policy_.selects ? selection_score(q) : 0.0, static_cast<uint32_t>(i));
    }
    size_t keep = scores_.size();
    if (policy_.selects && !scores_.empty()) {
      // Section 3.3 (the method's policy): the kept ones first, in arrival order.
      keep = MethodPolicy::select_top(&scores_, config_.selection_fraction);
      c_.diag->deselected += scores_.size() - keep;
    }
    for (size_t j = 0; j < keep; ++j) process_range(ranges[scores_[j].second], target);
  }
}

void AggregateFilter::drop_reference_blocks(int target) {
  const int users = static_cast<int>(s_.users());
  if (users <= kUsersWithoutReferencePairs) return;
  for (int u = 0; u < users; ++u) {
    if (u == target) continue;
    for (int v = 0; v < users; ++v) {
      if (v == target || v == u) continue;
      P_.block(6 * s_.user_first[static_cast<size_t>(u)], 6 * s_.user_first[static_cast<size_t>(v)],
               6 * s_.user_count[static_cast<size_t>(u)], 6 * s_.user_count[static_cast<size_t>(v)])
          .setZero();
    }
  }
}

double AggregateFilter::selection_score(const QueuedRange& q) const {
  const FilterState::Node& na = s_.node[static_cast<size_t>(q.a)];
  const FilterState::Node& nb = s_.node[static_cast<size_t>(q.b)];
  if (!s_.node_known(q.a) || !s_.node_known(q.b)) return -1.0;
  const RangePrediction pr = predict_range(s_.node_position(q.a), s_.node_position(q.b));
  if (!pr.valid) return -1.0;
  // H P H^T for a row with +u at a and -u at b.
  double s = 0.0;
  if (na.body >= 0) s += pr.unit.dot(P_.block<3, 3>(6 * na.body, 6 * na.body) * pr.unit);
  if (nb.body >= 0) s += pr.unit.dot(P_.block<3, 3>(6 * nb.body, 6 * nb.body) * pr.unit);
  if (na.body >= 0 && nb.body >= 0) {
    s -= 2.0 * pr.unit.dot(P_.block<3, 3>(6 * na.body, 6 * nb.body) * pr.unit);
  }
  return selection_key(s / (q.m.sigma * q.m.sigma));
}

void AggregateFilter::process_range(const QueuedRange& q, int target_user) {
  StepDiagnostics& diag = *c_.diag;
  ObservabilityMonitor& monitor = *c_.monitor;
  const FilterState::Node& na = s_.node[static_cast<size_t>(q.a)];
  const FilterState::Node& nb = s_.node[static_cast<size_t>(q.b)];
  const bool env_link = na.body < 0 || nb.body < 0;
  if (!policy_.uses_range(env_link)) {
    ++diag.deselected;
    return;
  }
  if (!s_.node_known(q.a) || !s_.node_known(q.b)) {
    ++diag.deferred;
    return;
  }
  const RangePrediction pr = predict_range(s_.node_position(q.a), s_.node_position(q.b));
  if (!pr.valid) {
    ++diag.gated;
    ++diag.total_gated;
    return;
  }
  double variance = q.m.sigma * q.m.sigma + na.env_variance + nb.env_variance;
  const double innovation = q.m.range - pr.range;  // eq 16
  double nis = 0.0;
  const int b1 = na.body >= 0 ? na.body : nb.body;
  const Vec3 c1 = na.body >= 0 ? pr.unit : Vec3(-pr.unit);
  const int b2 = (na.body >= 0 && nb.body >= 0) ? nb.body : -1;
  // The anchoring geometry for the monitor, taken where H was linearised (so that the rigid
  // modes it tests stay exactly in the null space of the rows it accumulates).
  const Vec3 linearised_at = s_.x.segment<3>(6 * b1);
  const bool used =
      scalar_update(b1, c1, b2, -pr.unit, innovation, variance, target_user, config_.gate_chi2, &nis);
  if (used) {
    ++diag.used;
    ++diag.total_used;
    diag.nis_sum += nis;
  } else {
    ++diag.gated;
    ++diag.total_gated;
  }
  c_.init->count_gate(b1, !used);
  if (b2 >= 0) c_.init->count_gate(b2, !used);
  const int u1 = s_.user_of(b1);
  monitor.add_innovation(q.m.time, u1, nis, !used);
  if (b2 >= 0 && s_.user_of(b2) != u1) {
    monitor.add_innovation(q.m.time, s_.user_of(b2), nis, !used);
  }
  if (!used) return;
  if (env_link) {
    monitor.add_anchor_range(q.m.time, b1, linearised_at, c1, variance);
  } else if (s_.user_of(b2) != u1) {
    monitor.add_link(q.m.time, u1, s_.user_of(b2));
  }
}

void AggregateFilter::process_fix(const QueuedFix& q, int target_user) {
  StepDiagnostics& diag = *c_.diag;
  if (!s_.initialised[static_cast<size_t>(q.body)]) return;
  const Eigen::Index o = 6 * q.body;
  const Vec3 y = q.f.position - s_.x.segment<3>(o);
  const Vec3 linearised_at = s_.x.segment<3>(o);
  // Gate on the full 3-D innovation: NIS = y^T S^-1 y with S = P_pp + R (Cholesky solve).
  const Mat3 S = P_.block<3, 3>(o, o) + q.f.covariance;
  Eigen::LLT<Mat3> llt(S);
  if (llt.info() != Eigen::Success) {
    ++diag.gated;
    ++diag.total_gated;
    return;
  }
  const double nis3 = y.dot(llt.solve(y));
  if (c_.gate_chi2_3 > 0.0 && nis3 > c_.gate_chi2_3) {
    ++diag.gated;
    ++diag.total_gated;
    c_.monitor->add_innovation(q.f.time, s_.user_of(q.body), nis3 / 3.0, true);
    return;
  }
  // Whiten R = L L^T: rows of L^-1 H are independent unit-variance scalar measurements.
  Eigen::LLT<Mat3> rllt(q.f.covariance);
  const Mat3 Linv = rllt.matrixL().solve(Mat3::Identity());
  const Vec3 yw = Linv * q.f.position;
  for (int k = 0; k < 3; ++k) {
    const Vec3 c = Linv.row(k).transpose();
    const double innovation = yw(k) - c.dot(s_.x.segment<3>(o));
    double nis = 0.0;
    scalar_update(q.body, c, -1, Vec3::Zero(), innovation, 1.0, target_user, 0.0, &nis);
  }
  ++diag.used;
  ++diag.total_used;
  diag.nis_sum += nis3 / 3.0;
  c_.monitor->add_innovation(q.f.time, s_.user_of(q.body), nis3 / 3.0, false);
  c_.monitor->add_fix(q.f.time, q.body, linearised_at, rllt.solve(Mat3::Identity()));
}

bool AggregateFilter::scalar_update(int b1, const Vec3& c1, int b2, const Vec3& c2, double innovation,
                                    double variance, int target_user, double gate, double* nis) {
  Eigen::VectorXd& x = s_.x;
  const Eigen::Index o1 = 6 * b1, o2 = 6 * b2;
  // Step 1: h = P H^T from the six non-zero columns of H only.
  h_.noalias() = P_.middleCols<3>(o1) * c1;
  if (b2 >= 0) h_.noalias() += P_.middleCols<3>(o2) * c2;
  // Step 2: innovation variance s = H P H^T + R, and the gate on NIS = y^2 / s.
  double hph = c1.dot(h_.segment<3>(o1));
  if (b2 >= 0) hph += c2.dot(h_.segment<3>(o2));
  const double s = hph + variance;
  *nis = innovation * innovation / s;
  if (!(s > 0.0) || (gate > 0.0 && *nis > gate)) return false;
  // Step 3: gain K = h / s, kept as g = h / sqrt(s) so that the covariance update
  // P <- P - g g^T (the Joseph form with the optimal gain) is symmetric to the last bit.
  const double root = std::sqrt(s);
  h_ /= root;
  x.noalias() += h_ * (innovation / root);
  // Step 4: the covariance, over the blocks the method keeps.
  const int users = static_cast<int>(s_.users());
  if (!policy_.targets_in_turn || target_user < 0 || users <= kUsersWithoutReferencePairs) {
    for (Eigen::Index j = 0; j < h_.size(); ++j) {
      const double gj = h_(j);
      if (gj != 0.0) P_.col(j).noalias() -= h_ * gj;
    }
    return true;
  }
  // comocap: the target's columns (all rows), each reference user's own block, and the target's
  // rows mirrored from its columns. Reference-reference blocks stay dropped.
  const Eigen::Index t0 = 6 * s_.user_first[static_cast<size_t>(target_user)];
  const Eigen::Index tn = 6 * s_.user_count[static_cast<size_t>(target_user)];
  for (Eigen::Index j = t0; j < t0 + tn; ++j) P_.col(j).noalias() -= h_ * h_(j);
  for (size_t u = 0; u < s_.users(); ++u) {
    if (static_cast<int>(u) == target_user) continue;
    const Eigen::Index u0 = 6 * s_.user_first[u], un = 6 * s_.user_count[u];
    for (Eigen::Index j = u0; j < u0 + un; ++j) {
      P_.col(j).segment(u0, un).noalias() -= h_.segment(u0, un) * h_(j);
    }
    P_.block(t0, u0, tn, un) = P_.block(u0, t0, un, tn).transpose();
  }
  return true;
}

}  // namespace comocap::filter
