#include "lab/dense_baseline.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "filter/motion_model.hpp"

namespace comocap::bench {

namespace {
constexpr unsigned char kUsed = 1, kGated = 2, kDeselected = 4;
}

using filter::Method;
using filter::Structure;

DenseBaselineConfig DenseBaselineConfig::like(const filter::TrackerConfig& c) {
  DenseBaselineConfig d;
  d.method = c.method;
  d.structure = c.structure;
  d.process_noise_q = c.process_noise_q;
  d.gate_chi2 = c.gate_chi2;
  d.selection_fraction = c.selection_fraction;
  d.group_window = c.group_window;
  d.max_reference_users = c.max_reference_users;
  d.default_range_sigma = c.default_range_sigma;
  return d;
}

const char* structure_name(Method method, Structure structure) {
  if (method == Method::Joint) return "joint";
  return structure == Structure::Decoupled ? "decoupled" : "aggregate";
}

DenseBaseline::DenseBaseline(const Rig& rig, const DenseBaselineConfig& config)
    : config_(config), time_(std::numeric_limits<double>::quiet_NaN()) {
  users_ = static_cast<int>(rig.users().size());
  user_first_.assign(static_cast<size_t>(users_), 0);
  user_count_.assign(static_cast<size_t>(users_), 0);
  const auto& trs = rig.transceivers();
  for (const TransceiverDesc& t : trs) {
    if (!t.is_environment()) ++user_count_[static_cast<size_t>(rig.user_index(t.user))];
  }
  for (int u = 1; u < users_; ++u) user_first_[static_cast<size_t>(u)] = user_first_[static_cast<size_t>(u - 1)] + user_count_[static_cast<size_t>(u - 1)];
  std::vector<int> fill(user_first_);
  int bodies = 0;
  for (const TransceiverDesc& t : trs) {
    Node n;
    if (t.is_environment()) {
      n.env_position = t.position;
      n.env_variance = t.position_sigma * t.position_sigma;
    } else {
      const int u = rig.user_index(t.user);
      n.body = fill[static_cast<size_t>(u)]++;
      ++bodies;
    }
    nodes_[t.id] = n;
  }
  body_user_.assign(static_cast<size_t>(bodies), 0);
  for (int u = 0; u < users_; ++u)
    for (int k = 0; k < user_count_[static_cast<size_t>(u)]; ++k) body_user_[static_cast<size_t>(user_first_[static_cast<size_t>(u)] + k)] = u;
  started_.assign(static_cast<size_t>(bodies), 0);
  const Eigen::Index n = 6 * bodies;
  x_ = Eigen::VectorXd::Zero(n);
  if (decoupled()) {
    for (int u = 0; u < users_; ++u) Pu_.push_back(Eigen::MatrixXd::Zero(6 * user_count_[static_cast<size_t>(u)], 6 * user_count_[static_cast<size_t>(u)]));
    user_sides_.resize(static_cast<size_t>(users_));
  } else {
    P_ = Eigen::MatrixXd::Zero(n, n);
    h_ = f_ = Eigen::VectorXd::Zero(n);
  }
}

bool DenseBaseline::decoupled() const {
  return config_.method != Method::Joint && config_.structure == Structure::Decoupled;
}

const char* DenseBaseline::structure() const { return structure_name(config_.method, config_.structure); }

std::string DenseBaseline::description() const {
  const std::string common =
      "prediction per 6x6 transceiver block in place; diagonal R; each range a dense scalar row, "
      "f = P H^T by a symmetric product, P -= f f^T / s (symmetric rank one, lower triangle)";
  if (config_.method == Method::Joint) {
    return "one dense EKF over every body transceiver, ranges in time order, each linearised at the current "
           "estimate and gated on its NIS; " + common;
  }
  if (!decoupled()) {
    std::string s = "one dense EKF over every body transceiver in the paper's target/reference scheme: each user the "
                    "target in turn, its ranges in time order linearised at the current estimate, reference-reference "
                    "blocks zeroed before the target's ranges and after each update; ";
    if (config_.method == Method::MsComocap) s += "the target's candidates ranked by their H P H^T / R; ";
    if (config_.method == Method::EnvOnly) s += "environment ranges only; ";
    return s + common;
  }
  std::string s =
      "one dense EKF per user, each reference user's transceiver positions appended as consider states (its prior "
      "position covariance, no cross-covariance); the step's rows linearised at the prediction and gated on their "
      "prior NIS; ";
  if (config_.method == Method::MsComocap) {
    s += "the top fraction per kind of range kept by that prior H P H^T / R, references limited to the nearest users; ";
  }
  if (config_.method == Method::EnvOnly) s += "environment ranges only; ";
  return s + "then the rows applied one by one to that linear model (the batch update at the prediction), "
             "inter-user rows with the tracker's weight; " + common;
}

void DenseBaseline::set_initial_state(uint32_t id, const Vec3& p, const Vec3& v, double p_sigma, double v_sigma) {
  const auto it = nodes_.find(id);
  if (it == nodes_.end() || it->second.body < 0) throw std::invalid_argument("dense baseline: not a body transceiver");
  const int b = it->second.body;
  x_.segment<3>(6 * b) = p;
  x_.segment<3>(6 * b + 3) = v;
  const int u = body_user_[static_cast<size_t>(b)];
  Eigen::MatrixXd& P = decoupled() ? Pu_[static_cast<size_t>(u)] : P_;
  const Eigen::Index o = decoupled() ? 6 * (b - user_first_[static_cast<size_t>(u)]) : 6 * b;
  P.middleRows(o, 6).setZero();
  P.middleCols(o, 6).setZero();
  P.block<3, 3>(o, o).diagonal().setConstant(p_sigma * p_sigma);
  P.block<3, 3>(o + 3, o + 3).diagonal().setConstant(v_sigma * v_sigma);
  started_[static_cast<size_t>(b)] = 1;
}

void DenseBaseline::push_range(const RangeMeasurement& m) {
  const auto a = nodes_.find(m.from), b = nodes_.find(m.to);
  if (a == nodes_.end() || b == nodes_.end() || m.from == m.to) throw std::invalid_argument("dense baseline: bad range");
  Pending p{m, seq_++, &a->second, &b->second};
  if (p.m.flags & kRangeFlagDefaultSigma) p.m.sigma = config_.default_range_sigma;
  pending_.push_back(p);
}

Eigen::MatrixXd DenseBaseline::covariance() const {
  if (!decoupled()) return P_.selfadjointView<Eigen::Lower>();
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(x_.size(), x_.size());
  for (int u = 0; u < users_; ++u) {
    const Eigen::Index o = 6 * user_first_[static_cast<size_t>(u)], n = 6 * user_count_[static_cast<size_t>(u)];
    P.block(o, o, n, n) = Pu_[static_cast<size_t>(u)];
  }
  return P;
}

Vec3 DenseBaseline::position(const Node& n) const {
  return n.body >= 0 ? Vec3(x_.segment<3>(6 * n.body)) : n.env_position;
}

void DenseBaseline::advance(double t) {
  if (std::find(started_.begin(), started_.end(), 0) != started_.end()) {
    throw std::logic_error("dense baseline: every body transceiver must be started first");
  }
  auto earlier = [](const Pending& l, const Pending& r) {
    return l.m.time < r.m.time || (l.m.time == r.m.time && l.seq < r.seq);
  };
  if (std::isnan(time_)) {
    time_ = t;  // the clock starts at the earliest measurement, as the tracker's
    for (const Pending& p : pending_) time_ = std::min(time_, p.m.time);
  }
  counts_ = Counts();
  // The steps are cut from the queue as the tracker cuts them: sorted by time for the sequential
  // structures; for the decoupled one by partitioning the first few steps out of the unsorted
  // queue, then sorting the rest. A step's ranges then sit in the same order as the tracker's,
  // and candidates that tie on their score are taken in the same order (ms-comocap).
  constexpr int kPartitionedSteps = 4;
  bool sorted = !decoupled();
  if (sorted) std::sort(pending_.begin(), pending_.end(), earlier);
  size_t i = 0;
  const size_t n = pending_.size();
  for (int k = 0;; ++k) {
    if (!sorted && k == kPartitionedSteps) {
      std::sort(pending_.begin() + static_cast<std::ptrdiff_t>(i), pending_.end(), earlier);
      sorted = true;
    }
    double start = std::numeric_limits<double>::quiet_NaN();
    if (sorted) {
      if (i < n && pending_[i].m.time <= t) start = pending_[i].m.time;
    } else {
      for (size_t j = i; j < n; ++j) {
        const double tj = pending_[j].m.time;
        if (tj <= t && !(tj >= start)) start = tj;
      }
    }
    if (std::isnan(start)) break;
    const double end = start + config_.group_window;
    auto in_step = [end, t](const Pending& p) { return p.m.time <= end && p.m.time <= t; };
    size_t j = i;
    if (sorted) {
      while (j < n && in_step(pending_[j])) ++j;
    } else {
      j = static_cast<size_t>(std::partition(pending_.begin() + static_cast<std::ptrdiff_t>(i), pending_.end(), in_step) -
                              pending_.begin());
    }
    step(i, j, std::max(start, time_));
    i = j;
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(i));
  predict_to(t);
}

void DenseBaseline::predict_to(double t) {
  const double dt = t - time_;
  if (!(dt > 0.0)) return;
  if (decoupled()) {
    for (int u = 0; u < users_; ++u) {
      filter::predict_in_place(x_.segment(6 * user_first_[static_cast<size_t>(u)], 6 * user_count_[static_cast<size_t>(u)]),
                               Pu_[static_cast<size_t>(u)], dt, config_.process_noise_q, nullptr);
    }
  } else {
    filter::mirror_lower(P_);  // the updates keep the lower triangle
    filter::predict_in_place(x_, P_, dt, config_.process_noise_q, nullptr);
  }
  time_ = t;
}

void DenseBaseline::step(size_t begin, size_t end, double t) {
  predict_to(t);
  ++steps_;
  flags_.assign(end - begin, 0);
  flag_base_ = begin;
  if (decoupled()) {
    step_decoupled(begin, end, t);
  } else {
    step_dense(begin, end);
  }
  // Per range, as the tracker counts: used when a side of it was, else gated, else deselected.
  for (unsigned char f : flags_) {
    if (f & kUsed) {
      ++counts_.used;
    } else if (f & kGated) {
      ++counts_.gated;
    } else if (f & kDeselected) {
      ++counts_.deselected;
    }
  }
}

// ---- joint and aggregate --------------------------------------------------------------------

void DenseBaseline::zero_reference_blocks(int target) {
  for (int u = 0; u < users_; ++u) {
    if (u == target) continue;
    for (int v = 0; v < u; ++v) {
      if (v == target) continue;
      P_.block(6 * user_first_[static_cast<size_t>(u)], 6 * user_first_[static_cast<size_t>(v)], 6 * user_count_[static_cast<size_t>(u)],
               6 * user_count_[static_cast<size_t>(v)])
          .setZero();
    }
  }
}

void DenseBaseline::apply_range(size_t i, int target) {
  const Pending& q = pending_[i];
  unsigned char& flag = flags_[i - flag_base_];
  const Node& a = *q.a;
  const Node& b = *q.b;
  if (config_.method == Method::EnvOnly && a.body >= 0 && b.body >= 0) {
    flag |= kDeselected;
    return;
  }
  const Vec3 d = position(a) - position(b);
  const double rho = d.norm();
  if (!(rho > 1e-9)) {
    flag |= kGated;
    return;
  }
  const Vec3 u = d / rho;
  const double variance = q.m.sigma * q.m.sigma + a.env_variance + b.env_variance;
  const double y = q.m.range - rho;
  h_.setZero();
  if (a.body >= 0) h_.segment<3>(6 * a.body) = u;
  if (b.body >= 0) h_.segment<3>(6 * b.body) = -u;
  f_.noalias() = P_.selfadjointView<Eigen::Lower>() * h_;
  const double s = h_.dot(f_) + variance;
  if (!(s > 0.0) || (config_.gate_chi2 > 0.0 && y * y / s > config_.gate_chi2)) {
    flag |= kGated;
    return;
  }
  flag |= kUsed;
  x_.noalias() += f_ * (y / s);
  P_.selfadjointView<Eigen::Lower>().rankUpdate(f_, -1.0 / s);
  if (target >= 0 && users_ > 2) zero_reference_blocks(target);
}

void DenseBaseline::step_dense(size_t begin, size_t end) {
  if (config_.method == Method::Joint || config_.method == Method::EnvOnly) {
    for (size_t k = begin; k < end; ++k) apply_range(k, -1);
    return;
  }
  done_.assign(end - begin, 0);
  std::vector<size_t> candidates;
  std::vector<std::pair<double, size_t>> ranked;
  for (int k = 0; k < users_; ++k) {
    const int target = static_cast<int>((steps_ + static_cast<uint64_t>(k)) % static_cast<uint64_t>(users_));
    if (users_ > 2) zero_reference_blocks(target);
    candidates.clear();
    for (size_t i = begin; i < end; ++i) {
      if (done_[i - begin]) continue;
      const Pending& q = pending_[i];
      const bool mine = (q.a->body >= 0 && body_user_[static_cast<size_t>(q.a->body)] == target) ||
                        (q.b->body >= 0 && body_user_[static_cast<size_t>(q.b->body)] == target);
      if (!mine) continue;
      done_[i - begin] = 1;
      candidates.push_back(i);
    }
    if (config_.method == Method::MsComocap && !candidates.empty()) {
      // Section 3.3: rank by H P H^T / R of each candidate at the current estimate, from the
      // blocks its row touches, written as the tracker writes it (the first step's candidates
      // score alike up to rounding). P is held in its lower triangle.
      auto block = [this](int i, int j) -> Mat3 {
        if (i == j) return P_.block<3, 3>(6 * i, 6 * i).selfadjointView<Eigen::Lower>();
        return i > j ? Mat3(P_.block<3, 3>(6 * i, 6 * j)) : Mat3(P_.block<3, 3>(6 * j, 6 * i).transpose());
      };
      ranked.clear();
      for (size_t i : candidates) {
        const Pending& q = pending_[i];
        const Vec3 d = position(*q.a) - position(*q.b);
        const double rho = d.norm();
        double score = -1.0;
        if (rho > 1e-9) {
          const Vec3 u = d / rho;
          double s = 0.0;
          if (q.a->body >= 0) s += u.dot(block(q.a->body, q.a->body) * u);
          if (q.b->body >= 0) s += u.dot(block(q.b->body, q.b->body) * u);
          if (q.a->body >= 0 && q.b->body >= 0) s -= 2.0 * u.dot(block(q.a->body, q.b->body) * u);
          score = filter::selection_key(s / (q.m.sigma * q.m.sigma));
        }
        ranked.emplace_back(score, i);
      }
      size_t keep = static_cast<size_t>(std::ceil(config_.selection_fraction * static_cast<double>(ranked.size())));
      keep = std::min(std::max<size_t>(keep, 1), ranked.size());
      std::sort(ranked.begin(), ranked.end(), [](const auto& l, const auto& r) {
        return l.first > r.first || (l.first == r.first && l.second < r.second);
      });
      candidates.clear();
      for (size_t j = 0; j < keep; ++j) candidates.push_back(ranked[j].second);
      for (size_t j = keep; j < ranked.size(); ++j) flags_[ranked[j].second - flag_base_] |= kDeselected;
      std::sort(candidates.begin(), candidates.end());  // applied in time order
    }
    for (size_t i : candidates) apply_range(i, target);
  }
}

// ---- decoupled -------------------------------------------------------------------------------

void DenseBaseline::step_decoupled(size_t begin, size_t end, double t) {
  x_prior_ = x_;
  Pu_prior_ = Pu_;
  const bool select = config_.method == Method::MsComocap;
  const size_t k = config_.max_reference_users;
  const bool all_references = !select || k == 0 || static_cast<size_t>(users_) <= k + 1;
  if (!all_references) {
    // Each user's nearest k users by the distance between their predicted centres.
    std::vector<Vec3> centre(static_cast<size_t>(users_), Vec3::Zero());
    for (int u = 0; u < users_; ++u) {
      for (int i = 0; i < user_count_[static_cast<size_t>(u)]; ++i) centre[static_cast<size_t>(u)] += x_.segment<3>(6 * (user_first_[static_cast<size_t>(u)] + i));
      centre[static_cast<size_t>(u)] /= user_count_[static_cast<size_t>(u)];
    }
    allowed_.assign(static_cast<size_t>(users_) * k, 0);
    std::vector<std::pair<double, int>> dist;
    for (int u = 0; u < users_; ++u) {
      dist.clear();
      for (int v = 0; v < users_; ++v) {
        if (v != u) dist.emplace_back((centre[static_cast<size_t>(u)] - centre[static_cast<size_t>(v)]).squaredNorm(), v);
      }
      std::sort(dist.begin(), dist.end());
      int* a = allowed_.data() + static_cast<size_t>(u) * k;
      for (size_t j = 0; j < k; ++j) a[j] = dist[j].second;
      std::sort(a, a + k);
    }
  }
  auto allowed = [&](int u, int v) {
    if (all_references) return true;
    const int* a = allowed_.data() + static_cast<size_t>(u) * k;
    return std::binary_search(a, a + k, v);
  };
  for (auto& s : user_sides_) s.clear();
  for (size_t i = begin; i < end; ++i) {
    const Pending& q = pending_[i];
    const bool env_link = q.a->body < 0 || q.b->body < 0;
    if (config_.method == Method::EnvOnly && !env_link) {
      flags_[i - begin] |= kDeselected;
      continue;
    }
    const bool same_user = !env_link && body_user_[static_cast<size_t>(q.a->body)] == body_user_[static_cast<size_t>(q.b->body)];
    for (int side = 0; side < 2; ++side) {
      const Node& self = side == 0 ? *q.a : *q.b;
      const Node& far = side == 0 ? *q.b : *q.a;
      if (self.body < 0 || (same_user && side == 1)) continue;
      const int u = body_user_[static_cast<size_t>(self.body)];
      if (!env_link && !same_user && !allowed(u, body_user_[static_cast<size_t>(far.body)])) {
        flags_[i - begin] |= kDeselected;
        continue;
      }
      user_sides_[static_cast<size_t>(u)].push_back(static_cast<Eigen::Index>(2 * i + static_cast<size_t>(side)));
    }
  }
  for (int u = 0; u < users_; ++u) update_user(u, t, user_sides_[static_cast<size_t>(u)]);
}

void DenseBaseline::update_user(int u, double t, const std::vector<Eigen::Index>& sides) {
  const Eigen::Index m = static_cast<Eigen::Index>(sides.size());
  if (m == 0) return;
  const int first = user_first_[static_cast<size_t>(u)];
  const Eigen::Index nu = 6 * user_count_[static_cast<size_t>(u)], o = 6 * first;
  // The augmented state: the user's own [p, v], then each reference user's positions.
  std::vector<Eigen::Index> ref_offset(static_cast<size_t>(users_), -1);
  for (Eigen::Index side : sides) {
    const Pending& q = pending_[static_cast<size_t>(side / 2)];
    const Node& far = side % 2 == 0 ? *q.b : *q.a;
    if (far.body >= 0 && body_user_[static_cast<size_t>(far.body)] != u) ref_offset[static_cast<size_t>(body_user_[static_cast<size_t>(far.body)])] = 0;
  }
  Eigen::Index na = nu;
  for (int v = 0; v < users_; ++v) {
    if (ref_offset[static_cast<size_t>(v)] < 0) continue;
    ref_offset[static_cast<size_t>(v)] = na;
    na += 3 * user_count_[static_cast<size_t>(v)];
  }
  Pa_.setZero(na, na);
  Pa_.topLeftCorner(nu, nu) = Pu_prior_[static_cast<size_t>(u)];
  for (int v = 0; v < users_; ++v) {
    const Eigen::Index r0 = ref_offset[static_cast<size_t>(v)];
    if (r0 < 0) continue;
    const Eigen::MatrixXd& Pv = Pu_prior_[static_cast<size_t>(v)];
    for (int j = 0; j < user_count_[static_cast<size_t>(v)]; ++j)
      for (int i = 0; i < user_count_[static_cast<size_t>(v)]; ++i) Pa_.block<3, 3>(r0 + 3 * i, r0 + 3 * j) = Pv.block<3, 3>(6 * i, 6 * j);
  }
  // The rows, linearised at the prediction (H^T: one column per side).
  H_.setZero(na, m);
  Eigen::VectorXd y(m), r(m), w(m), hph(m);
  std::vector<unsigned char> kind(static_cast<size_t>(m)), valid(static_cast<size_t>(m), 0);
  for (Eigen::Index c = 0; c < m; ++c) {
    const Pending& q = pending_[static_cast<size_t>(sides[static_cast<size_t>(c)] / 2)];
    const bool side0 = sides[static_cast<size_t>(c)] % 2 == 0;
    const Node& self = side0 ? *q.a : *q.b;
    const Node& far = side0 ? *q.b : *q.a;
    const double d = q.m.time - t;
    const double q_drift = config_.process_noise_q * std::abs(d * d * d) / 3.0;
    const Vec3 ps = x_prior_.segment<3>(6 * self.body) + d * x_prior_.segment<3>(6 * self.body + 3);
    Vec3 po;
    double extra;
    if (far.body < 0) {
      po = far.env_position;
      extra = far.env_variance;
      kind[static_cast<size_t>(c)] = 0;
    } else {
      po = x_prior_.segment<3>(6 * far.body) + d * x_prior_.segment<3>(6 * far.body + 3);
      extra = q_drift;
      kind[static_cast<size_t>(c)] = body_user_[static_cast<size_t>(far.body)] == u ? 1 : 2;
    }
    r(c) = q.m.sigma * q.m.sigma + extra + q_drift;
    w(c) = kind[static_cast<size_t>(c)] == 2 ? config_.inter_weight : 1.0;
    const Vec3 diff = ps - po;
    const double rho = diff.norm();
    y(c) = 0.0;
    if (!(rho > 1e-9)) continue;
    const Vec3 e = diff / rho;
    valid[static_cast<size_t>(c)] = 1;
    y(c) = q.m.range - rho;
    // The row's prior H P H^T (the gate's and the ranking's) from the blocks it touches, written
    // as the tracker writes it: at the first step every candidate scores alike up to rounding.
    Eigen::Matrix<double, 12, 1> h12 = Eigen::Matrix<double, 12, 1>::Zero();
    h12.segment<3>(0) = e;
    h12.segment<3>(3) = d * e;
    const Eigen::Index ls = 6 * (self.body - first);
    const Eigen::MatrixXd& Pu = Pu_prior_[static_cast<size_t>(u)];
    hph(c) = h12.head<6>().dot(Pu.block<6, 6>(ls, ls) * h12.head<6>());
    auto col = H_.col(c);
    col.segment<6>(ls) = h12.head<6>();
    if (kind[static_cast<size_t>(c)] == 1) {
      const Eigen::Index lf = 6 * (far.body - first);
      h12.segment<3>(6) = -e;
      h12.segment<3>(9) = -d * e;
      hph(c) += h12.tail<6>().dot(Pu.block<6, 6>(lf, lf) * h12.tail<6>()) +
                2.0 * h12.head<6>().dot(Pu.block<6, 6>(ls, lf) * h12.tail<6>());
      col.segment<6>(lf) = h12.tail<6>();
    } else if (kind[static_cast<size_t>(c)] == 2) {
      const int v = body_user_[static_cast<size_t>(far.body)];
      const Eigen::Index lv = far.body - user_first_[static_cast<size_t>(v)];
      const Mat3 Pf = Pu_prior_[static_cast<size_t>(v)].block<3, 3>(6 * lv, 6 * lv);
      hph(c) += e.dot(Pf * e);
      col.segment<3>(ref_offset[static_cast<size_t>(v)] + 3 * lv) = -e;
    }
  }
  std::vector<unsigned char> kept(static_cast<size_t>(m), 1), use(static_cast<size_t>(m), 0);
  if (config_.method == Method::MsComocap) {
    std::vector<Eigen::Index> group;
    for (unsigned char kd = 0; kd < 3; ++kd) {
      group.clear();
      for (Eigen::Index c = 0; c < m; ++c)
        if (kind[static_cast<size_t>(c)] == kd) group.push_back(c);
      if (group.empty()) continue;
      const auto score = [&](Eigen::Index c) {
        return valid[static_cast<size_t>(c)] ? filter::selection_key(hph(c) / r(c)) : -1.0;
      };
      std::sort(group.begin(), group.end(), [&](Eigen::Index l, Eigen::Index rr) {
        const double sl = score(l), sr = score(rr);
        if (sl != sr) return sl > sr;
        return sides[static_cast<size_t>(l)] < sides[static_cast<size_t>(rr)];  // range, then side
      });
      size_t keep = static_cast<size_t>(std::ceil(config_.selection_fraction * static_cast<double>(group.size())));
      keep = std::min(std::max<size_t>(keep, 1), group.size());
      for (size_t j = keep; j < group.size(); ++j) {
        kept[static_cast<size_t>(group[j])] = 0;
        flags_[static_cast<size_t>(sides[static_cast<size_t>(group[j])] / 2) - flag_base_] |= kDeselected;
      }
    }
  }
  for (Eigen::Index c = 0; c < m; ++c) {
    unsigned char& flag = flags_[static_cast<size_t>(sides[static_cast<size_t>(c)] / 2) - flag_base_];
    if (!kept[static_cast<size_t>(c)]) continue;
    if (!valid[static_cast<size_t>(c)] || (config_.gate_chi2 > 0.0 && y(c) * y(c) / (hph(c) + r(c)) > config_.gate_chi2)) {
      flag |= kGated;
    } else {
      use[static_cast<size_t>(c)] = 1;
      flag |= kUsed;
    }
  }
  // The rows one by one, all linearised at the prediction: dx is the update of the augmented state.
  dx_.setZero(na);
  for (Eigen::Index c = 0; c < m; ++c) {
    if (!use[static_cast<size_t>(c)]) continue;
    const auto h = H_.col(c);
    f_.noalias() = Pa_.selfadjointView<Eigen::Lower>() * h;
    const double s = h.dot(f_) + r(c) / w(c);
    const double innovation = y(c) - h.dot(dx_);
    dx_.noalias() += f_ * (innovation / s);
    Pa_.selfadjointView<Eigen::Lower>().rankUpdate(f_, -1.0 / s);
  }
  x_.segment(o, nu) = x_prior_.segment(o, nu) + dx_.head(nu);
  Pu_[static_cast<size_t>(u)] = Pa_.topLeftCorner(nu, nu).selfadjointView<Eigen::Lower>();
}

}  // namespace comocap::bench
