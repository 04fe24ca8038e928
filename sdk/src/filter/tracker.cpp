#include "filter/tracker.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/limits.hpp"
#include "filter/motion_model.hpp"
#include "filter/aggregate_filter.hpp"
#include "filter/decoupled_filter.hpp"

namespace comocap::filter {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// chi2_3_matching: bisection over [0, kChi2SearchMax] for kChi2Bisections halvings (2^-200 of
// the interval: to the last bit of a double, for any gate a 1-dof chi-square could ask).
constexpr double kChi2SearchMax = 1000.0;
constexpr int kChi2Bisections = 200;

// Upper chi-square quantile for 3 dof with the same tail probability as `g1` for 1 dof.
double chi2_3_matching(double g1) {
  const double tail = std::erfc(std::sqrt(g1 / 2.0));
  auto cdf3 = [](double x) {
    return std::erf(std::sqrt(x / 2.0)) - std::sqrt(2.0 * x / M_PI) * std::exp(-x / 2.0);
  };
  double lo = 0.0, hi = kChi2SearchMax;
  for (int i = 0; i < kChi2Bisections; ++i) {
    const double mid = 0.5 * (lo + hi);
    (1.0 - cdf3(mid) > tail ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::string id_str(uint32_t id) { return std::to_string(id); }

std::string mib(double bytes) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.0f MiB", bytes / double(1 << 20));
  return buf;
}

}  // namespace

Status TrackerConfig::validate() const {
  auto bad = [](const std::string& what) { return Status(COMOCAP_ERROR_CONFIG_INVALID, what); };
  if (static_cast<int>(method) < 0 || static_cast<int>(method) > 3) return bad("unknown method");
  if (!(process_noise_q > 0.0) || !std::isfinite(process_noise_q)) return bad("process_noise_q must be > 0 and finite");
  if (!(default_range_sigma >= kMinRangeSigma && default_range_sigma <= kMaxRangeSigma)) return bad("default_range_sigma must lie in [1e-6, 10] m");
  if (!(gate_chi2 >= 0.0) || !std::isfinite(gate_chi2)) return bad("gate_chi2 must be >= 0 (0 disables the gate)");
  if (!(selection_fraction > 0.0 && selection_fraction <= 1.0)) return bad("selection_fraction must lie in (0, 1]");
  if (!(max_range > 0.0) || !std::isfinite(max_range)) return bad("max_range must be > 0 and finite");
  if (!(time_tolerance >= 0.0) || !std::isfinite(time_tolerance)) return bad("time_tolerance must be >= 0");
  if (!(group_window >= 0.0 && group_window < 1.0)) return bad("group_window must lie in [0, 1) s");
  if (max_pending < 1) return bad("max_pending must be >= 1");
  if (!(initial_position_sigma > 0.0 && initial_position_sigma < kMaxInitialSigma)) return bad("initial_position_sigma must lie in (0, 100) m");
  if (!(initial_velocity_sigma > 0.0 && initial_velocity_sigma < kMaxInitialSigma)) return bad("initial_velocity_sigma must lie in (0, 100) m/s");
  if (structure != Structure::Decoupled && structure != Structure::Aggregate) return bad("unknown structure");
  if (threads > 64) return bad("threads must be at most 64");
  if (!(reacquire_after >= 0.0) || !std::isfinite(reacquire_after)) return bad("reacquire_after must be >= 0 s and finite (0 = never)");
  if (!(init_window > 0.0) || !std::isfinite(init_window)) return bad("init_window must be > 0 s and finite");
  if (!(multilateration_max_residual > 0.0) || !std::isfinite(multilateration_max_residual)) return bad("multilateration_max_residual must be > 0 m and finite");
  if (!(observability_tau > 0.0) || !std::isfinite(observability_tau)) return bad("observability_tau must be > 0 s and finite");
  if (!(unobservable_sigma > 0.0) || !std::isfinite(unobservable_sigma)) return bad("unobservable_sigma must be > 0 m and finite");
  if (reference_workspaces > limits::kMaxUsers) return bad("reference_workspaces must be at most " + std::to_string(limits::kMaxUsers));
  return Status::ok();
}

Tracker::Tracker(const Rig& rig, const TrackerConfig& config)
    : rig_(rig), config_(config), policy_(&MethodPolicy::of(config.method)), time_(kNaN) {}

Tracker::~Tracker() = default;

Status Tracker::create(const Rig& rig, const TrackerConfig& config, std::unique_ptr<Tracker>* out) {
  COMOCAP_RETURN_IF_ERROR(config.validate());
  COMOCAP_RETURN_IF_ERROR(rig.validate());
  std::unique_ptr<Tracker> t(new Tracker(rig, config));
  COMOCAP_RETURN_IF_ERROR(t->init_storage());
  *out = std::move(t);
  return Status::ok();
}

double Tracker::storage_estimate(size_t reference_slots) const {
  // Mirrors init_storage and the parts it creates (and the monitor's reset): what is sized by
  // users, bodies, nodes and max_pending. Small fixed parts are left out; the budget is far above
  // them.
  using UserBlock = DecoupledFilter::UserBlock;
  const double users = static_cast<double>(state_.user_first.size());
  const double bodies = static_cast<double>(state_.body.size()), nodes = static_cast<double>(state_.node.size());
  const double pending = static_cast<double>(config_.max_pending);
  const double d = sizeof(double);
  double bytes = bodies * (6 * d + 1 + sizeof(FilterState::Body)) + nodes * sizeof(FilterState::Node);
  bytes += pending * (sizeof(QueuedRange) + sizeof(QueuedFix) + 1 + sizeof(std::pair<double, uint32_t>));
  bytes += bodies * (limits::kInitialisationRanges * sizeof(Initialisation::InitRange) + sizeof(uint16_t));
  // The monitor: per user, per body, and the [users x users] link times.
  bytes += users * (sizeof(Mat6d) + 4 * d) + bodies * (sizeof(Mat3) + d + sizeof(int)) + users * users * d;
  if (!decoupled()) {
    const double n = 6.0 * bodies;
    return bytes + n * n * d + n * d;
  }
  double max_count = 0.0;
  for (size_t u = 0; u < state_.user_first.size(); ++u) {
    const double n = 6.0 * state_.user_count[u];
    bytes += 2 * n * n * d + 3 * n * d + sizeof(UserBlock);
    max_count = std::max(max_count, static_cast<double>(state_.user_count[u]));
  }
  const double S = 6 * max_count, E = 3 * max_count;
  const double slots = static_cast<double>(reference_slots);
  const double per_worker = slots * (S * E + E * E + E) * d + (3 * S * S + S * S / 4 + 3 * E * E + S * E + E) * d + E * d;
  bytes += static_cast<double>(std::max<uint32_t>(config_.threads, 1)) * per_worker;
  bytes += 2 * pending * (sizeof(DecoupledFilter::RangeSide) + 1) + users * (2 * sizeof(uint32_t) + sizeof(std::pair<double, int>) + sizeof(Vec3));
  if (policy_->selects) {
    bytes += 2 * pending * sizeof(DecoupledFilter::Candidate);
    bytes += users * std::min(static_cast<double>(config_.max_reference_users), users) * sizeof(int);
  }
  return bytes;
}

Status Tracker::init_storage() {
  state_.build(rig_);
  const size_t users = state_.users(), bodies = state_.body.size();
  // Refuse what cannot be held before allocating it: the dense covariance, then the whole.
  if (!decoupled() && bodies > limits::kMaxDenseBodyTransceivers) {
    const size_t n = 6 * bodies;
    char gib[32];
    std::snprintf(gib, sizeof gib, "%.1f GiB", static_cast<double>(n) * static_cast<double>(n) * 8.0 / double(1 << 30));
    return {COMOCAP_ERROR_OUT_OF_MEMORY,
            std::string(policy_->dense ? method_name(config_.method) : "the aggregate structure") + " keeps a dense " +
                std::to_string(n) + " x " + std::to_string(n) + " covariance (" + gib + ") for " +
                std::to_string(bodies) + " body transceivers: at most " +
                std::to_string(limits::kMaxDenseBodyTransceivers) +
                " body transceivers (limits::kMaxDenseBodyTransceivers); comocap and ms-comocap in the "
                "decoupled structure keep one block per user"};
  }
  const size_t slots = decoupled() ? DecoupledFilter::reference_slots(config_, users) : 0;
  const double need = storage_estimate(slots);
  if (need > static_cast<double>(limits::kMaxTrackerBytes)) {
    return {COMOCAP_ERROR_OUT_OF_MEMORY,
            "the tracker would need " + mib(need) + " for " + std::to_string(users) + " users, " +
                std::to_string(bodies) + " body transceivers and max_pending " +
                std::to_string(config_.max_pending) + " (" + (decoupled() ? "decoupled" : "dense") +
                "): at most " + mib(static_cast<double>(limits::kMaxTrackerBytes)) + " (limits::kMaxTrackerBytes)"};
  }
  state_.allocate();
  queue_.reset(&rig_, &config_, &state_);
  init_.reset(&config_, bodies);
  gate_chi2_3_ = config_.gate_chi2 > 0.0 ? chi2_3_matching(config_.gate_chi2) : 0.0;
  std::vector<int> body_user(bodies);
  for (size_t b = 0; b < bodies; ++b) body_user[b] = state_.body[b].user;
  monitor_.reset(users, body_user, policy_->rigid_users(), config_.observability_tau, config_.unobservable_sigma);
  held_.reset(users, policy_->rigid_users());
  FilterContext c;
  c.config = &config_;
  c.policy = policy_;
  c.state = &state_;
  c.queue = &queue_;
  c.init = &init_;
  c.monitor = &monitor_;
  c.diag = &diag_;
  c.gate_chi2_3 = gate_chi2_3_;
  if (decoupled()) {
    filter_ = std::make_unique<DecoupledFilter>(c, slots);
  } else {
    filter_ = std::make_unique<AggregateFilter>(c);
  }
  return Status::ok();
}

int Tracker::body_index(uint32_t id) const {
  const int i = rig_.transceiver_index(id);
  return i < 0 ? -1 : state_.node[static_cast<size_t>(i)].body;
}

// ---- validation and queueing --------------------------------------------------------------------

Status Tracker::check_range(const RangeMeasurement& m) const {
  int a = -1, b = -1;
  return queue_.check_range(m, time_, &a, &b);
}

Status Tracker::push_range(const RangeMeasurement& m) { return queue_.push_range(m, time_); }

Status Tracker::check_fix(const PositionFix& f) const { return queue_.check_fix(f, time_); }

Status Tracker::push_fix(const PositionFix& f) { return queue_.push_fix(f, time_); }

Status Tracker::set_initial_state(uint32_t id, const Vec3& p, const Vec3& v, double p_sigma,
                                  double v_sigma) {
  const int i = rig_.transceiver_index(id);
  if (i < 0) return {COMOCAP_ERROR_UNKNOWN_ID, "no transceiver " + id_str(id)};
  const int b = state_.node[static_cast<size_t>(i)].body;
  if (b < 0) return {COMOCAP_ERROR_NOT_BODY_TRANSCEIVER, "transceiver " + id_str(id) + " is fixed in the environment"};
  if (!p.allFinite() || !v.allFinite() || !std::isfinite(p_sigma) || !std::isfinite(v_sigma)) {
    return {COMOCAP_ERROR_NOT_FINITE, "initial state of " + id_str(id) + " has a non-finite value"};
  }
  if (p_sigma > kMaxInitialSigma || v_sigma > kMaxInitialSigma) {
    return {COMOCAP_ERROR_SIGMA_INVALID, "initial sigmas must be at most 100"};
  }
  if (state_.initialised[static_cast<size_t>(b)]) {
    return {COMOCAP_ERROR_CALL_ORDER, "transceiver " + id_str(id) + " is already being tracked"};
  }
  init_body(b, p, v, p_sigma > 0.0 ? p_sigma : config_.initial_position_sigma,
            v_sigma > 0.0 ? v_sigma : config_.initial_velocity_sigma);
  return Status::ok();
}

void Tracker::init_body(int body, const Vec3& p, const Vec3& v, double p_sigma, double v_sigma) {
  const Eigen::Index o = 6 * body;
  state_.x.segment<3>(o) = p;
  state_.x.segment<3>(o + 3) = v;
  // The initialisation bookkeeping stays: a transceiver that loses its lock is put back by it.
  init_.started(body);
  state_.initialised[static_cast<size_t>(body)] = 1;
  filter_->start_body(body, p_sigma, v_sigma);
}

bool Tracker::try_initialise(int body, double t) {
  Vec3 p;
  double p_sigma = 0.0;
  if (!init_.multilaterate(state_, body, t, &p, &p_sigma)) return false;
  init_body(body, p, Vec3::Zero(), p_sigma, config_.initial_velocity_sigma);
  return true;
}

// ---- the filter ------------------------------------------------------------------------------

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
  diag_.refused_invalid = queue_.take_refused();

  // The aggregate structure's scalar updates take the ranges in time order; a decoupled step is
  // one batch, cut from the unsorted queue (measurement_queue.cpp).
  queue_.begin(!decoupled());
  // First advance: the clock starts at the earliest queued measurement (or t).
  if (!std::isfinite(time_)) time_ = queue_.earliest(t);

  StepSpan span;
  while (queue_.next_step(t, &span)) {
    // Measurements older than the tracker time (within the tolerance) are applied at its time.
    process_step(span, std::max(span.start, time_));
  }
  queue_.finish();
  predict_to(t);
  return Status::ok();
}

void Tracker::predict_to(double t) {
  const double dt = t - time_;
  if (!(dt > 0.0)) return;
  filter_->predict(dt);
  held_.grow(dt, config_.process_noise_q);
  time_ = t;
}

void Tracker::process_step(const StepSpan& span, double t) {
  predict_to(t);
  ++steps_;
  diag_.offered += (span.r_end - span.r_begin) + (span.f_end - span.f_begin);

  // Initialisation first: ranges from unknown transceivers (and from those whose lock is in
  // doubt) to known points feed multilateration; a fix starts its transceiver at once.
  init_.record_ranges(state_, queue_.ranges(), span.r_begin, span.r_end, t);
  const std::vector<QueuedFix>& fixes = queue_.fixes();
  for (size_t i = span.f_begin; i < span.f_end; ++i) {
    const QueuedFix& q = fixes[i];
    if (!state_.initialised[static_cast<size_t>(q.body)]) {
      const double ps = std::sqrt(q.f.covariance.diagonal().maxCoeff());
      init_body(q.body, q.f.position, Vec3::Zero(), ps, config_.initial_velocity_sigma);
    }
  }
  for (size_t b = 0; b < state_.body.size(); ++b) {
    if (!state_.initialised[b]) try_initialise(static_cast<int>(b), t);
  }

  held_.find(monitor_, state_, time_);
  filter_->step(span, t, steps_);
  // After the step: lost locks (initialisation.hpp).
  diag_.total_reacquired += init_.check_locks(state_, t, [this, t](int b) { return try_initialise(b, t); });
}

Eigen::MatrixXd Tracker::covariance() const { return filter_->covariance(); }

// ---- results ---------------------------------------------------------------------------------

bool Tracker::estimate(uint32_t id, TransceiverEstimate* out) const {
  const int i = rig_.transceiver_index(id);
  if (i < 0) return false;
  const TransceiverDesc& d = rig_.transceivers()[static_cast<size_t>(i)];
  out->id = id;
  out->user = d.user;
  const int b = state_.node[static_cast<size_t>(i)].body;
  if (b < 0) {
    out->initialised = true;
    out->position = d.position;
    out->velocity.setZero();
    out->covariance = Mat3::Identity() * (d.position_sigma * d.position_sigma);
    return true;
  }
  out->initialised = state_.initialised[static_cast<size_t>(b)] != 0;
  out->position = state_.x.segment<3>(6 * b);
  out->velocity = state_.x.segment<3>(6 * b + 3);
  out->covariance = filter_->position_covariance(b) + held_.position_covariance(state_, b);
  return true;
}

bool Tracker::relative(uint32_t a, uint32_t b, Vec3* offset, Mat3* covariance) const {
  TransceiverEstimate ea, eb;
  if (!estimate(a, &ea) || !estimate(b, &eb) || !ea.initialised || !eb.initialised) return false;
  *offset = eb.position - ea.position;
  Mat3 c = ea.covariance + eb.covariance;
  const int ba = body_index(a), bb = body_index(b);
  if (ba >= 0 && bb >= 0) {
    const Mat3 cross = filter_->position_cross_covariance(ba, bb);
    c -= cross + cross.transpose();
  }
  *covariance = 0.5 * (c + c.transpose());
  return true;
}

bool Tracker::locate(uint32_t id, double t, TransceiverEstimate* out) const {
  if (!estimate(id, out)) return false;
  const int b = body_index(id);
  const double dt = std::isfinite(time_) ? t - time_ : 0.0;
  if (b < 0 || !out->initialised || !(dt > 0.0)) return true;
  const Mat6 A = transceiver_transition(dt);
  const Mat6 P = A * filter_->state_cross_covariance(b, b) * A.transpose() +
                 transceiver_process_noise(config_.process_noise_q, dt);
  out->position += dt * out->velocity;
  const Mat3 c = P.block<3, 3>(0, 0) + held_.position_covariance(state_, b);
  out->covariance = 0.5 * (c + c.transpose());
  return true;
}

bool Tracker::locate_relative(uint32_t a, uint32_t b, double t, Vec3* offset, Mat3* covariance) const {
  TransceiverEstimate ea, eb;
  if (!locate(a, t, &ea) || !locate(b, t, &eb) || !ea.initialised || !eb.initialised) return false;
  *offset = eb.position - ea.position;
  Mat3 c = ea.covariance + eb.covariance;
  const int ba = body_index(a), bb = body_index(b);
  if (ba >= 0 && bb >= 0) {
    // The positions at t are A_p [p; v] with A_p = [I, dt I]; their cross-covariance follows.
    // (The process noise of two transceivers is independent: no cross term.)
    const double dt = std::isfinite(time_) && t > time_ ? t - time_ : 0.0;
    Eigen::Matrix<double, 3, 6> Ap;
    Ap << Mat3::Identity(), dt * Mat3::Identity();
    const Mat3 cross = Ap * filter_->state_cross_covariance(ba, bb) * Ap.transpose();
    c -= cross + cross.transpose();
  }
  *covariance = 0.5 * (c + c.transpose());
  return true;
}

UserStatus Tracker::user_status(uint32_t user_id) const {
  UserStatus s;
  const int u = rig_.user_index(user_id);
  if (u < 0) return s;
  std::vector<Vec3> centroids(state_.users(), Vec3::Zero());
  state_.user_centroids(&centroids);
  s = monitor_.status(u, std::isfinite(time_) ? time_ : 0.0, centroids, state_.initialised);
  s.user_id = user_id;
  return s;
}

}  // namespace comocap::filter
