// The decoupled structure: one EKF per user, batched square-root information updates.
//
// Per step (the measurements of one time, or of one group window starting at t):
//  1. each range side is linearised at the prediction, at its own time t_i = t + d:
//     h = |(p_a + d v_a) - (p_o + d v_o)|, so H has u on p_a and d u on v_a (and -u, -d u on the
//     other end when it is the same user's). The other end's uncertainty, when it belongs to
//     another user (a reference) or to the room, and the process noise over d, go into the
//     noise: R = sigma^2 + u^T P_o u + q |d|^3 / 3 (per end moving).
//  2. gated on its prior NIS, and for ms-comocap ranked by H P H^T / R per user (paper 3.3);
//  3. summed into the user's information: Lambda += H^T H / R, g += H^T y / R (O(1) per range);
//  4. each touched user is updated once: with P- = L L^T,
//        P+ = L (I + L^T Lambda L)^-1 L^T = W W^T,  W = L Lm^-T,  Lm Lm^T = I + L^T Lambda L,
//        x+ = x- + P+ g,
//     which is the batch EKF update (all ranges at the prediction) in square-root form: P+ is
//     a product W W^T, symmetric and positive semi-definite by construction, and no matrix is
//     inverted. Users are independent here, so step 4 may run on worker threads with the same
//     result.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "core/limits.hpp"
#include "filter/range_model.hpp"
#include "filter/decoupled_filter.hpp"
#include "filter/initialisation.hpp"
#include "filter/motion_model.hpp"
#include "filter/observability.hpp"
#include "filter/worker_pool.hpp"

