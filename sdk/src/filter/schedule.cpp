#include "filter/schedule.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace comocap::filter {

namespace {

constexpr double kMinSigma = 1e-6, kMaxSigma = 10.0;  // m, as for a range measurement

std::string id_str(uint32_t id) { return std::to_string(id); }

// P <- P - (P u)(P u)^T / (u^T P u + noise): one scalar range's information along u.
void rank_one_update(Mat3* P, const Vec3& u, double noise) {
  const Vec3 k = (*P) * u;
  const double d = u.dot(k) + noise;
  if (!(d > 0.0)) return;
  *P -= (k * k.transpose()) / d;
  *P = 0.5 * (*P + P->transpose());
}

// An uninitialised transceiver's marginal is diagonal in an unknown frame: a range informs the
// least-known axis (exact for ranges along orthogonal directions), v <- v noise / (v + noise).
void unknown_axis_update(Mat3* P, double noise) {
  Eigen::Index axis = 0;
  P->diagonal().maxCoeff(&axis);
  const double v = (*P)(axis, axis);
  (*P)(axis, axis) = v * noise / (v + noise);
}
double unknown_variance(const Mat3& P) { return P.diagonal().maxCoeff(); }

}  // namespace

Scheduler::Scheduler(const Tracker& tracker) : tracker_(tracker) {}

Status Scheduler::create(const Tracker& tracker, std::unique_ptr<Scheduler>* out) {
  if (out == nullptr) return {COMOCAP_ERROR_INVALID_ARGUMENT, "scheduler output pointer is null"};
  std::unique_ptr<Scheduler> s(new Scheduler(tracker));
  const auto& ts = tracker.rig().transceivers();
  s->n_ = static_cast<int>(ts.size());
  const size_t n = ts.size();
  s->ids_.resize(n);
  s->room_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    s->ids_[i] = ts[i].id;
    s->room_[i] = ts[i].is_environment() ? 1 : 0;
  }
  s->known_.assign(n, 0);
  s->position_.assign(n, Vec3::Zero());
  s->p0_.assign(n, Mat3::Zero());
  s->p_.assign(n, Mat3::Zero());
  s->u_.assign(n * n, Vec3::UnitX());
  s->ratio_.assign(n * n, 0.0);
  s->candidates_.assign(n, 0);
  s->bound_.assign(n, 0.0);
  s->fresh_.assign(n, 0);
  s->seen_.assign(n, 0);
  *out = std::move(s);
  return Status::ok();
}

double Scheduler::resolved_sigma(const ScheduleRequest& r) const {
  return r.range_sigma == 0.0 ? tracker_.config().default_range_sigma : r.range_sigma;
}

Status Scheduler::check(const ScheduleRequest& r) const {
  if (r.slots == 0) return {COMOCAP_ERROR_INVALID_ARGUMENT, "schedule request: slots must be at least 1"};
  if (r.slots > kMaxSlots) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, "schedule request: " + std::to_string(r.slots) +
                                                " slots is more than the limit of " + std::to_string(kMaxSlots)};
  }
  if (r.model != GainModel::Sum && r.model != GainModel::Chain) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, "schedule request: unknown gain model " +
                                                std::to_string(static_cast<int>(r.model))};
  }
  if (!std::isfinite(r.range_sigma)) {
    return {COMOCAP_ERROR_NOT_FINITE, "schedule request: range sigma must be finite"};
  }
  const double sigma = resolved_sigma(r);
  if (!(sigma >= kMinSigma && sigma <= kMaxSigma)) {
    return {COMOCAP_ERROR_SIGMA_INVALID, "schedule request: range sigma " + std::to_string(sigma) +
                                             " m is outside [1e-6, 10] m (0 = the tracker's default)"};
  }
  if (r.candidate_count > 0 && r.candidates == nullptr) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, "schedule request: " + std::to_string(r.candidate_count) +
                                                " candidates but the candidate array is null"};
  }
  if (++generation_ == 0) {  // the stamps wrapped: start them again
    std::fill(seen_.begin(), seen_.end(), 0u);
    generation_ = 1;
  }
  for (size_t c = 0; c < r.candidate_count; ++c) {
    const uint32_t id = r.candidates[c];
    const int i = tracker_.rig().transceiver_index(id);
    if (i < 0) {
      return {COMOCAP_ERROR_UNKNOWN_ID, "schedule request: candidates[" + std::to_string(c) + "] names transceiver " +
                                            id_str(id) + ", which the rig does not have"};
    }
    if (seen_[static_cast<size_t>(i)] == generation_) {
      return {COMOCAP_ERROR_DUPLICATE_ID, "schedule request: candidates[" + std::to_string(c) + "] repeats transceiver " +
                                              id_str(id)};
    }
    seen_[static_cast<size_t>(i)] = generation_;
  }
  return Status::ok();
}

