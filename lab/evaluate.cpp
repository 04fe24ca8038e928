#include "lab/evaluate.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>

namespace comocap::sim {

double rigid_fit_rms(const std::vector<Vec3>& est, const std::vector<Vec3>& truth) {
  const Eigen::Index n = static_cast<Eigen::Index>(est.size());
  if (n == 0) return 0.0;
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    src.col(i) = est[static_cast<size_t>(i)];
    dst.col(i) = truth[static_cast<size_t>(i)];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(src, dst, false);
  const Eigen::Matrix3Xd fitted = (T.topLeftCorner<3, 3>() * src).colwise() + T.topRightCorner<3, 1>();
  return std::sqrt((fitted - dst).colwise().squaredNorm().sum() / static_cast<double>(n));
}

Status evaluate(Scenario* scenario, const EvalSetup& setup, EvalResult* out) {
  using Clock = std::chrono::steady_clock;
  scenario->reset();
  std::unique_ptr<filter::Tracker> tracker;
  COMOCAP_RETURN_IF_ERROR(filter::Tracker::create(scenario->rig(), setup.config, &tracker));
  const auto& ids = scenario->body_ids();
  const size_t nb = ids.size();
  const size_t users = scenario->motion().users.size();
  if (setup.start_from_truth) {
    const double dt = 1.0 / scenario->options().rate_hz;
    std::vector<Vec3> p0(nb), p1(nb);
    scenario->truth_at(0.0, p0.data());
    scenario->truth_at(dt, p1.data());
    for (size_t i = 0; i < nb; ++i) {
      COMOCAP_RETURN_IF_ERROR(tracker->set_initial_state(ids[i], p0[i], (p1[i] - p0[i]) / dt, 0.0, 0.0));
    }
  }
  int wa = -1, wb = -1;
  if (users >= 2) {
    const int pa = scenario->motion().point_index(0, setup.wrist_point);
    const int pb = scenario->motion().point_index(1, setup.wrist_point);
    if (pa < 0 || pb < 0) {
      return {COMOCAP_ERROR_INVALID_ARGUMENT,
              "--wrists: no transceiver named \"" + setup.wrist_point + "\" on both of the first two users"};
    }
    wa = scenario->body_slot(0, pa);
    wb = scenario->body_slot(1, pb);
  }
  EvalResult r;
  std::vector<Vec3> est(nb), truth_scored, est_scored;
  truth_scored.reserve(nb);
  est_scored.reserve(nb);
  double sq = 0, shape_sq = 0, wrist_sq = 0, rel_sq = 0, nees = 0;
  long n = 0, shape_n = 0, wrist_n = 0, nees_n = 0, cycles = 0, flagged = 0, scored_frames = 0;
  double used = 0;
  double seconds = 0;
  while (scenario->step()) {
    const double t = scenario->time();
    const auto t0 = Clock::now();
    for (const auto& m : scenario->ranges()) COMOCAP_RETURN_IF_ERROR(tracker->push_range(m));
    for (const auto& f : scenario->fixes()) COMOCAP_RETURN_IF_ERROR(tracker->push_fix(f));
    COMOCAP_RETURN_IF_ERROR(tracker->advance(t));
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    used += static_cast<double>(tracker->diagnostics().used);
    ++cycles;
    const auto& truth = scenario->truth();
    bool all = true;
    double frame_sq = 0;
    truth_scored.clear();
    est_scored.clear();
    const bool score = t >= setup.settle_s - 1e-9;
    const size_t nees_row = r.series.nees.size();
    if (setup.keep_nees) r.series.nees.resize(nees_row + nb, NAN);
    for (size_t i = 0; i < nb; ++i) {
      filter::TransceiverEstimate e;
      tracker->estimate(ids[i], &e);
      if (!e.initialised) {
        all = false;
        if (score) ++r.unscored;
        continue;
      }
      est[i] = e.position;
      const Vec3 err = e.position - truth[i];
      frame_sq += err.squaredNorm();
      truth_scored.push_back(truth[i]);
      est_scored.push_back(e.position);
      if (!score && !setup.keep_nees) continue;
      Eigen::LLT<Mat3> llt(e.covariance);
      const double e_nees = llt.info() == Eigen::Success ? err.dot(llt.solve(err)) : NAN;
      if (setup.keep_nees) r.series.nees[nees_row + i] = e_nees;
      if (!score) continue;
      sq += err.squaredNorm();
      ++n;
      if (std::isfinite(e_nees)) {
        nees += e_nees;
        ++nees_n;
      }
      if (static_cast<int>(i) == wa || static_cast<int>(i) == wb) {
        wrist_sq += err.squaredNorm();
        ++wrist_n;
      }
    }
    const double shape = truth_scored.size() >= 3 ? rigid_fit_rms(est_scored, truth_scored) : NAN;
    double rel_err = NAN, dist = NAN, wt = NAN, we = NAN;
    if (wa >= 0) {
      const Vec3 true_rel = truth[static_cast<size_t>(wb)] - truth[static_cast<size_t>(wa)];
      dist = true_rel.norm();
      wt = truth[static_cast<size_t>(wa)].dot(setup.axis);
      Vec3 off;
      Mat3 cov;
      if (tracker->relative(ids[static_cast<size_t>(wa)], ids[static_cast<size_t>(wb)], &off, &cov)) {
        rel_err = (off - true_rel).norm();
        we = est[static_cast<size_t>(wa)].dot(setup.axis);
      }
    }
    bool any_flag = false;
    for (const auto& u : scenario->rig().users()) {
      const filter::UserStatus st = tracker->user_status(u.id);
      any_flag = any_flag || (st.flags & (COMOCAP_STATUS_TRANSLATION_UNOBSERVABLE |
                                          COMOCAP_STATUS_ROTATION_UNOBSERVABLE)) != 0;
    }
    if (score) {
      ++scored_frames;
      if (std::isfinite(shape) && all) {
        shape_sq += shape * shape;
        ++shape_n;
      }
      if (std::isfinite(rel_err) && dist < setup.near_m) {
        rel_sq += rel_err * rel_err;
        ++r.near_frames;
      }
      flagged += any_flag ? 1 : 0;
    }
    r.series.flagged.push_back(any_flag ? 1 : 0);
    r.series.t.push_back(t);
    r.series.wrist_true.push_back(wt);
    r.series.wrist_est.push_back(we);
    r.series.err_mm.push_back(truth_scored.empty() ? NAN : 1000.0 * std::sqrt(frame_sq / truth_scored.size()));
    r.series.shape_mm.push_back(1000.0 * shape);
    r.series.rel_err_mm.push_back(1000.0 * rel_err);
    r.series.wrist_dist_m.push_back(dist);
  }
  r.rms_mm = n ? 1000.0 * std::sqrt(sq / n) : NAN;
  r.shape_rms_mm = shape_n ? 1000.0 * std::sqrt(shape_sq / shape_n) : NAN;
  r.wrist_rms_mm = wrist_n ? 1000.0 * std::sqrt(wrist_sq / wrist_n) : NAN;
  r.rel_wrist_rms_mm_near = r.near_frames ? 1000.0 * std::sqrt(rel_sq / r.near_frames) : NAN;
  r.nees_mean = nees_n ? nees / nees_n : NAN;
  r.measurements_per_cycle = cycles ? used / cycles : 0.0;
  r.flagged_fraction = scored_frames ? static_cast<double>(flagged) / scored_frames : 0.0;
  r.seconds = seconds;
  *out = std::move(r);
  return Status::ok();
}

}  // namespace comocap::sim