namespace comocap::filter {

namespace {
constexpr unsigned char kUsed = 1, kGated = 2, kDeselected = 4, kDeferred = 8;

// A = L L^T in place (lower triangle); false when A is not positive definite.
bool cholesky_in_place(Eigen::Ref<Eigen::MatrixXd> a) {
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(a);
  return llt.info() == Eigen::Success;
}
}

size_t DecoupledFilter::reference_slots(const TrackerConfig& config, size_t users) {
  if (users <= 1) return 0;
  size_t refs = users - 1;
  if (MethodPolicy::of(config.method).selects && config.max_reference_users > 0) {
    refs = std::min<size_t>(refs, config.max_reference_users);
  }
  const size_t cap = config.reference_workspaces ? config.reference_workspaces : limits::kReferenceWorkspaces;
  return std::max<size_t>(1, std::min(refs, cap));
}

DecoupledFilter::DecoupledFilter(const FilterContext& c, size_t slots)
    : c_(c),
      config_(*c.config),
      policy_(*c.policy),
      s_(*c.state),
      body_(c.state->body),
      node_(c.state->node),
      user_first_(c.state->user_first),
      user_count_(c.state->user_count),
      x_(c.state->x),
      initialised_(c.state->initialised),
      ranges_(c.queue->ranges()),
      fixes_(c.queue->fixes()),
      monitor_(*c.monitor),
      diag_(*c.diag),
      init_(*c.init) {
  const size_t users = s_.users();
  blocks_.resize(users);
  int max_count = 0;
  for (size_t u = 0; u < users; ++u) {
    UserBlock& b = blocks_[u];
    b.offset = 6 * user_first_[u];
    b.size = 6 * user_count_[u];
    b.P = Eigen::MatrixXd::Zero(b.size, b.size);
    b.info = b.P;
    b.g = b.tmp = Eigen::VectorXd::Zero(b.size);
    b.coords.reserve(static_cast<size_t>(b.size));
    max_count = std::max(max_count, user_count_[u]);
  }
  // Workspaces per thread taking part, for the largest user as target and as reference.
  const Eigen::Index S = 6 * max_count, E = 3 * max_count;
  workspaces_.resize(std::max<uint32_t>(config_.threads, 1));
  for (Workspace& ws : workspaces_) {
    ws.slots.resize(slots);
    for (ReferenceSlot& slot : ws.slots) {
      slot.cross_buf = Eigen::VectorXd::Zero(S * E);
      slot.ee_buf = Eigen::VectorXd::Zero(E * E);
      slot.ge_buf = Eigen::VectorXd::Zero(E);
    }
    ws.bound.reserve(slots);
    ws.batch.reserve(slots);
    ws.L = ws.M = ws.W = Eigen::VectorXd::Zero(S * S);
    ws.info_pp = Eigen::VectorXd::Zero((S / 2) * (S / 2));
    ws.Le = ws.Me = ws.Xe = Eigen::VectorXd::Zero(E * E);
    ws.G = Eigen::VectorXd::Zero(S * E);
    ws.tmp = Eigen::VectorXd::Zero(E);
    ws.coords.reserve(static_cast<size_t>(E));
  }
  done_.assign(config_.max_pending, 0);
  sides_.resize(2 * static_cast<size_t>(config_.max_pending));
  side_done_.assign(2 * static_cast<size_t>(config_.max_pending), 0);
  side_start_.assign(users + 1, 0u);
  side_fill_.assign(users, 0u);
  if (policy_.selects) candidates_.resize(2 * static_cast<size_t>(config_.max_pending));
  refs_.reset(users, config_.max_reference_users, policy_.selects);
  if (config_.threads > 1) pool_ = std::make_unique<WorkerPool>(config_.threads - 1);
}

DecoupledFilter::~DecoupledFilter() = default;

void DecoupledFilter::start_body(int body, double p_sigma, double v_sigma) {
  UserBlock& b = blocks_[static_cast<size_t>(body_[static_cast<size_t>(body)].user)];
  const Eigen::Index l = 6 * body - b.offset;
  b.P.middleRows(l, 6).setZero();
  b.P.middleCols(l, 6).setZero();
  b.P.block<3, 3>(l, l).diagonal().setConstant(p_sigma * p_sigma);
  b.P.block<3, 3>(l + 3, l + 3).diagonal().setConstant(v_sigma * v_sigma);
}

void DecoupledFilter::predict(double dt) {
  for (size_t u = 0; u < blocks_.size(); ++u) {
    UserBlock& b = blocks_[u];
    predict_in_place(x_.segment(b.offset, b.size), b.P, dt, config_.process_noise_q,
                     initialised_.data() + user_first_[u]);
  }
}

Eigen::Index DecoupledFilter::local_offset(int body) const {
  return 6 * (body - user_first_[static_cast<size_t>(body_[static_cast<size_t>(body)].user)]);
}

Mat3 DecoupledFilter::position_covariance(int body) const {
  const UserBlock& b = blocks_[static_cast<size_t>(body_[static_cast<size_t>(body)].user)];
  const Eigen::Index l = local_offset(body);
  return b.P.block<3, 3>(l, l);
}

Mat3 DecoupledFilter::position_cross_covariance(int a, int b) const {
  const int ua = body_[static_cast<size_t>(a)].user, ub = body_[static_cast<size_t>(b)].user;
  if (ua != ub) return Mat3::Zero();  // users' filters are independent in this structure
  return blocks_[static_cast<size_t>(ua)].P.block<3, 3>(local_offset(a), local_offset(b));
}

Eigen::Matrix<double, 6, 6> DecoupledFilter::state_cross_covariance(int a, int b) const {
  const int ua = body_[static_cast<size_t>(a)].user, ub = body_[static_cast<size_t>(b)].user;
  if (ua != ub) return Eigen::Matrix<double, 6, 6>::Zero();
  return blocks_[static_cast<size_t>(ua)].P.block<6, 6>(local_offset(a), local_offset(b));
}

Eigen::MatrixXd DecoupledFilter::covariance() const {
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(x_.size(), x_.size());
  for (const UserBlock& b : blocks_) P.block(b.offset, b.offset, b.size, b.size) = b.P;
  return P;
}

bool DecoupledFilter::linearise_side(const QueuedRange& q, int side, double t_step,
                             Eigen::Matrix<double, 12, 1>* h, int* body_self, int* body_same,
                             double* innovation, double* variance, double* prior_variance) const {
  const int self_node = side == 0 ? q.a : q.b, other_node = side == 0 ? q.b : q.a;
  const FilterState::Node& ns = node_[static_cast<size_t>(self_node)];
  const FilterState::Node& no = node_[static_cast<size_t>(other_node)];
  *body_self = ns.body;
  *body_same = -1;
  if (ns.body < 0) return false;
  const double d = q.m.time - t_step;
  const double q_drift = config_.process_noise_q * std::abs(d * d * d) / 3.0;
  const Eigen::Index os = 6 * ns.body;
  const Vec3 ps = x_.segment<3>(os) + d * x_.segment<3>(os + 3);
  Vec3 po;
  double extra = 0.0;
  const int user = body_[static_cast<size_t>(ns.body)].user;
  if (no.body < 0) {
    po = no.env_position;
    extra = no.env_variance;
  } else {
    const Eigen::Index oo = 6 * no.body;
    po = x_.segment<3>(oo) + d * x_.segment<3>(oo + 3);
    extra = q_drift;
    if (body_[static_cast<size_t>(no.body)].user == user) *body_same = no.body;
  }
  const RangePrediction pr = predict_range(ps, po);
  if (!pr.valid) return false;
  h->setZero();
  h->segment<3>(0) = pr.unit;
  h->segment<3>(3) = d * pr.unit;
  const UserBlock& b = blocks_[static_cast<size_t>(user)];
  const Eigen::Index la = os - b.offset;
  double hph = h->head<6>().dot(b.P.block<6, 6>(la, la) * h->head<6>());
  if (*body_same >= 0) {
    h->segment<3>(6) = -pr.unit;
    h->segment<3>(9) = -d * pr.unit;
    const Eigen::Index lb = 6 * no.body - b.offset;
    hph += h->tail<6>().dot(b.P.block<6, 6>(lb, lb) * h->tail<6>()) +
           2.0 * h->head<6>().dot(b.P.block<6, 6>(la, lb) * h->tail<6>());
  } else if (no.body >= 0) {
    // A reference user's transceiver: its position uncertainty adds to the predicted variance
    // (the update itself treats that error as a consider state, see accumulate_side).
    hph += pr.unit.dot(position_covariance(no.body) * pr.unit);
  }
  *innovation = q.m.range - pr.range;
  *variance = q.m.sigma * q.m.sigma + extra + q_drift;
  *prior_variance = hph;
  return true;
}

void DecoupledFilter::accumulate_side(const QueuedRange& q, int side, double t_step, Workspace& ws) {
  Eigen::Matrix<double, 12, 1> h;
  int self = -1, same = -1;
  double y = 0.0, r = 0.0, hph = 0.0;
  unsigned char& flag = side_done_[2 * static_cast<size_t>(&q - ranges_.data()) + static_cast<size_t>(side)];
  if (!linearise_side(q, side, t_step, &h, &self, &same, &y, &r, &hph)) {
    flag |= kGated;
    return;
  }
  const int user = body_[static_cast<size_t>(self)].user;
  const double nis = y * y / (hph + r);
  const bool gated = config_.gate_chi2 > 0.0 && nis > config_.gate_chi2;
  monitor_.add_innovation(q.m.time, user, nis, gated);
  init_.count_gate(self, gated);  // self belongs to user, whose worker alone runs this
  if (gated) {
    flag |= kGated;
    return;
  }
  flag |= kUsed;
  UserBlock& b = blocks_[static_cast<size_t>(user)];
  b.nis_sum += nis;
  b.touched = true;
  if (q.m.time != t_step) b.velocity_info = true;
  const Eigen::Index la = 6 * self - b.offset;
  const FilterState::Node& far_end = node_[static_cast<size_t>(side == 0 ? q.b : q.a)];
  const bool inter = far_end.body >= 0 && same < 0;
  // An inter-user range updates both users' filters, which then share its noise without knowing
  // it (their later cross-correlation is not kept). Each side takes half of its information, so
  // the pair counts it once (kDecoupledInterShare; docs/filter.md says what that approximates).
  const double w = inter ? kDecoupledInterShare / r : 1.0 / r;
  b.info.block<6, 6>(la, la).noalias() += (w * h.head<6>()) * h.head<6>().transpose();
  b.g.segment<6>(la) += (w * y) * h.head<6>();
  const FilterState::Node& other = node_[static_cast<size_t>(side == 0 ? q.b : q.a)];
  if (other.body >= 0 && same < 0) {
    // Inter-user: the reference's position error e_b enters as -u^T e_b; keep its terms to
    // marginalise over the reference user's whole position covariance at the end of the step.
    // With no free slot the terms are gathered again later (marginalise_references).
    const int ref_user = body_[static_cast<size_t>(other.body)].user;
    if (ReferenceSlot* slot = reference_slot(ws, ref_user, b.size)) {
      add_reference_terms(*slot, la, 3 * (other.body - user_first_[static_cast<size_t>(ref_user)]), h, w, y);
    }
  }
  if (same >= 0) {
    const Eigen::Index lb = 6 * same - b.offset;
    b.info.block<6, 6>(lb, lb).noalias() += (w * h.tail<6>()) * h.tail<6>().transpose();
    b.info.block<6, 6>(la, lb).noalias() += (w * h.head<6>()) * h.tail<6>().transpose();
    b.info.block<6, 6>(lb, la).noalias() += (w * h.tail<6>()) * h.head<6>().transpose();
    b.g.segment<6>(lb) += (w * y) * h.tail<6>();
  }
  const FilterState::Node& no = node_[static_cast<size_t>(side == 0 ? q.b : q.a)];
  if (no.body < 0) {
    monitor_.add_anchor_range(q.m.time, self, x_.segment<3>(6 * self), h.head<3>(), r);
  } else if (same < 0) {
    monitor_.add_link(q.m.time, user, body_[static_cast<size_t>(no.body)].user);
  }
}

void DecoupledFilter::accumulate_fix(const QueuedFix& q) {
  const int body = q.body;
  if (!initialised_[static_cast<size_t>(body)]) return;
  const int user = body_[static_cast<size_t>(body)].user;
  UserBlock& b = blocks_[static_cast<size_t>(user)];
  const Eigen::Index l = 6 * body - b.offset;
  const double d = q.f.time - step_time_;
  Eigen::Matrix<double, 3, 6> H;
  H << Mat3::Identity(), d * Mat3::Identity();
  const Eigen::Matrix<double, 6, 1> xs = x_.segment<6>(6 * body);
  const Vec3 y = q.f.position - H * xs;
  const Mat3 R = q.f.covariance + Mat3::Identity() * (config_.process_noise_q * std::abs(d * d * d) / 3.0);
  const Mat3 S = H * b.P.block<6, 6>(l, l) * H.transpose() + R;
  Eigen::LLT<Mat3> sllt(S), rllt(R);
  if (sllt.info() != Eigen::Success || rllt.info() != Eigen::Success) {
    ++diag_.gated;
    return;
  }
  const double nis3 = y.dot(sllt.solve(y));
  if (c_.gate_chi2_3 > 0.0 && nis3 > c_.gate_chi2_3) {
    ++diag_.gated;
    ++diag_.total_gated;
    monitor_.add_innovation(q.f.time, user, nis3 / 3.0, true);
    return;
  }
  const Mat3 Rinv = rllt.solve(Mat3::Identity());  // the fix's information matrix
  b.info.block<6, 6>(l, l).noalias() += H.transpose() * Rinv * H;
  b.g.segment<6>(l).noalias() += H.transpose() * (Rinv * y);
  b.touched = true;
  if (d != 0.0) b.velocity_info = true;
  ++diag_.used;
  ++diag_.total_used;
  diag_.nis_sum += nis3 / 3.0;
  monitor_.add_innovation(q.f.time, user, nis3 / 3.0, false);
  monitor_.add_fix(q.f.time, body, x_.segment<3>(6 * body), Rinv);
}

DecoupledFilter::ReferenceSlot* DecoupledFilter::reference_slot(Workspace& ws, int ref_user, Eigen::Index rows) {
  if (!ws.batch.empty()) {
    // A batch past the slots: slot i holds batch[i]; other references wait for their batch.
    const auto it = std::lower_bound(ws.batch.begin(), ws.batch.end(), ref_user);
    if (it == ws.batch.end() || *it != ref_user) return nullptr;
    return &ws.slots[static_cast<size_t>(it - ws.batch.begin())];
  }
  for (int i : ws.bound) {
    if (ws.slots[static_cast<size_t>(i)].user == ref_user) return &ws.slots[static_cast<size_t>(i)];
  }
  if (ws.bound.size() == ws.slots.size()) {
    ws.overflow = true;
    return nullptr;
  }
  const int i = static_cast<int>(ws.bound.size());
  ReferenceSlot& slot = ws.slots[static_cast<size_t>(i)];
  slot.user = ref_user;
  slot.rows = rows;
  slot.m = 3 * user_count_[static_cast<size_t>(ref_user)];
  ws.bound.push_back(i);  // capacity reserved at creation
  return &slot;
}

void DecoupledFilter::add_reference_terms(ReferenceSlot& slot, Eigen::Index la, Eigen::Index le,
                                  const Eigen::Matrix<double, 12, 1>& h, double w, double y) {
  const Vec3 u = h.head<3>();
  slot.cross().block<6, 3>(la, le).noalias() -= (w * h.head<6>()) * u.transpose();
  slot.ee().block<3, 3>(le, le).noalias() += (w * u) * u.transpose();
  slot.ge().segment<3>(le) -= (w * y) * u;
}

void DecoupledFilter::release_slot(ReferenceSlot& slot) {
  slot.cross().setZero();
  slot.ee().setZero();
  slot.ge().setZero();
  slot.user = -1;
}

void DecoupledFilter::marginalise_references(size_t user, double t, Workspace& ws, const RangeSide* inter_sides,
                                     const Candidate* inter_candidates, size_t inter_count) {
  UserBlock& b = blocks_[user];
  auto by_user = [&ws](int l, int r) { return ws.slots[static_cast<size_t>(l)].user < ws.slots[static_cast<size_t>(r)].user; };
  if (!ws.overflow) {
    // Every reference found a slot: marginalise them in ascending user order.
    std::sort(ws.bound.begin(), ws.bound.end(), by_user);
    for (int i : ws.bound) marginalise_reference(b, ws, ws.slots[static_cast<size_t>(i)]);
    ws.bound.clear();
    return;
  }
  // More references than slots: the terms gathered are dropped, and the references are taken in
  // batches of the lowest user indices not yet done, each batch gathering its terms from the
  // user's used inter-user sides again, in the same order, so that every sum is the same.
  ws.overflow = false;
  for (int i : ws.bound) release_slot(ws.slots[static_cast<size_t>(i)]);
  ws.bound.clear();
  auto side_at = [&](size_t k, uint32_t* index, int* side) {
    if (inter_sides) {
      *index = inter_sides[k].index;
      *side = inter_sides[k].side;
      return inter_sides[k].kind == 2;
    }
    *index = inter_candidates[k].index;
    *side = inter_candidates[k].side;
    return true;
  };
  // The k-th kept inter-user side, when it was used: the body at its far end and that body's user.
  auto used_reference = [&](size_t k, uint32_t* index, int* side, int* far, int* ref) {
    if (!side_at(k, index, side) || !(side_done_[2 * *index + static_cast<size_t>(*side)] & kUsed)) return false;
    const QueuedRange& q = ranges_[*index];
    *far = node_[static_cast<size_t>(*side == 0 ? q.b : q.a)].body;
    *ref = body_[static_cast<size_t>(*far)].user;
    return true;
  };
  int done_up_to = -1;
  while (true) {
    // The batch: the lowest reference users above done_up_to.
    ws.batch.clear();
    for (size_t k = 0; k < inter_count; ++k) {
      uint32_t index = 0;
      int side = 0, far = -1, ref = 0;
      if (!used_reference(k, &index, &side, &far, &ref)) continue;
      if (ref <= done_up_to) continue;
      const size_t at = static_cast<size_t>(std::lower_bound(ws.batch.begin(), ws.batch.end(), ref) - ws.batch.begin());
      if (at < ws.batch.size() && ws.batch[at] == ref) continue;
      if (ws.batch.size() == ws.slots.size()) {
        if (at == ws.batch.size()) continue;
        ws.batch.pop_back();
      }
      ws.batch.insert(ws.batch.begin() + static_cast<std::ptrdiff_t>(at), ref);  // capacity reserved at creation
    }
    if (ws.batch.empty()) break;
    for (size_t i = 0; i < ws.batch.size(); ++i) {
      ReferenceSlot& slot = ws.slots[i];
      slot.user = ws.batch[i];
      slot.rows = b.size;
      slot.m = 3 * user_count_[static_cast<size_t>(ws.batch[i])];
    }
    for (size_t k = 0; k < inter_count; ++k) {
      uint32_t index = 0;
      int side = 0, far = -1, ref = 0;
      if (!used_reference(k, &index, &side, &far, &ref)) continue;
      const QueuedRange& q = ranges_[index];
      ReferenceSlot* slot = reference_slot(ws, ref, b.size);
      if (!slot) continue;
      Eigen::Matrix<double, 12, 1> h;
      int self = -1, same = -1;
      double y = 0.0, r = 0.0, hph = 0.0;
      linearise_side(q, side, t, &h, &self, &same, &y, &r, &hph);  // as when it was accumulated
      add_reference_terms(*slot, 6 * self - b.offset, 3 * (far - user_first_[static_cast<size_t>(ref)]), h,
                          kDecoupledInterShare / r, y);
    }
    for (size_t i = 0; i < ws.batch.size(); ++i) marginalise_reference(b, ws, ws.slots[i]);
    done_up_to = ws.batch.back();
  }
  ws.batch.clear();
}

void DecoupledFilter::marginalise_reference(UserBlock& b, Workspace& ws, ReferenceSlot& slot) {
  // For the reference user R: Lambda_T -= G G^T, g_T -= G Lm^-1 Le^T g_e, with
  // Le Le^T = P_R (positions), Lm Lm^T = I + Le^T Lambda_ee Le, G = Lambda_Te Le Lm^-T. This is
  // the Schur complement of the consider states e_R with their prior P_R: the information the
  // ranges give about this user once the reference's uncertainty (and its correlation across
  // every range to that user) is accounted for.
  {
    const size_t v = static_cast<size_t>(slot.user);
    const UserBlock& ref = blocks_[v];
    ws.coords.clear();
    for (int i = 0; i < user_count_[v]; ++i) {
      if (!initialised_[static_cast<size_t>(user_first_[v] + i)]) continue;
      for (int k = 0; k < 3; ++k) ws.coords.push_back(3 * i + k);
    }
    const Eigen::Index m = static_cast<Eigen::Index>(ws.coords.size());
    const Eigen::Index mv = slot.m;  // the workspaces are viewed as the reference's m x m
    bool ok = m > 0;
    if (ok) {
      Eigen::Map<Eigen::MatrixXd> Le_all(ws.Le.data(), mv, mv), Me_all(ws.Me.data(), mv, mv),
          Xe_all(ws.Xe.data(), mv, mv), G_all(ws.G.data(), b.size, mv);
      auto Le = Le_all.topLeftCorner(m, m);
      auto Me = Me_all.topLeftCorner(m, m);
      auto Xe = Xe_all.topLeftCorner(m, m);
      auto G = G_all.leftCols(m);
      auto ge = ws.tmp.head(m);
      const auto cross = slot.cross();
      const auto ee = slot.ee();
      const auto ge_all = slot.ge();
      for (Eigen::Index j = 0; j < m; ++j) {
        const Eigen::Index cj = ws.coords[static_cast<size_t>(j)];
        const Eigen::Index pj = 6 * (cj / 3) + cj % 3;  // position coordinate in R's block
        ge(j) = ge_all(cj);
        G.col(j) = cross.col(cj);
        for (Eigen::Index i = 0; i < m; ++i) {
          const Eigen::Index ci = ws.coords[static_cast<size_t>(i)];
          Le(i, j) = ref.P(6 * (ci / 3) + ci % 3, pj);
          Me(i, j) = ee(ci, cj);
        }
      }
      ok = cholesky_in_place(Le);
      if (ok) {
        Xe.noalias() = Me * Le.triangularView<Eigen::Lower>();
        Me.noalias() = Le.triangularView<Eigen::Lower>().transpose() * Xe;
        Me.diagonal().array() += 1.0;
        ok = cholesky_in_place(Me);
      }
      if (ok) {
        // G <- Lambda_Te Le Lm^-T; ge <- Lm^-1 Le^T g_e.
        G = G * Le.triangularView<Eigen::Lower>();
        Me.triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(G);
        ge = Le.triangularView<Eigen::Lower>().transpose() * ge;
        Me.triangularView<Eigen::Lower>().solveInPlace(ge);
        b.g.noalias() -= G * ge;
        if (b.velocity_info) {
          b.info.selfadjointView<Eigen::Lower>().rankUpdate(G, -1.0);  // lower triangle only
        } else {
          // Only the position rows of G are non-zero: update that part of Lambda alone.
          // Compact those rows to the top in place (row r takes row 6 (r / 3) + r % 3 >= r).
          const Eigen::Index kp = b.size / 2;
          for (Eigen::Index r = 0; r < kp; ++r) G.row(r) = G.row(6 * (r / 3) + r % 3);
          auto Gp = G.topRows(kp);
          Eigen::Map<Eigen::MatrixXd> GGt(ws.info_pp.data(), kp, kp);
          GGt.setZero();
          GGt.selfadjointView<Eigen::Lower>().rankUpdate(Gp);
          for (Eigen::Index j = 0; j < kp; ++j) {
            for (Eigen::Index i = j; i < kp; ++i) b.info(6 * (i / 3) + i % 3, 6 * (j / 3) + j % 3) -= GGt(i, j);
          }
        }
      }
    }
    if (!ok) b.update_failed = true;
    release_slot(slot);
  }
}

void DecoupledFilter::batch_update(UserBlock& b, Workspace& ws) {
  if (!b.touched) return;
  b.touched = false;
  if (!b.velocity_info) {
    batch_update_positions(b, ws);
    return;
  }
  b.velocity_info = false;
  b.coords.clear();
  const int first = static_cast<int>(b.offset / 6);
  for (Eigen::Index i = 0; i < b.size / 6; ++i) {
    if (!initialised_[static_cast<size_t>(first + i)]) continue;
    for (Eigen::Index k = 0; k < 6; ++k) b.coords.push_back(6 * i + k);
  }
  const Eigen::Index k = static_cast<Eigen::Index>(b.coords.size());
  if (k == 0) return;
  // The workspaces viewed as this user's size x size matrices.
  Eigen::Map<Eigen::MatrixXd> L_all(ws.L.data(), b.size, b.size), M_all(ws.M.data(), b.size, b.size),
      W_all(ws.W.data(), b.size, b.size);
  auto L = L_all.topLeftCorner(k, k);
  auto M = M_all.topLeftCorner(k, k);
  auto W = W_all.topLeftCorner(k, k);
  auto g = b.tmp.head(k);
  // Lambda is kept in its lower triangle (coords ascend, so ci >= cj for i >= j).
  for (Eigen::Index j = 0; j < k; ++j) {
    const Eigen::Index cj = b.coords[static_cast<size_t>(j)];
    g(j) = b.g(cj);
    for (Eigen::Index i = j; i < k; ++i) {
      const Eigen::Index ci = b.coords[static_cast<size_t>(i)];
      L(i, j) = L(j, i) = b.P(ci, cj);
      M(i, j) = M(j, i) = b.info(ci, cj);
    }
  }
  // L L^T = P- (in place, lower triangle).
  if (!cholesky_in_place(L)) {
    abandon_step(b);
    return;
  }
  // M <- I + L^T Lambda L, factorised in place as Lm Lm^T.
  W.noalias() = M * L.triangularView<Eigen::Lower>();
  M.noalias() = L.triangularView<Eigen::Lower>().transpose() * W;
  M.diagonal().array() += 1.0;
  if (!cholesky_in_place(M)) {
    abandon_step(b);
    return;
  }
  // W <- L Lm^-T, then P+ = W W^T (lower triangle).
  W = L.triangularView<Eigen::Lower>();
  M.triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(W);
  M.triangularView<Eigen::Lower>().setZero();
  M.selfadjointView<Eigen::Lower>().rankUpdate(W);
  for (Eigen::Index j = 0; j < k; ++j) {
    const Eigen::Index cj = b.coords[static_cast<size_t>(j)];
    for (Eigen::Index i = j; i < k; ++i) {
      const Eigen::Index ci = b.coords[static_cast<size_t>(i)];
      b.P(ci, cj) = b.P(cj, ci) = M(i, j);
    }
  }
  // x+ = x- + P+ g (P+ read from its lower triangle so that the product is symmetric-exact).
  auto dx = W.col(0);  // W is free now; reuse its first column as the increment
  dx.noalias() = M.selfadjointView<Eigen::Lower>() * g;
  for (Eigen::Index i = 0; i < k; ++i) x_(b.offset + b.coords[static_cast<size_t>(i)]) += dx(i);
  clear_information(b);
}

void DecoupledFilter::abandon_step(UserBlock& b) {
  b.update_failed = true;
  clear_information(b);
}

void DecoupledFilter::clear_information(UserBlock& b) {
  b.velocity_info = false;
  b.info.setZero();
  b.g.setZero();
}

void DecoupledFilter::batch_update_positions(UserBlock& b, Workspace& ws) {
  // Every range and fix of the step was at the step time: H, and so Lambda and g, touch the
  // positions only. Order the states [p; v]; with P- = [Ppp Ppv; Pvp Pvv], Lp Lp^T = Ppp,
  // C = Pvp Lp^-T, Lm Lm^T = I + Lp^T Lambda_pp Lp, Wp = Lp Lm^-T and Wv = C Lm^-T, the update
  // of the full square-root form (its Cholesky factor is [Lp 0; C Ls]) is
  //   P+pp = Wp Wp^T,  P+vp = Wv Wp^T,  P+vv = (Pvv - C C^T) + Wv Wv^T,  x+ = x- + P+[:, p] g_p:
  // the same posterior from factorisations of half the size (about a quarter of the work).
  b.coords.clear();
  const int first = static_cast<int>(b.offset / 6);
  for (Eigen::Index i = 0; i < b.size / 6; ++i) {
    if (!initialised_[static_cast<size_t>(first + i)]) continue;
    for (Eigen::Index k = 0; k < 3; ++k) b.coords.push_back(6 * i + k);  // position coordinates
  }
  const Eigen::Index kp = static_cast<Eigen::Index>(b.coords.size());
  if (kp == 0) {
    clear_information(b);
    return;
  }
  Eigen::Map<Eigen::MatrixXd> L_all(ws.L.data(), b.size, b.size), M_all(ws.M.data(), b.size, b.size),
      W_all(ws.W.data(), b.size, b.size);
  auto Lp = L_all.block(0, 0, kp, kp);
  auto C = L_all.block(kp, 0, kp, kp);
  auto S = L_all.block(kp, kp, kp, kp);
  auto Mp = M_all.block(0, 0, kp, kp);
  auto Wp = W_all.block(0, 0, kp, kp);
  auto Pvp = W_all.block(kp, 0, kp, kp);
  auto gp = b.tmp.head(kp);
  for (Eigen::Index j = 0; j < kp; ++j) {
    const Eigen::Index cj = b.coords[static_cast<size_t>(j)];
    gp(j) = b.g(cj);
    for (Eigen::Index i = 0; i < kp; ++i) {
      const Eigen::Index ci = b.coords[static_cast<size_t>(i)];
      Lp(i, j) = b.P(ci, cj);
      C(i, j) = b.P(ci + 3, cj);
      S(i, j) = b.P(ci + 3, cj + 3);
      Mp(i, j) = i >= j ? b.info(ci, cj) : b.info(cj, ci);
    }
  }
  if (!cholesky_in_place(Lp)) {
    abandon_step(b);
    return;
  }
  const auto lp = Lp.triangularView<Eigen::Lower>();
  lp.transpose().solveInPlace<Eigen::OnTheRight>(C);         // C = Pvp Lp^-T
  S.selfadjointView<Eigen::Lower>().rankUpdate(C, -1.0);      // Pvv - C C^T, lower
  Wp.noalias() = Mp * lp;
  Mp.noalias() = lp.transpose() * Wp;
  Mp.diagonal().array() += 1.0;
  if (!cholesky_in_place(Mp)) {
    abandon_step(b);
    return;
  }
  Wp = lp;
  Mp.triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(Wp);
  Mp.triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(C);  // Wv
  Pvp.noalias() = C * Wp.transpose();
  S.selfadjointView<Eigen::Lower>().rankUpdate(C);            // P+vv, lower
  Mp.triangularView<Eigen::Lower>().setZero();
  Mp.selfadjointView<Eigen::Lower>().rankUpdate(Wp);          // P+pp, lower
  for (Eigen::Index j = 0; j < kp; ++j) {
    const Eigen::Index cj = b.coords[static_cast<size_t>(j)];
    for (Eigen::Index i = 0; i < kp; ++i) {
      const Eigen::Index ci = b.coords[static_cast<size_t>(i)];
      b.P(ci + 3, cj) = b.P(cj, ci + 3) = Pvp(i, j);
      if (i < j) continue;
      b.P(ci, cj) = b.P(cj, ci) = Mp(i, j);
      b.P(ci + 3, cj + 3) = b.P(cj + 3, ci + 3) = S(i, j);
    }
  }
  auto dxp = W_all.col(kp).head(kp), dxv = W_all.col(kp + 1).head(kp);  // free columns of W
  dxp.noalias() = Mp.selfadjointView<Eigen::Lower>() * gp;
  dxv.noalias() = Pvp * gp;
  for (Eigen::Index i = 0; i < kp; ++i) {
    const Eigen::Index ci = b.offset + b.coords[static_cast<size_t>(i)];
    x_(ci) += dxp(i);
    x_(ci + 3) += dxv(i);
  }
  clear_information(b);
}

void DecoupledFilter::step(const StepSpan& span, double t, uint64_t) {
  const size_t r_begin = span.r_begin, r_end = span.r_end, f_begin = span.f_begin, f_end = span.f_end;
  std::fill(done_.begin() + static_cast<std::ptrdiff_t>(r_begin),
            done_.begin() + static_cast<std::ptrdiff_t>(r_end), 0);
  std::fill(side_done_.begin() + 2 * static_cast<std::ptrdiff_t>(r_begin),
            side_done_.begin() + 2 * static_cast<std::ptrdiff_t>(r_end), 0);
  step_time_ = t;
  for (UserBlock& b : blocks_) {
    b.update_failed = false;
    b.nis_sum = 0.0;
  }
  for (size_t i = f_begin; i < f_end; ++i) accumulate_fix(fixes_[i]);

  const bool select = policy_.selects;
  if (select) refs_.choose(s_);
  const size_t users = blocks_.size();
  // Each range side goes to its user's list (in queue order): the body end of an environment
  // range; one side of an intra-user range (it updates both its ends); both sides of an
  // inter-user range (each user's filter uses it), unless ms-comocap does not take that user as
  // a reference. Counted first, then placed, so the lists need no allocation.
  std::fill(side_start_.begin(), side_start_.end(), 0u);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      for (size_t u = 1; u <= users; ++u) side_start_[u] += side_start_[u - 1];
      std::copy(side_start_.begin(), side_start_.end() - 1, side_fill_.begin());
    }
    for (size_t i = r_begin; i < r_end; ++i) {
      const QueuedRange& q = ranges_[i];
      const FilterState::Node& na = node_[static_cast<size_t>(q.a)];
      const FilterState::Node& nb = node_[static_cast<size_t>(q.b)];
      unsigned char& flag = done_[i];
      if (!s_.node_known(q.a) || !s_.node_known(q.b)) {
        flag = kDeferred;
        continue;
      }
      const bool env_link = na.body < 0 || nb.body < 0;
      if (!policy_.uses_range(env_link)) {
        flag = kDeselected;
        continue;
      }
      const bool same_user = !env_link && body_[static_cast<size_t>(na.body)].user == body_[static_cast<size_t>(nb.body)].user;
      const unsigned char kind = env_link ? 0 : (same_user ? 1 : 2);
      for (int side = 0; side < 2; ++side) {
        const FilterState::Node& self = side == 0 ? na : nb;
        if (self.body < 0 || (same_user && side == 1)) continue;
        const size_t user = static_cast<size_t>(body_[static_cast<size_t>(self.body)].user);
        if (select && kind == 2) {
          const FilterState::Node& far = side == 0 ? nb : na;
          if (!refs_.allowed(user, static_cast<size_t>(body_[static_cast<size_t>(far.body)].user))) {
            flag |= kDeselected;
            continue;
          }
        }
        if (pass == 0) {
          ++side_start_[user + 1];
        } else {
          sides_[side_fill_[user]++] = {static_cast<uint32_t>(i), static_cast<unsigned char>(side), kind};
        }
      }
    }
  }

  // Per user: accumulate its sides and marginalise its references (reads the other users'
  // priors, writes only its own block); then, once every user has done so, the updates. Users
  // touch disjoint state in each phase, so worker threads give the same result as one.
  if (pool_) {
    pool_->run(users,
               [](void* self, size_t u, size_t worker) {
                 auto* tracker = static_cast<DecoupledFilter*>(self);
                 tracker->accumulate_user(u, tracker->step_time_, tracker->workspaces_[worker]);
               },
               this);
    pool_->run(users,
               [](void* self, size_t u, size_t worker) {
                 auto* tracker = static_cast<DecoupledFilter*>(self);
                 tracker->batch_update(tracker->blocks_[u], tracker->workspaces_[worker]);
               },
               this);
  } else {
    for (size_t u = 0; u < users; ++u) accumulate_user(u, t, workspaces_[0]);
    for (UserBlock& b : blocks_) batch_update(b, workspaces_[0]);
  }

  for (UserBlock& b : blocks_) diag_.nis_sum += b.nis_sum;
  for (size_t i = r_begin; i < r_end; ++i) {
    const unsigned char f = done_[i] | side_done_[2 * i] | side_done_[2 * i + 1];
    if (f & kUsed) {
      ++diag_.used;
      ++diag_.total_used;
    } else if (f & kGated) {
      ++diag_.gated;
      ++diag_.total_gated;
    } else if (f & kDeselected) {
      ++diag_.deselected;
    } else if (f & kDeferred) {
      ++diag_.deferred;
    }
  }
}