void Scheduler::snapshot() {
  const auto& ts = tracker_.rig().transceivers();
  const double unknown_var = kUnknownPositionSigma * kUnknownPositionSigma;
  for (int i = 0; i < n_; ++i) {
    const size_t k = static_cast<size_t>(i);
    TransceiverEstimate e;
    tracker_.estimate(ids_[k], &e);
    known_[k] = e.initialised ? 1 : 0;
    position_[k] = e.position;
    p0_[k] = e.initialised ? e.covariance : Mat3(Mat3::Identity() * unknown_var);
    p_[k] = p0_[k];
  }
  // relative() differs from P_a + P_b only by the cross-covariance of two body transceivers,
  // which the decoupled structure keeps within a user only; elsewhere the sum is what it returns.
  const bool cross_between_users = !tracker_.decoupled();
  for (int a = 0; a < n_; ++a) {
    const size_t ka = static_cast<size_t>(a);
    if (!known_[ka]) continue;
    for (int b = a + 1; b < n_; ++b) {
      const size_t kb = static_cast<size_t>(b), pair = ka * static_cast<size_t>(n_) + kb;
      if (!known_[kb] || (room_[ka] && room_[kb])) continue;
      const Vec3 d = position_[kb] - position_[ka];
      const double len = d.norm();
      const Vec3 u = len > 1e-9 ? Vec3(d / len) : Vec3::UnitX();  // co-located: any direction
      Mat3 sum = p0_[ka] + p0_[kb], c = sum;
      if (!room_[ka] && !room_[kb] && (cross_between_users || ts[ka].user == ts[kb].user)) {
        Vec3 offset;
        tracker_.relative(ids_[ka], ids_[kb], &offset, &c);
      }
      u_[pair] = u;
      const double s0 = std::max(0.0, u.dot(c * u)), m0 = u.dot(sum * u);
      ratio_[pair] = m0 > 0.0 ? s0 / m0 : 0.0;
    }
  }
}

double Scheduler::pair_variance(int a, int b, const Mat3& pa) const {
  const size_t ka = static_cast<size_t>(a), kb = static_cast<size_t>(b);
  if (room_[ka] && room_[kb]) return 0.0;  // room to room: nothing to learn
  if (!known_[ka] && !known_[kb]) return 0.0;
  if (!known_[ka]) return unknown_variance(pa) + p_[kb].trace() / 3.0;
  if (!known_[kb]) return unknown_variance(p_[kb]) + pa.trace() / 3.0;
  const size_t pair = a < b ? ka * static_cast<size_t>(n_) + kb : kb * static_cast<size_t>(n_) + ka;
  const Vec3& u = u_[pair];
  return ratio_[pair] * u.dot((pa + p_[kb]) * u);
}

double Scheduler::gain_of(int t, double r, GainModel model) const {
  const size_t kt = static_cast<size_t>(t), n = static_cast<size_t>(n_);
  const bool chain = model == GainModel::Chain && !room_[kt];
  Mat3 pt = p_[kt];  // the transmitter's marginal, folded receiver by receiver in the chain model
  // The sum of 0.5 log(1 + s/R) as 0.5 log of products: one log per block instead of one per
  // receiver. A block is closed before it could overflow (each factor is capped at 1e100).
  double g = 0.0, product = 1.0;
  const double inv_r = 1.0 / r;
  auto add = [&](double s) {
    if (product > 1e200) {
      g += std::log(product);
      product = 1.0;
    }
    product *= 1.0 + std::min(s * inv_r, 1e100);
  };
  for (size_t j = 0; j < n; ++j) {
    if (j == kt) continue;
    if (!known_[kt] || !known_[j]) {
      const double s = pair_variance(t, static_cast<int>(j), pt);
      if (!(s > 0.0)) continue;
      add(s);
      if (chain && !known_[kt]) unknown_axis_update(&pt, r + p_[j].trace() / 3.0);
      continue;
    }
    if (room_[kt] && room_[j]) continue;
    const size_t pair = kt < j ? kt * n + j : j * n + kt;
    const double ratio = ratio_[pair];
    if (!(ratio > 0.0)) continue;
    const Vec3& u = u_[pair];
    const Vec3 k = pt * u;
    const double qt = u.dot(k), qj = u.dot(p_[j] * u);
    add(ratio * (qt + qj));
    if (chain) pt.noalias() -= (k * (1.0 / (qt + qj + r))) * k.transpose();
  }
  g += std::log(product);
  return 0.5 * g;
}

