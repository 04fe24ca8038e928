#include "filter/tracker.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/limits.hpp"
#include "filter/motion_model.hpp"
#include "filter/range_model.hpp"
#include "filter/worker_pool.hpp"

namespace comocap::filter {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMinSigma = 1e-6;  // 1 micrometre: anything smaller is not a physical range sigma
constexpr double kMaxSigma = 10.0;
constexpr double kInitWindow = 0.5;  // s: ranges used to multilaterate a transceiver
// Multilateration (a start, or a transceiver put back after a lost lock): anchors whose geometry
// matrix has its smallest eigenvalue under kCoplanarRatio x its largest count as coplanar (no
// fix), and a fit whose RMS range residual exceeds kMultilaterationMaxResidual is refused.
constexpr double kCoplanarRatio = 1e-3;
constexpr double kMultilaterationMaxResidual = 0.25;  // m
constexpr double kUnobservableSigma = 0.05;  // m: a weaker absolute mode is reported

// Upper chi-square quantile for 3 dof with the same tail probability as `g1` for 1 dof.
double chi2_3_matching(double g1) {
  const double tail = std::erfc(std::sqrt(g1 / 2.0));
  auto cdf3 = [](double x) {
    return std::erf(std::sqrt(x / 2.0)) - std::sqrt(2.0 * x / M_PI) * std::exp(-x / 2.0);
  };
  double lo = 0.0, hi = 1000.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (1.0 - cdf3(mid) > tail ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::string id_str(uint32_t id) { return std::to_string(id); }

}  // namespace

const char* method_name(Method m) {
  switch (m) {
    case Method::Comocap: return "comocap";
    case Method::MsComocap: return "ms-comocap";
    case Method::EnvOnly: return "env-only";
    case Method::Joint: return "joint";
  }
  return "unknown";
}

bool method_from_name(const std::string& name, Method* out) {
  for (Method m : {Method::Comocap, Method::MsComocap, Method::EnvOnly, Method::Joint}) {
    if (name == method_name(m)) {
      *out = m;
      return true;
    }
  }
  return false;
}

Status TrackerConfig::validate() const {
  auto bad = [](const std::string& what) { return Status(COMOCAP_ERROR_CONFIG_INVALID, what); };
  if (static_cast<int>(method) < 0 || static_cast<int>(method) > 3) return bad("unknown method");
  if (!(process_noise_q > 0.0) || !std::isfinite(process_noise_q)) return bad("process_noise_q must be > 0 and finite");
  if (!(default_range_sigma >= kMinSigma && default_range_sigma <= kMaxSigma)) return bad("default_range_sigma must lie in [1e-6, 10] m");
  if (!(gate_chi2 >= 0.0) || !std::isfinite(gate_chi2)) return bad("gate_chi2 must be >= 0 (0 disables the gate)");
  if (!(selection_fraction > 0.0 && selection_fraction <= 1.0)) return bad("selection_fraction must lie in (0, 1]");
  if (!(max_range > 0.0) || !std::isfinite(max_range)) return bad("max_range must be > 0 and finite");
  if (!(time_tolerance >= 0.0) || !std::isfinite(time_tolerance)) return bad("time_tolerance must be >= 0");
  if (!(group_window >= 0.0 && group_window < 1.0)) return bad("group_window must lie in [0, 1) s");
  if (max_pending < 1) return bad("max_pending must be >= 1");
  if (!(initial_position_sigma > 0.0 && initial_position_sigma < 100.0)) return bad("initial_position_sigma must lie in (0, 100) m");
  if (!(initial_velocity_sigma > 0.0 && initial_velocity_sigma < 100.0)) return bad("initial_velocity_sigma must lie in (0, 100) m/s");
  if (structure != Structure::Decoupled && structure != Structure::Aggregate) return bad("unknown structure");
  if (threads > 64) return bad("threads must be at most 64");
  if (!(reacquire_after >= 0.0) || !std::isfinite(reacquire_after)) return bad("reacquire_after must be >= 0 s and finite (0 = never)");
  if (reference_workspaces > limits::kMaxUsers) return bad("reference_workspaces must be at most " + std::to_string(limits::kMaxUsers));
  return Status::ok();
}

Tracker::Tracker(const Rig& rig, const TrackerConfig& config)
    : rig_(rig), config_(config), time_(kNaN) {}

Tracker::~Tracker() = default;

Status Tracker::create(const Rig& rig, const TrackerConfig& config, std::unique_ptr<Tracker>* out) {
  COMOCAP_RETURN_IF_ERROR(config.validate());
  COMOCAP_RETURN_IF_ERROR(rig.validate());
  std::unique_ptr<Tracker> t(new Tracker(rig, config));
  COMOCAP_RETURN_IF_ERROR(t->init_storage());
  *out = std::move(t);
  return Status::ok();
}

namespace {
std::string mib(double bytes) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.0f MiB", bytes / double(1 << 20));
  return buf;
}
}  // namespace

double Tracker::storage_estimate() const {
  // Mirrors init_storage (and the monitor's reset): what is sized by users, bodies, nodes and
  // max_pending. Small fixed parts are left out; the budget is far above them.
  const double users = static_cast<double>(user_first_.size());
  const double bodies = static_cast<double>(body_.size()), nodes = static_cast<double>(node_.size());
  const double pending = static_cast<double>(config_.max_pending);
  const double d = sizeof(double);
  double bytes = bodies * (6 * d + 1 + sizeof(Body)) + nodes * sizeof(Node);
  bytes += pending * (sizeof(QueuedRange) + sizeof(QueuedFix) + 1 + sizeof(std::pair<double, uint32_t>));
  bytes += bodies * (limits::kInitialisationRanges * sizeof(InitRange) + sizeof(uint16_t));
  // The monitor: per user, per body, and the [users x users] link times.
  bytes += users * (sizeof(Mat6d) + 4 * d) + bodies * (sizeof(Mat3) + d + sizeof(int)) + users * users * d;
  if (!decoupled()) {
    const double n = 6.0 * bodies;
    return bytes + n * n * d + n * d;
  }
  double max_count = 0.0;
  for (size_t u = 0; u < user_first_.size(); ++u) {
    const double n = 6.0 * user_count_[u];
    bytes += 2 * n * n * d + 3 * n * d + sizeof(UserBlock);
    max_count = std::max(max_count, static_cast<double>(user_count_[u]));
  }
  const double S = 6 * max_count, E = 3 * max_count;
  const double slots = static_cast<double>(reference_slots_);
  const double per_worker = slots * (S * E + E * E + E) * d + (3 * S * S + S * S / 4 + 3 * E * E + S * E + E) * d + E * d;
  bytes += static_cast<double>(std::max<uint32_t>(config_.threads, 1)) * per_worker;
  bytes += 2 * pending * (sizeof(RangeSide) + 1) + users * (2 * sizeof(uint32_t) + sizeof(std::pair<double, int>) + sizeof(Vec3));
  if (config_.method == Method::MsComocap) {
    bytes += 2 * pending * sizeof(Candidate);
    bytes += users * std::min(static_cast<double>(config_.max_reference_users), users) * sizeof(int);
  }
  return bytes;
}

Status Tracker::init_storage() {
  const auto& users = rig_.users();
  const auto& trs = rig_.transceivers();
  node_.assign(trs.size(), Node());
  user_first_.assign(users.size(), 0);
  user_count_.assign(users.size(), 0);
  // Body transceivers grouped by user (users in rig order, transceivers in rig order within).
  std::vector<int> user_of(trs.size(), -1);
  for (size_t i = 0; i < trs.size(); ++i) {
    if (!trs[i].is_environment()) {
      user_of[i] = rig_.user_index(trs[i].user);
      ++user_count_[static_cast<size_t>(user_of[i])];
    }
  }
  for (size_t u = 1; u < users.size(); ++u) user_first_[u] = user_first_[u - 1] + user_count_[u - 1];
  body_.resize(rig_.body_count());
  {
    std::vector<int> fill(user_first_);
    for (size_t i = 0; i < trs.size(); ++i) {
      if (user_of[i] < 0) continue;
      const int b = fill[static_cast<size_t>(user_of[i])]++;
      node_[i].body = b;
      body_[static_cast<size_t>(b)] = {trs[i].id, user_of[i], static_cast<int>(i)};
    }
  }
  for (size_t i = 0; i < trs.size(); ++i) {
    if (!trs[i].is_environment()) continue;
    node_[i].env_position = trs[i].position;
    node_[i].env_variance = trs[i].position_sigma * trs[i].position_sigma;
  }
  // Refuse what cannot be held before allocating it: the dense covariance, then the whole.
  if (!decoupled() && body_.size() > limits::kMaxDenseBodyTransceivers) {
    const size_t n = 6 * body_.size();
    char gib[32];
    std::snprintf(gib, sizeof gib, "%.1f GiB", static_cast<double>(n) * static_cast<double>(n) * 8.0 / double(1 << 30));
    return {COMOCAP_ERROR_OUT_OF_MEMORY,
            std::string(config_.method == Method::Joint ? "joint" : "the aggregate structure") + " keeps a dense " +
                std::to_string(n) + " x " + std::to_string(n) + " covariance (" + gib + ") for " +
                std::to_string(body_.size()) + " body transceivers: at most " +
                std::to_string(limits::kMaxDenseBodyTransceivers) +
                " body transceivers (limits::kMaxDenseBodyTransceivers); comocap and ms-comocap in the "
                "decoupled structure keep one block per user"};
  }
  if (decoupled() && users.size() > 1) {
    size_t refs = users.size() - 1;
    if (config_.method == Method::MsComocap && config_.max_reference_users > 0) {
      refs = std::min<size_t>(refs, config_.max_reference_users);
    }
    const size_t cap = config_.reference_workspaces ? config_.reference_workspaces : limits::kReferenceWorkspaces;
    reference_slots_ = std::max<size_t>(1, std::min(refs, cap));
  }
  const double need = storage_estimate();
  if (need > static_cast<double>(limits::kMaxTrackerBytes)) {
    return {COMOCAP_ERROR_OUT_OF_MEMORY,
            "the tracker would need " + mib(need) + " for " + std::to_string(users.size()) + " users, " +
                std::to_string(body_.size()) + " body transceivers and max_pending " +
                std::to_string(config_.max_pending) + " (" + (decoupled() ? "decoupled" : "dense") +
                "): at most " + mib(static_cast<double>(limits::kMaxTrackerBytes)) + " (limits::kMaxTrackerBytes)"};
  }
  const Eigen::Index n = static_cast<Eigen::Index>(6 * body_.size());
  x_ = Eigen::VectorXd::Zero(n);
  if (decoupled()) {
    blocks_.resize(users.size());
    int max_count = 0;
    for (size_t u = 0; u < users.size(); ++u) {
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
      ws.slots.resize(reference_slots_);
      for (ReferenceSlot& slot : ws.slots) {
        slot.cross_buf = Eigen::VectorXd::Zero(S * E);
        slot.ee_buf = Eigen::VectorXd::Zero(E * E);
        slot.ge_buf = Eigen::VectorXd::Zero(E);
      }
      ws.bound.reserve(reference_slots_);
      ws.batch.reserve(reference_slots_);
      ws.L = ws.M = ws.W = Eigen::VectorXd::Zero(S * S);
      ws.info_pp = Eigen::VectorXd::Zero((S / 2) * (S / 2));
      ws.Le = ws.Me = ws.Xe = Eigen::VectorXd::Zero(E * E);
      ws.G = Eigen::VectorXd::Zero(S * E);
      ws.tmp = Eigen::VectorXd::Zero(E);
      ws.coords.reserve(static_cast<size_t>(E));
    }
    sides_.resize(2 * static_cast<size_t>(config_.max_pending));
    side_done_.assign(2 * static_cast<size_t>(config_.max_pending), 0);
    side_start_.assign(users.size() + 1, 0u);
    side_fill_.assign(users.size(), 0u);
    if (config_.method == Method::MsComocap) {
      candidates_.resize(2 * static_cast<size_t>(config_.max_pending));
      const size_t k = config_.max_reference_users;
      if (k > 0 && users.size() > k + 1) allowed_refs_.assign(users.size() * k, 0);
    }
    user_distance_.reserve(users.size());
    user_centre_.assign(users.size(), Vec3::Zero());
    if (config_.threads > 1) pool_ = std::make_unique<WorkerPool>(config_.threads - 1);
  } else {
    P_ = Eigen::MatrixXd::Zero(n, n);
    h_ = Eigen::VectorXd::Zero(n);
  }
  initialised_.assign(body_.size(), 0);
  uninitialised_ = body_.size();
  ranges_.reserve(config_.max_pending);
  fixes_.reserve(config_.max_pending);
  done_.assign(config_.max_pending, 0);
  scores_.reserve(config_.max_pending);
  init_ranges_.resize(body_.size() * limits::kInitialisationRanges);
  init_count_.assign(body_.size(), 0);
  lock_.assign(body_.size(), Lock{});
  gate_chi2_3_ = config_.gate_chi2 > 0.0 ? chi2_3_matching(config_.gate_chi2) : 0.0;
  std::vector<int> body_user(body_.size());
  for (size_t b = 0; b < body_.size(); ++b) body_user[b] = body_[b].user;
  monitor_.reset(users.size(), body_user, config_.method != Method::EnvOnly, 1.0,
                 kUnobservableSigma);
  weak_.assign(users.size(), WeakModes());
  weak_centroid_.assign(users.size(), Vec3::Zero());
  held_noise_.assign(users.size(), Eigen::Matrix<double, 6, 6>::Zero());
  held_.assign(users.size(), Eigen::Matrix<double, 12, 12>::Zero());
  held_rank_.assign(users.size(), 0);
  return Status::ok();
}

int Tracker::body_index(uint32_t id) const {
  const int i = rig_.transceiver_index(id);
  return i < 0 ? -1 : node_[static_cast<size_t>(i)].body;
}

// ---- validation and queueing --------------------------------------------------------------------

Status Tracker::check_range(const RangeMeasurement& m) const {
  int a = -1, b = -1;
  return check_range(m, &a, &b);
}

Status Tracker::check_range(const RangeMeasurement& m, int* node_from, int* node_to) const {
  if (!std::isfinite(m.time) || !std::isfinite(m.range) || !std::isfinite(m.sigma)) {
    return {COMOCAP_ERROR_NOT_FINITE, "range " + id_str(m.from) + "-" + id_str(m.to) +
                                          ": time, range and sigma must be finite"};
  }
  if (m.range < 0.0 || m.range > config_.max_range) {
    return {COMOCAP_ERROR_RANGE_INVALID, "range " + id_str(m.from) + "-" + id_str(m.to) + " of " +
                                             std::to_string(m.range) + " m is outside [0, " +
                                             std::to_string(config_.max_range) + "] m"};
  }
  if (!(m.flags & kRangeFlagDefaultSigma) && !(m.sigma >= kMinSigma && m.sigma <= kMaxSigma)) {
    return {COMOCAP_ERROR_SIGMA_INVALID, "range " + id_str(m.from) + "-" + id_str(m.to) + ": sigma " +
                                             std::to_string(m.sigma) + " m is outside [1e-6, 10] m"};
  }
  const int a = rig_.transceiver_index(m.from), b = rig_.transceiver_index(m.to);
  *node_from = a;
  *node_to = b;
  if (a < 0) return {COMOCAP_ERROR_UNKNOWN_ID, "range names transceiver " + id_str(m.from) + ", which the rig does not have"};
  if (b < 0) return {COMOCAP_ERROR_UNKNOWN_ID, "range names transceiver " + id_str(m.to) + ", which the rig does not have"};
  if (a == b) return {COMOCAP_ERROR_SELF_PAIR, "range from transceiver " + id_str(m.from) + " to itself"};
  if (node_[static_cast<size_t>(a)].body < 0 && node_[static_cast<size_t>(b)].body < 0) {
    return {COMOCAP_ERROR_ENVIRONMENT_PAIR, "range between environment transceivers " +
                                                id_str(m.from) + " and " + id_str(m.to) +
                                                " carries no information about any user"};
  }
  if (std::isfinite(time_) && m.time < time_ - config_.time_tolerance) {
    return {COMOCAP_ERROR_TIME_BACKWARDS, "range at t=" + std::to_string(m.time) +
                                              " s is older than the tracker time " +
                                              std::to_string(time_) + " s minus the tolerance"};
  }
  return Status::ok();
}

Status Tracker::push_range(const RangeMeasurement& m) {
  int a = -1, b = -1;
  Status s = check_range(m, &a, &b);
  if (!s) {
    ++refused_since_advance_;
    return s;
  }
  if (ranges_.size() >= config_.max_pending) {
    ++refused_since_advance_;
    return {COMOCAP_ERROR_QUEUE_FULL, "pending range queue is full (" +
                                          std::to_string(config_.max_pending) + "); call advance"};
  }
  QueuedRange q{m, seq_++, a, b};
  if (q.m.flags & kRangeFlagDefaultSigma) q.m.sigma = config_.default_range_sigma;
  ranges_.push_back(q);
  return Status::ok();
}

Status Tracker::check_fix(const PositionFix& f) const {
  if (!std::isfinite(f.time) || !f.position.allFinite() || !f.covariance.allFinite()) {
    return {COMOCAP_ERROR_NOT_FINITE, "position fix of " + id_str(f.transceiver) + " has a non-finite value"};
  }
  const int i = rig_.transceiver_index(f.transceiver);
  if (i < 0) return {COMOCAP_ERROR_UNKNOWN_ID, "position fix names transceiver " + id_str(f.transceiver) + ", which the rig does not have"};
  if (node_[static_cast<size_t>(i)].body < 0) {
    return {COMOCAP_ERROR_NOT_BODY_TRANSCEIVER, "position fix of environment transceiver " + id_str(f.transceiver)};
  }
  const double asym = (f.covariance - f.covariance.transpose()).cwiseAbs().maxCoeff();
  Eigen::LLT<Mat3> llt(f.covariance);
  if (asym > 1e-12 * std::max(1.0, f.covariance.cwiseAbs().maxCoeff()) || llt.info() != Eigen::Success ||
      f.covariance.diagonal().minCoeff() < kMinSigma * kMinSigma) {
    return {COMOCAP_ERROR_COVARIANCE_INVALID, "position fix of " + id_str(f.transceiver) +
                                                  ": covariance must be symmetric positive definite"};
  }
  if (std::isfinite(time_) && f.time < time_ - config_.time_tolerance) {
    return {COMOCAP_ERROR_TIME_BACKWARDS, "position fix at t=" + std::to_string(f.time) +
                                              " s is older than the tracker time minus the tolerance"};
  }
  return Status::ok();
}

Status Tracker::push_fix(const PositionFix& f) {
  Status s = check_fix(f);
  if (!s) {
    ++refused_since_advance_;
    return s;
  }
  if (fixes_.size() >= config_.max_pending) {
    ++refused_since_advance_;
    return {COMOCAP_ERROR_QUEUE_FULL, "pending fix queue is full; call advance"};
  }
  fixes_.push_back({f, seq_++, node_[static_cast<size_t>(rig_.transceiver_index(f.transceiver))].body});
  return Status::ok();
}

Status Tracker::set_initial_state(uint32_t id, const Vec3& p, const Vec3& v, double p_sigma,
                                  double v_sigma) {
  const int i = rig_.transceiver_index(id);
  if (i < 0) return {COMOCAP_ERROR_UNKNOWN_ID, "no transceiver " + id_str(id)};
  const int b = node_[static_cast<size_t>(i)].body;
  if (b < 0) return {COMOCAP_ERROR_NOT_BODY_TRANSCEIVER, "transceiver " + id_str(id) + " is fixed in the environment"};
  if (!p.allFinite() || !v.allFinite() || !std::isfinite(p_sigma) || !std::isfinite(v_sigma)) {
    return {COMOCAP_ERROR_NOT_FINITE, "initial state of " + id_str(id) + " has a non-finite value"};
  }
  if (p_sigma > 100.0 || v_sigma > 100.0) {
    return {COMOCAP_ERROR_SIGMA_INVALID, "initial sigmas must be at most 100"};
  }
  if (initialised_[static_cast<size_t>(b)]) {
    return {COMOCAP_ERROR_CALL_ORDER, "transceiver " + id_str(id) + " is already being tracked"};
  }
  init_body(b, p, v, p_sigma > 0.0 ? p_sigma : config_.initial_position_sigma,
            v_sigma > 0.0 ? v_sigma : config_.initial_velocity_sigma);
  return Status::ok();
}

void Tracker::init_body(int body, const Vec3& p, const Vec3& v, double p_sigma, double v_sigma) {
  const Eigen::Index o = 6 * body;
  x_.segment<3>(o) = p;
  x_.segment<3>(o + 3) = v;
  if (!initialised_[static_cast<size_t>(body)]) --uninitialised_;
  // The initialisation bookkeeping stays: a transceiver that loses its lock is put back by it.
  init_count_[static_cast<size_t>(body)] = 0;
  lock_[static_cast<size_t>(body)].doubt_since = kNaN;
  initialised_[static_cast<size_t>(body)] = 1;
  if (decoupled()) {
    UserBlock& b = blocks_[static_cast<size_t>(body_[static_cast<size_t>(body)].user)];
    const Eigen::Index l = o - b.offset;
    b.P.middleRows(l, 6).setZero();
    b.P.middleCols(l, 6).setZero();
    b.P.block<3, 3>(l, l).diagonal().setConstant(p_sigma * p_sigma);
    b.P.block<3, 3>(l + 3, l + 3).diagonal().setConstant(v_sigma * v_sigma);
    return;
  }
  P_.middleRows(o, 6).setZero();
  P_.middleCols(o, 6).setZero();
  P_.block<3, 3>(o, o).diagonal().setConstant(p_sigma * p_sigma);
  P_.block<3, 3>(o + 3, o + 3).diagonal().setConstant(v_sigma * v_sigma);
  initialised_[static_cast<size_t>(body)] = 1;
}

// ---- the filter ------------------------------------------------------------------------------

void Tracker::sort_ranges_by_time(size_t from) {
  auto earlier = [](const QueuedRange& l, const QueuedRange& r) {
    return l.m.time < r.m.time || (l.m.time == r.m.time && l.seq < r.seq);
  };
  const auto first = ranges_.begin() + static_cast<std::ptrdiff_t>(from);
  if (!std::is_sorted(first, ranges_.end(), earlier)) std::sort(first, ranges_.end(), earlier);
}

Status Tracker::advance(double t) {
  if (!std::isfinite(t)) return {COMOCAP_ERROR_NOT_FINITE, "advance time must be finite"};
  if (std::isfinite(time_) && t < time_) {
    return {COMOCAP_ERROR_TIME_BACKWARDS, "advance to t=" + std::to_string(t) +
                                              " s, before the tracker time " + std::to_string(time_)};
  }
  const uint64_t total_used = diag_.total_used, total_gated = diag_.total_gated;
  const uint64_t total_reacquired = diag_.total_reacquired;
  diag_ = StepDiagnostics();
  diag_.total_used = total_used;
  diag_.total_gated = total_gated;
  diag_.total_reacquired = total_reacquired;
  diag_.refused_invalid = refused_since_advance_;
  refused_since_advance_ = 0;

  auto fix_by_time = [](const QueuedFix& l, const QueuedFix& r) {
    return l.f.time < r.f.time || (l.f.time == r.f.time && l.seq < r.seq);
  };
  // The scalar updates of the aggregate structure are sequential: they take the ranges in time
  // order. A decoupled step is one batch linearised at its prediction, so only which step a range
  // falls in matters; there the steps are cut out of the unsorted queue by partitioning, which is
  // linear where a sort is not (a broadcast's receptions arrive scattered over tens of ms). Many
  // small steps (distinct times, no group window) would make that quadratic, so after a few the
  // rest of the queue is sorted after all. Both ways cut the same steps.
  constexpr int kPartitionedSteps = 4;
  bool sorted = !decoupled();
  if (sorted) sort_ranges_by_time(0);
  if (!std::is_sorted(fixes_.begin(), fixes_.end(), fix_by_time)) {
    std::sort(fixes_.begin(), fixes_.end(), fix_by_time);
  }
  if (!std::isfinite(time_)) {
    // First advance: the clock starts at the earliest queued measurement (or t).
    time_ = t;
    for (const QueuedRange& q : ranges_) time_ = std::min(time_, q.m.time);
    if (!fixes_.empty()) time_ = std::min(time_, fixes_.front().f.time);
  }

  size_t ri = 0, fi = 0;
  const size_t rn = ranges_.size(), fn = fixes_.size();
  for (int step = 0;; ++step) {
    if (!sorted && step == kPartitionedSteps) {
      sort_ranges_by_time(ri);
      sorted = true;
    }
    double rt = kNaN;
    if (sorted) {
      if (ri < rn && ranges_[ri].m.time <= t) rt = ranges_[ri].m.time;
    } else {
      for (size_t i = ri; i < rn; ++i) {
        const double ti = ranges_[i].m.time;
        if (ti <= t && !(ti >= rt)) rt = ti;  // the earliest due (NaN compares false)
      }
    }
    const double ft = fi < fn && fixes_[fi].f.time <= t ? fixes_[fi].f.time : kNaN;
    if (std::isnan(rt) && std::isnan(ft)) break;
    const double start = std::isnan(rt) ? ft : (std::isnan(ft) ? rt : std::min(rt, ft));
    const double end = start + config_.group_window;
    size_t re = ri, fe = fi;
    auto in_step = [end, t](const QueuedRange& q) { return q.m.time <= end && q.m.time <= t; };
    if (sorted) {
      while (re < rn && in_step(ranges_[re])) ++re;
    } else {
      re = static_cast<size_t>(std::partition(ranges_.begin() + static_cast<std::ptrdiff_t>(ri), ranges_.end(), in_step) -
                               ranges_.begin());
    }
    while (fe < fn && fixes_[fe].f.time <= end && fixes_[fe].f.time <= t) ++fe;
    // Measurements older than the tracker time (within the tolerance) are applied at its time.
    process_step(ri, re, fi, fe, std::max(start, time_));
    ri = re;
    fi = fe;
  }
  ranges_.erase(ranges_.begin(), ranges_.begin() + static_cast<std::ptrdiff_t>(ri));
  fixes_.erase(fixes_.begin(), fixes_.begin() + static_cast<std::ptrdiff_t>(fi));
  predict_to(t);
  return Status::ok();
}

void Tracker::predict_to(double t) {
  const double dt = t - time_;
  if (!(dt > 0.0)) return;
  if (decoupled()) {
    for (size_t u = 0; u < blocks_.size(); ++u) {
      UserBlock& b = blocks_[u];
      predict_in_place(x_.segment(b.offset, b.size), b.P, dt, config_.process_noise_q,
                       initialised_.data() + user_first_[u]);
    }
  } else {
    predict_in_place(x_, P_, dt, config_.process_noise_q, initialised_.data());
  }
  grow_held_modes(dt);
  time_ = t;
}

Eigen::Index Tracker::local_offset(int body) const {
  return decoupled() ? 6 * (body - user_first_[static_cast<size_t>(body_[static_cast<size_t>(body)].user)])
                     : 6 * body;
}

Mat3 Tracker::position_covariance(int body) const {
  if (decoupled()) {
    const UserBlock& b = blocks_[static_cast<size_t>(body_[static_cast<size_t>(body)].user)];
    const Eigen::Index l = local_offset(body);
    return b.P.block<3, 3>(l, l);
  }
  return P_.block<3, 3>(6 * body, 6 * body);
}

Mat3 Tracker::position_cross_covariance(int a, int b) const {
  if (decoupled()) {
    const int ua = body_[static_cast<size_t>(a)].user, ub = body_[static_cast<size_t>(b)].user;
    if (ua != ub) return Mat3::Zero();  // users' filters are independent in this structure
    return blocks_[static_cast<size_t>(ua)].P.block<3, 3>(local_offset(a), local_offset(b));
  }
  return P_.block<3, 3>(6 * a, 6 * b);
}

Eigen::MatrixXd Tracker::covariance() const {
  if (!decoupled()) return P_;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(x_.size(), x_.size());
  for (const UserBlock& b : blocks_) P.block(b.offset, b.offset, b.size, b.size) = b.P;
  return P;
}

Vec3 Tracker::node_position(int node) const {
  const Node& n = node_[static_cast<size_t>(node)];
  return n.body >= 0 ? Vec3(x_.segment<3>(6 * n.body)) : n.env_position;
}

bool Tracker::node_known(int node) const {
  const Node& n = node_[static_cast<size_t>(node)];
  return n.body < 0 || initialised_[static_cast<size_t>(n.body)];
}

void Tracker::process_step(size_t r_begin, size_t r_end, size_t f_begin, size_t f_end, double t) {
  predict_to(t);
  ++steps_;
  diag_.offered += (r_end - r_begin) + (f_end - f_begin);

  // Initialisation first: ranges from unknown transceivers (and from those whose lock is in
  // doubt) to known points feed multilateration.
  for (size_t i = r_begin; i < r_end; ++i) {
    const QueuedRange& q = ranges_[i];
    for (int side = 0; side < 2; ++side) {
      const int self = side == 0 ? q.a : q.b, other = side == 0 ? q.b : q.a;
      const int body = node_[static_cast<size_t>(self)].body;
      if (body < 0 || !node_known(other)) continue;
      if (initialised_[static_cast<size_t>(body)] && std::isnan(lock_[static_cast<size_t>(body)].doubt_since)) continue;
      record_init_range(body, other, q.m.range, q.m.time, t);
    }
  }
  for (size_t i = f_begin; i < f_end; ++i) {
    const QueuedFix& q = fixes_[i];
    if (!initialised_[static_cast<size_t>(q.body)]) {
      const double ps = std::sqrt(q.f.covariance.diagonal().maxCoeff());
      init_body(q.body, q.f.position, Vec3::Zero(), ps, config_.initial_velocity_sigma);
    }
  }
  for (size_t b = 0; b < body_.size(); ++b) {
    if (!initialised_[b]) try_initialise(static_cast<int>(b), t);
  }

  find_weak_modes();
  process_step_structure(r_begin, r_end, f_begin, f_end, t);
  check_locks(t);
}

void Tracker::check_locks(double t) {
  // After the step: a transceiver of which the gate refused at least half of the range sides
  // offered, in every step for config_.reacquire_after, is put back by multilateration from the
  // ranges it heard while in doubt. A step that offered it nothing changes nothing.
  if (!(config_.reacquire_after > 0.0)) return;
  for (size_t b = 0; b < lock_.size(); ++b) {
    Lock& l = lock_[b];
    const bool offered = l.offered > 0 && initialised_[b];
    const bool refused = 2 * l.gated >= l.offered;
    l.offered = l.gated = 0;
    if (!offered) continue;
    if (!refused) {
      if (!std::isnan(l.doubt_since)) {
        l.doubt_since = kNaN;
        init_count_[b] = 0;
      }
      continue;
    }
    if (std::isnan(l.doubt_since)) {
      l.doubt_since = t;  // its ranges are recorded from the next step on
      init_count_[b] = 0;
      continue;
    }
    if (t - l.doubt_since >= config_.reacquire_after && try_initialise(static_cast<int>(b), t)) {
      ++diag_.total_reacquired;
    }
  }
}

void Tracker::process_step_structure(size_t r_begin, size_t r_end, size_t f_begin, size_t f_end, double t) {
  if (decoupled()) {
    process_step_decoupled(r_begin, r_end, f_begin, f_end, t);
    return;
  }
  const size_t count = r_end - r_begin;
  std::fill(done_.begin(), done_.begin() + static_cast<std::ptrdiff_t>(count), 0);
  const int users = static_cast<int>(user_first_.size());

  if (config_.method == Method::Joint || config_.method == Method::EnvOnly) {
    for (size_t i = f_begin; i < f_end; ++i) process_fix(fixes_[i], -1);
    for (size_t i = r_begin; i < r_end; ++i) process_range(ranges_[i], -1);
    return;
  }

  // comocap / ms-comocap: each user is the target in turn, starting with a rotating one.
  for (int k = 0; k < users; ++k) {
    const int target = static_cast<int>((steps_ + static_cast<uint64_t>(k)) % static_cast<uint64_t>(users));
    drop_reference_blocks(target);
    for (size_t i = f_begin; i < f_end; ++i) {
      if (body_[static_cast<size_t>(fixes_[i].body)].user == target) process_fix(fixes_[i], target);
    }
    // The target's candidates: ranges with an end on the target not yet used this step.
    scores_.clear();
    for (size_t i = r_begin; i < r_end; ++i) {
      if (done_[i - r_begin]) continue;
      const QueuedRange& q = ranges_[i];
      const int ba = node_[static_cast<size_t>(q.a)].body, bb = node_[static_cast<size_t>(q.b)].body;
      const bool mine = (ba >= 0 && body_[static_cast<size_t>(ba)].user == target) ||
                        (bb >= 0 && body_[static_cast<size_t>(bb)].user == target);
      if (!mine) continue;
      done_[i - r_begin] = 1;
      scores_.emplace_back(config_.method == Method::MsComocap ? selection_score(q) : 0.0,
                           static_cast<uint32_t>(i));
    }
    size_t keep = scores_.size();
    if (config_.method == Method::MsComocap && !scores_.empty()) {
      // Section 3.3: keep the candidates whose predicted uncertainty is largest against their
      // noise (diagonal of H P H^T over R). nth_element partitions without allocating.
      keep = static_cast<size_t>(std::ceil(config_.selection_fraction * static_cast<double>(scores_.size())));
      keep = std::min(std::max<size_t>(keep, 1), scores_.size());
      std::nth_element(scores_.begin(), scores_.begin() + static_cast<std::ptrdiff_t>(keep - 1), scores_.end(),
                       [](const auto& l, const auto& r) { return l.first > r.first || (l.first == r.first && l.second < r.second); });
      // Apply the kept ones in arrival order so results do not depend on the partition's order.
      std::sort(scores_.begin(), scores_.begin() + static_cast<std::ptrdiff_t>(keep),
                [](const auto& l, const auto& r) { return l.second < r.second; });
      diag_.deselected += scores_.size() - keep;
    }
    for (size_t j = 0; j < keep; ++j) process_range(ranges_[scores_[j].second], target);
  }
}

void Tracker::drop_reference_blocks(int target) {
  const int users = static_cast<int>(user_first_.size());
  if (users <= 2) return;  // with two users there is no reference-reference block
  for (int u = 0; u < users; ++u) {
    if (u == target) continue;
    for (int v = 0; v < users; ++v) {
      if (v == target || v == u) continue;
      P_.block(6 * user_first_[static_cast<size_t>(u)], 6 * user_first_[static_cast<size_t>(v)],
               6 * user_count_[static_cast<size_t>(u)], 6 * user_count_[static_cast<size_t>(v)])
          .setZero();
    }
  }
}

double Tracker::selection_score(const QueuedRange& q) const {
  const Node& na = node_[static_cast<size_t>(q.a)];
  const Node& nb = node_[static_cast<size_t>(q.b)];
  if (!node_known(q.a) || !node_known(q.b)) return -1.0;
  const RangePrediction pr = predict_range(node_position(q.a), node_position(q.b));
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

void Tracker::process_range(const QueuedRange& q, int target_user) {
  const Node& na = node_[static_cast<size_t>(q.a)];
  const Node& nb = node_[static_cast<size_t>(q.b)];
  const bool env_link = na.body < 0 || nb.body < 0;
  if (config_.method == Method::EnvOnly && !env_link) {
    ++diag_.deselected;
    return;
  }
  if (!node_known(q.a) || !node_known(q.b)) {
    ++diag_.deferred;
    return;
  }
  const RangePrediction pr = predict_range(node_position(q.a), node_position(q.b));
  if (!pr.valid) {
    ++diag_.gated;
    ++diag_.total_gated;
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
  const Vec3 linearised_at = x_.segment<3>(6 * b1);
  const bool used =
      scalar_update(b1, c1, b2, -pr.unit, innovation, variance, target_user, config_.gate_chi2, &nis);
  if (used) {
    ++diag_.used;
    ++diag_.total_used;
    diag_.nis_sum += nis;
  } else {
    ++diag_.gated;
    ++diag_.total_gated;
  }
  count_gate(b1, !used);
  if (b2 >= 0) count_gate(b2, !used);
  const int u1 = body_[static_cast<size_t>(b1)].user;
  monitor_.add_innovation(q.m.time, u1, nis, !used);
  if (b2 >= 0 && body_[static_cast<size_t>(b2)].user != u1) {
    monitor_.add_innovation(q.m.time, body_[static_cast<size_t>(b2)].user, nis, !used);
  }
  if (!used) return;
  if (env_link) {
    monitor_.add_anchor_range(q.m.time, b1, linearised_at, c1, variance);
  } else if (body_[static_cast<size_t>(b2)].user != u1) {
    monitor_.add_link(q.m.time, u1, body_[static_cast<size_t>(b2)].user);
  }
}

void Tracker::process_fix(const QueuedFix& q, int target_user) {
  if (!initialised_[static_cast<size_t>(q.body)]) return;
  const Eigen::Index o = 6 * q.body;
  const Vec3 y = q.f.position - x_.segment<3>(o);
  const Vec3 linearised_at = x_.segment<3>(o);
  // Gate on the full 3-D innovation: NIS = y^T S^-1 y with S = P_pp + R (Cholesky solve).
  const Mat3 S = P_.block<3, 3>(o, o) + q.f.covariance;
  Eigen::LLT<Mat3> llt(S);
  if (llt.info() != Eigen::Success) {
    ++diag_.gated;
    ++diag_.total_gated;
    return;
  }
  const double nis3 = y.dot(llt.solve(y));
  if (gate_chi2_3_ > 0.0 && nis3 > gate_chi2_3_) {
    ++diag_.gated;
    ++diag_.total_gated;
    monitor_.add_innovation(q.f.time, body_[static_cast<size_t>(q.body)].user, nis3 / 3.0, true);
    return;
  }
  // Whiten R = L L^T: rows of L^-1 H are independent unit-variance scalar measurements.
  Eigen::LLT<Mat3> rllt(q.f.covariance);
  const Mat3 Linv = rllt.matrixL().solve(Mat3::Identity());
  const Vec3 yw = Linv * q.f.position;
  for (int k = 0; k < 3; ++k) {
    const Vec3 c = Linv.row(k).transpose();
    const double innovation = yw(k) - c.dot(x_.segment<3>(o));
    double nis = 0.0;
    scalar_update(q.body, c, -1, Vec3::Zero(), innovation, 1.0, target_user, 0.0, &nis);
  }
  ++diag_.used;
  ++diag_.total_used;
  diag_.nis_sum += nis3 / 3.0;
  monitor_.add_innovation(q.f.time, body_[static_cast<size_t>(q.body)].user, nis3 / 3.0, false);
  monitor_.add_fix(q.f.time, q.body, linearised_at, rllt.solve(Mat3::Identity()));
}

bool Tracker::scalar_update(int b1, const Vec3& c1, int b2, const Vec3& c2, double innovation,
                            double variance, int target_user, double gate, double* nis) {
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
  x_.noalias() += h_ * (innovation / root);
  // Step 4: the covariance, over the blocks the method keeps.
  if (config_.method == Method::Joint || target_user < 0 || user_first_.size() <= 2) {
    for (Eigen::Index j = 0; j < h_.size(); ++j) {
      const double gj = h_(j);
      if (gj != 0.0) P_.col(j).noalias() -= h_ * gj;
    }
    return true;
  }
  // comocap: the target's columns (all rows), each reference user's own block, and the target's
  // rows mirrored from its columns. Reference-reference blocks stay dropped.
  const Eigen::Index t0 = 6 * user_first_[static_cast<size_t>(target_user)];
  const Eigen::Index tn = 6 * user_count_[static_cast<size_t>(target_user)];
  for (Eigen::Index j = t0; j < t0 + tn; ++j) P_.col(j).noalias() -= h_ * h_(j);
  for (size_t u = 0; u < user_first_.size(); ++u) {
    if (static_cast<int>(u) == target_user) continue;
    const Eigen::Index u0 = 6 * user_first_[u], un = 6 * user_count_[u];
    for (Eigen::Index j = u0; j < u0 + un; ++j) {
      P_.col(j).segment(u0, un).noalias() -= h_.segment(u0, un) * h_(j);
    }
    P_.block(t0, u0, tn, un) = P_.block(u0, t0, un, tn).transpose();
  }
  return true;
}

namespace {
Mat3 skew3(const Vec3& v) {
  Mat3 s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}
// The rigid motion exp(twist) applied to p, twist [v; w] about the room origin (a screw: for
// v = c x w, the rotation by |w| about the axis through c).
Vec3 apply_twist(const Eigen::Matrix<double, 6, 1>& twist, const Vec3& p) {
  const Vec3 v = twist.head<3>(), w = twist.tail<3>();
  const double th = w.norm();
  const Mat3 W = skew3(w);
  Mat3 R = Mat3::Identity(), V = Mat3::Identity();
  if (th > 1e-9) {
    R += std::sin(th) / th * W + (1.0 - std::cos(th)) / (th * th) * W * W;
    V += (1.0 - std::cos(th)) / (th * th) * W + (th - std::sin(th)) / (th * th * th) * W * W;
  } else {
    R += W + 0.5 * W * W;
    V += 0.5 * W + W * W / 6.0;
  }
  return R * p + V * v;
}
}  // namespace

void Tracker::user_centroids(std::vector<Vec3>* out) const {
  for (size_t v = 0; v < user_first_.size(); ++v) {
    Vec3 c = Vec3::Zero();
    int n = 0;
    for (int k = 0; k < user_count_[v]; ++k) {
      const int b = user_first_[v] + k;
      if (!initialised_[static_cast<size_t>(b)]) continue;
      c += x_.segment<3>(6 * b);
      ++n;
    }
    (*out)[v] = n ? Vec3(c / n) : Vec3::Zero();
  }
}

void Tracker::find_weak_modes() {
  if (config_.method == Method::EnvOnly) return;
  const size_t users = user_first_.size();
  user_centroids(&weak_centroid_);
  monitor_.weak_modes(time_, weak_centroid_, &weak_);
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  for (size_t u = 0; u < users; ++u) {
    const WeakModes& w = weak_[u];
    if (w.count == 0) {
      held_rank_[u] = 0;
      held_[u].setZero();
      held_noise_[u].setZero();
      continue;
    }
    // The weak twists about the room origin ([dt; dw] = T [dt'; dw'] about the centre), made
    // orthonormal.
    Mat6 T = Mat6::Identity();
    T.block<3, 3>(0, 3) = skew3(w.centre);
    Mat6 B = Mat6::Zero();
    B.leftCols(w.count) = T * w.basis.leftCols(w.count);
    int rank = 0;
    for (int m = 0; m < w.count; ++m) {
      for (int pass = 0; pass < 2; ++pass) {
        for (int i = 0; i < rank; ++i) B.col(m) -= B.col(i).dot(B.col(m)) * B.col(i);
      }
      const double n1 = B.col(m).norm();
      if (!(n1 > 1e-9)) continue;
      B.col(rank) = B.col(m) / n1;
      ++rank;
    }
    B.rightCols(6 - rank).setZero();
    // Keep what was held within the current weak subspace (it starts at zero when the modes
    // become weak: until then the filter's own covariance covered them).
    const Mat6 Pi = B.leftCols(rank) * B.leftCols(rank).transpose();
    if (held_rank_[u] > 0) {
      for (int i = 0; i < 2; ++i) {
        for (int j = 0; j < 2; ++j) held_[u].block<6, 6>(6 * i, 6 * j) = Pi * held_[u].block<6, 6>(6 * i, 6 * j) * Pi;
      }
    } else {
      held_[u].setZero();
    }
    held_rank_[u] = rank;
    // The PV model's noise on the group's rigid motion: the least-squares twist of independent
    // per-transceiver accelerations of density q has density q A^-1, A = sum_i J_i^T J_i with
    // J_i = [I, -[p_i]x]; restricted to the weak subspace: W (W^T A^-1 W) W^T (Cholesky solves).
    Mat6 A = Mat6::Zero();
    for (size_t v = 0; v < users; ++v) {
      if (weak_[v].group != w.group) continue;
      for (int k = 0; k < user_count_[v]; ++k) {
        const int b = user_first_[v] + k;
        if (!initialised_[static_cast<size_t>(b)]) continue;
        Eigen::Matrix<double, 3, 6> J;
        J << Mat3::Identity(), -skew3(x_.segment<3>(6 * b));
        A.noalias() += J.transpose() * J;
      }
    }
    Eigen::LLT<Mat6> llt(A);
    held_noise_[u].setZero();
    if (llt.info() == Eigen::Success && rank > 0) {
      const Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 6> X = llt.solve(B.leftCols(rank));
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6> S = B.leftCols(rank).transpose() * X;
      S = (0.5 * (S + S.transpose())).eval();
      held_noise_[u] = B.leftCols(rank) * S * B.leftCols(rank).transpose();
    }
  }
}

void Tracker::grow_held_modes(double dt) {
  if (!(dt > 0.0)) return;
  const Mat2 qa = axis_process_noise(config_.process_noise_q, dt);
  for (size_t u = 0; u < held_.size(); ++u) {
    if (held_rank_[u] == 0) continue;
    Eigen::Matrix<double, 12, 12>& S = held_[u];
    // [twist; rate] under the constant-rate model: Phi = [I dt I; 0 I], then the noise.
    Eigen::Matrix<double, 12, 12> F = Eigen::Matrix<double, 12, 12>::Identity();
    F.block<6, 6>(0, 6) = dt * Eigen::Matrix<double, 6, 6>::Identity();
    S = (F * S * F.transpose()).eval();
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 2; ++j) S.block<6, 6>(6 * i, 6 * j) += qa(i, j) * held_noise_[u];
    }
    S = (0.5 * (S + S.transpose())).eval();
  }
}

Mat3 Tracker::held_position_covariance(int body) const {
  if (config_.method == Method::EnvOnly) return Mat3::Zero();
  const size_t u = static_cast<size_t>(body_[static_cast<size_t>(body)].user);
  if (held_rank_[u] == 0) return Mat3::Zero();
  // The transceiver's spread under the held twist, by sigma points through the exact rigid
  // motion (so that the chord of a rotation about the anchor, not only its tangent, is covered):
  // the mean square about the estimate over +-sqrt(m) times the factor's columns.
  const Eigen::Matrix<double, 6, 6> S = held_[u].topLeftCorner<6, 6>();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(S);
  const Vec3 p = x_.segment<3>(6 * body);
  int m = 0;
  for (int i = 0; i < 6; ++i) m += es.eigenvalues()(i) > 0.0 ? 1 : 0;
  if (m == 0) return Mat3::Zero();
  Mat3 c = Mat3::Zero();
  for (int i = 0; i < 6; ++i) {
    const double l = es.eigenvalues()(i);
    if (!(l > 0.0)) continue;
    const Eigen::Matrix<double, 6, 1> col = std::sqrt(m * l) * es.eigenvectors().col(i);
    for (double sgn : {1.0, -1.0}) {
      const Vec3 d = apply_twist(sgn * col, p) - p;
      c.noalias() += d * d.transpose();
    }
  }
  return c / (2.0 * m);
}

void Tracker::record_init_range(int body, int node, double range, double time, double t_step) {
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
      if (!(t_step - e[r].time > kInitWindow)) e[kept++] = e[r];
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

bool Tracker::try_initialise(int body, double t) {
  // Multilateration: least squares on |p - a_i| = r_i over known anchors heard recently.
  // Linear start (differences of squared ranges), then Gauss-Newton on the ranges themselves.
  constexpr int kMaxAnchors = 64;
  Vec3 anchors[kMaxAnchors];
  double ranges[kMaxAnchors];
  int n = 0;
  const InitRange* heard = init_ranges_.data() + static_cast<size_t>(body) * limits::kInitialisationRanges;
  for (size_t k = 0; k < init_count_[static_cast<size_t>(body)] && n < kMaxAnchors; ++k) {
    const InitRange& e = heard[k];  // ascending node index
    if (t - e.time > kInitWindow || !node_known(e.node)) continue;
    anchors[n] = node_position(e.node);
    ranges[n] = e.range;
    ++n;
  }
  if (n < 4) return false;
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
  if (es.eigenvalues()(0) < kCoplanarRatio * std::max(es.eigenvalues()(2), 1e-12)) return false;  // coplanar anchors
  Vec3 p = AtA.ldlt().solve(Atb);
  for (int it = 0; it < 10; ++it) {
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
    if (step.norm() < 1e-9) break;
  }
  double sq = 0.0;
  for (int i = 0; i < n; ++i) {
    const double e = (p - anchors[i]).norm() - ranges[i];
    sq += e * e;
  }
  const double rms = std::sqrt(sq / n);
  if (!p.allFinite() || rms > kMultilaterationMaxResidual) return false;
  init_body(body, p, Vec3::Zero(), std::max(config_.initial_position_sigma, 3.0 * rms),
            config_.initial_velocity_sigma);
  return true;
}

// ---- results ---------------------------------------------------------------------------------

bool Tracker::estimate(uint32_t id, TransceiverEstimate* out) const {
  const int i = rig_.transceiver_index(id);
  if (i < 0) return false;
  const TransceiverDesc& d = rig_.transceivers()[static_cast<size_t>(i)];
  out->id = id;
  out->user = d.user;
  const int b = node_[static_cast<size_t>(i)].body;
  if (b < 0) {
    out->initialised = true;
    out->position = d.position;
    out->velocity.setZero();
    out->covariance = Mat3::Identity() * (d.position_sigma * d.position_sigma);
    return true;
  }
  out->initialised = initialised_[static_cast<size_t>(b)] != 0;
  out->position = x_.segment<3>(6 * b);
  out->velocity = x_.segment<3>(6 * b + 3);
  out->covariance = position_covariance(b) + held_position_covariance(b);
  return true;
}

bool Tracker::relative(uint32_t a, uint32_t b, Vec3* offset, Mat3* covariance) const {
  TransceiverEstimate ea, eb;
  if (!estimate(a, &ea) || !estimate(b, &eb) || !ea.initialised || !eb.initialised) return false;
  *offset = eb.position - ea.position;
  Mat3 c = ea.covariance + eb.covariance;
  const int ba = body_index(a), bb = body_index(b);
  if (ba >= 0 && bb >= 0) {
    const Mat3 cross = position_cross_covariance(ba, bb);
    c -= cross + cross.transpose();
  }
  *covariance = 0.5 * (c + c.transpose());
  return true;
}

UserStatus Tracker::user_status(uint32_t user_id) const {
  UserStatus s;
  const int u = rig_.user_index(user_id);
  if (u < 0) return s;
  std::vector<Vec3> centroids(user_first_.size(), Vec3::Zero());
  user_centroids(&centroids);
  s = monitor_.status(u, std::isfinite(time_) ? time_ : 0.0, centroids, initialised_);
  s.user_id = user_id;
  return s;
}

}  // namespace comocap::filter