void DecoupledFilter::accumulate_user(size_t u, double t, Workspace& ws) {
  const size_t first = side_start_[u], last = side_start_[u + 1];
  if (!policy_.selects) {
    for (size_t k = first; k < last; ++k) accumulate_side(ranges_[sides_[k].index], sides_[k].side, t, ws);
    marginalise_references(u, t, ws, sides_.data() + first, nullptr, last - first);
    return;
  }
  // ms-comocap: per kind of range (environment, intra-user, inter-user), the top fraction by
  // H P H^T / R (paper 3.3, the diagonal of S ./ R), chosen by the method's policy
  // (MethodPolicy::select_by_kind). The candidates of user u live in candidates_[first, last).
  for (size_t k = first; k < last; ++k) {
    const RangeSide& rs = sides_[k];
    Eigen::Matrix<double, 12, 1> h;
    int bs = -1, bo = -1;
    double y = 0.0, r = 0.0, hph = 0.0;
    const double score =
        linearise_side(ranges_[rs.index], rs.side, t, &h, &bs, &bo, &y, &r, &hph) ? selection_key(hph / r) : -1.0;
    candidates_[k] = {rs.kind, score, rs.index, rs.side};
  }
  size_t start[3], size[3], keep[3];
  MethodPolicy::select_by_kind(candidates_.data() + first, candidates_.data() + last, config_.selection_fraction,
                               start, size, keep);
  size_t inter_first = 0, inter_count = 0;  // the kept inter-user candidates, in order
  for (int kind = 0; kind < 3; ++kind) {
    const Candidate* group = candidates_.data() + first + start[kind];
    if (kind == 2 && size[kind] > 0) {
      inter_first = first + start[kind];
      inter_count = keep[kind];
    }
    for (size_t j = 0; j < size[kind]; ++j) {
      const Candidate& c = group[j];
      if (j < keep[kind]) {
        accumulate_side(ranges_[c.index], c.side, t, ws);
      } else {
        side_done_[2 * c.index + static_cast<size_t>(c.side)] |= kDeselected;
      }
    }
  }
  marginalise_references(u, t, ws, nullptr, candidates_.data() + inter_first, inter_count);
}

}  // namespace comocap::filter