void Scheduler::fold(int t, double r) {
  const size_t kt = static_cast<size_t>(t);
  const Mat3 pt_before = p_[kt];
  for (int j = 0; j < n_; ++j) {
    const size_t kj = static_cast<size_t>(j);
    if (j == t || (room_[kt] && room_[kj]) || (!known_[kt] && !known_[kj])) continue;
    if (!known_[kt]) {  // unknown transmitter, known receiver: only the transmitter learns
      if (!room_[kt]) unknown_axis_update(&p_[kt], r + p_[kj].trace() / 3.0);
      continue;
    }
    if (!known_[kj]) {
      if (!room_[kj]) unknown_axis_update(&p_[kj], r + pt_before.trace() / 3.0);
      continue;
    }
    const size_t pair = t < j ? kt * static_cast<size_t>(n_) + kj : kj * static_cast<size_t>(n_) + kt;
    const Vec3& u = u_[pair];
    const double receiver_var = u.dot(p_[kj] * u);
    if (!room_[kj]) rank_one_update(&p_[kj], u, r + u.dot(pt_before * u));
    if (!room_[kt]) rank_one_update(&p_[kt], u, r + receiver_var);
  }
}

bool Scheduler::firing_gain(uint32_t transmitter, double range_sigma, GainModel model, double* gain) {
  const int t = tracker_.rig().transceiver_index(transmitter);
  if (t < 0 || gain == nullptr) return false;
  snapshot();
  *gain = gain_of(t, range_sigma * range_sigma, model);
  return true;
}

Status Scheduler::choose(const ScheduleRequest& request, ScheduledFiring* out, size_t capacity) {
  return plan(request, capacity, out != nullptr, out, nullptr, nullptr);
}

Status Scheduler::choose(const ScheduleRequest& request, uint32_t* ids, double* gains, size_t capacity) {
  return plan(request, capacity, ids != nullptr, nullptr, ids, gains);
}

Status Scheduler::plan(const ScheduleRequest& request, size_t capacity, bool has_output, ScheduledFiring* firings,
                       uint32_t* ids, double* gains) {
  COMOCAP_RETURN_IF_ERROR(check(request));
  if (!has_output || capacity < request.slots) {
    return {COMOCAP_ERROR_SIZE_INSUFFICIENT, "schedule request: " + std::to_string(request.slots) +
                                                 " slots need an output of that many entries, got " +
                                                 std::to_string(has_output ? capacity : 0)};
  }
  const double sigma = resolved_sigma(request), r = sigma * sigma;
  size_t count = 0;
  if (request.candidate_count == 0) {
    for (int i = 0; i < n_; ++i) candidates_[count++] = i;
  } else {
    for (size_t c = 0; c < request.candidate_count; ++c)
      candidates_[count++] = tracker_.rig().transceiver_index(request.candidates[c]);
  }
  snapshot();
  for (size_t c = 0; c < count; ++c) {
    bound_[c] = gain_of(candidates_[c], r, request.model);
    fresh_[c] = 1;
  }
  // Lazy greedy: gains never rise under the fold, so a stale bound is an upper bound. A fresh
  // candidate is taken when its gain is within kLazyTolerance of every other bound, which stops
  // the cascade of re-evaluations among near-equal candidates at a stated, small loss.
  for (uint32_t slot = 0; slot < request.slots; ++slot) {
    size_t best = 0;
    for (;;) {
      best = 0;
      double runner_up = -1.0;
      for (size_t c = 1; c < count; ++c) {
        if (bound_[c] > bound_[best]) {
          runner_up = bound_[best];
          best = c;
        } else {
          runner_up = std::max(runner_up, bound_[c]);
        }
      }
      if (fresh_[best]) break;
      bound_[best] = gain_of(candidates_[best], r, request.model);
      fresh_[best] = 1;
      if (bound_[best] >= (1.0 - kLazyTolerance) * runner_up) break;
    }
    const int t = candidates_[best];
    if (firings) firings[slot] = {ids_[static_cast<size_t>(t)], bound_[best]};
    if (ids) ids[slot] = ids_[static_cast<size_t>(t)];
    if (gains) gains[slot] = bound_[best];
    fold(t, r);
    for (size_t c = 0; c < count; ++c) fresh_[c] = 0;
  }
  return Status::ok();
}

}  // namespace comocap::filter
