#include "filter/observability.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

#include "comocap/comocap.h"

namespace comocap::filter {

namespace {
// Health (COMOCAP_STATUS_DIVERGING): per user, exponentially weighted means over its innovations,
// with a memory of about 1 / kHealthForgetting measurements. A consistent filter's NIS averages 1
// (1 dof); each NIS is clamped at kHealthNisClamp so one wild range cannot dominate the mean. The
// user is reported diverging when the mean NIS of its accepted ranges exceeds kDivergingNis or
// the share of its ranges the gate refuses exceeds kDivergingGatedShare.
constexpr double kHealthForgetting = 1.0 / 200.0;
constexpr double kHealthNisClamp = 100.0;
constexpr double kDivergingNis = 5.0;
constexpr double kDivergingGatedShare = 0.5;
// A weak mode of a group counts as a rotation when its rotation part (unit-norm mode vectors) has
// a singular value above this, else as a translation.
constexpr double kRotationPartMin = 0.05;
// Users stay linked (one group) for this many time constants tau after their last inter-user
// range: by then the information of that link has decayed to e^-3 (5 %) of what it was.
constexpr double kLinkMemoryTaus = 3.0;

Mat3 skew(const Vec3& v) {
  Mat3 s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}
}  // namespace

void ObservabilityMonitor::reset(size_t users, const std::vector<int>& body_user, bool rigid_users,
                                 double tau_s, double threshold_m) {
  users_ = users;
  body_user_ = body_user;
  rigid_ = rigid_users;
  tau_ = tau_s;
  threshold_ = threshold_m;
  user_info_.assign(users, Decayed6());
  body_info_.assign(body_user.size(), Decayed3());
  link_time_.assign(users * users, -std::numeric_limits<double>::infinity());
  nis_avg_.assign(users, 1.0);
  gated_avg_.assign(users, 0.0);
  health_t_.assign(users, 0.0);
  group_scratch_.assign(users, 0);
}

double ObservabilityMonitor::decay(double from, double to) const {
  if (!(to > from)) return 1.0;
  return std::exp(-(to - from) / tau_);
}

double ObservabilityMonitor::decay_single(double from, double to) const {
  if (!(to > from)) return 1.0;
  return std::exp(-(to - from) / kSingleTau);
}

void ObservabilityMonitor::add_anchor_range(double t, int body, const Vec3& p, const Vec3& u,
                                            double variance) {
  Eigen::Matrix<double, 6, 1> j;
  j << u, p.cross(u);
  Decayed6& d = user_info_[static_cast<size_t>(body_user_[static_cast<size_t>(body)])];
  d.info *= decay(d.t, t);
  d.t = std::max(d.t, t);
  d.info.noalias() += (j * j.transpose()) / variance;
  Decayed3& b = body_info_[static_cast<size_t>(body)];
  b.info *= decay_single(b.t, t);
  b.t = std::max(b.t, t);
  b.info.noalias() += (u * u.transpose()) / variance;
}

void ObservabilityMonitor::add_fix(double t, int body, const Vec3& p, const Mat3& information) {
  Eigen::Matrix<double, 3, 6> j;
  j << Mat3::Identity(), -skew(p);
  Decayed6& d = user_info_[static_cast<size_t>(body_user_[static_cast<size_t>(body)])];
  d.info *= decay(d.t, t);
  d.t = std::max(d.t, t);
  d.info.noalias() += j.transpose() * information * j;
  Decayed3& b = body_info_[static_cast<size_t>(body)];
  b.info *= decay_single(b.t, t);
  b.t = std::max(b.t, t);
  b.info += information;
}

void ObservabilityMonitor::add_link(double t, int user_a, int user_b) {
  // Row user_a only: the decoupled step calls this from user_a's worker (status() reads both).
  double& last = link_time_[static_cast<size_t>(user_a) * users_ + static_cast<size_t>(user_b)];
  last = std::max(last, t);
}

void ObservabilityMonitor::add_innovation(double t, int user, double nis, bool gated) {
  const size_t u = static_cast<size_t>(user);
  const double alpha = kHealthForgetting;
  (void)t;
  nis_avg_[u] += alpha * ((gated ? 0.0 : std::min(nis, kHealthNisClamp)) - nis_avg_[u]) * (gated ? 0.0 : 1.0);
  gated_avg_[u] += alpha * ((gated ? 1.0 : 0.0) - gated_avg_[u]);
}

UserStatus ObservabilityMonitor::status(int user, double now, const std::vector<Vec3>& centroids,
                                        const std::vector<unsigned char>& initialised) const {
  UserStatus s;
  const size_t u = static_cast<size_t>(user);
  s.nis_mean = nis_avg_[u];
  for (size_t b = 0; b < body_user_.size(); ++b) {
    if (body_user_[b] == user && !initialised[b]) s.flags |= COMOCAP_STATUS_NOT_INITIALISED;
  }
  if (nis_avg_[u] > kDivergingNis || gated_avg_[u] > kDivergingGatedShare) s.flags |= COMOCAP_STATUS_DIVERGING;

  if (!rigid_) {
    // Each transceiver on its own: the weakest 3-D direction over the user's transceivers.
    double worst = 0.0;
    for (size_t b = 0; b < body_user_.size(); ++b) {
      if (body_user_[b] != user) continue;
      const Mat3 info = body_info_[b].info * decay_single(body_info_[b].t, now);
      Eigen::SelfAdjointEigenSolver<Mat3> es(info, Eigen::EigenvaluesOnly);
      const double lmin = std::max(es.eigenvalues()(0), 0.0);
      const double sigma = lmin > 0.0 ? 1.0 / std::sqrt(lmin) : std::numeric_limits<double>::infinity();
      worst = std::max(worst, sigma);
    }
    s.weakest_sigma = worst;
    if (worst > threshold_) s.flags |= COMOCAP_STATUS_TRANSLATION_UNOBSERVABLE;
    return s;
  }

  // The group: users linked to this one by inter-user ranges within the last few time constants.
  std::vector<unsigned char> in_group(users_, 0);
  mark_group(u, now, in_group.data());
  Mat6d info_c;
  Vec3 centre;
  group_information(in_group.data(), now, centroids, &info_c, &centre);
  Eigen::SelfAdjointEigenSolver<Mat6d> es;
  const int k = weak_directions(info_c, &es);
  const double lmin = std::max(es.eigenvalues()(0), 0.0);
  s.weakest_sigma = lmin > 0.0 ? 1.0 / std::sqrt(lmin) : std::numeric_limits<double>::infinity();
  if (k > 0) {
    // The weak modes N (columns); rotation is unobservable when some weak mode turns the group
    // (its rotation rows are not zero), translation when a pure translation lies in span(N).
    const Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 6> N = es.eigenvectors().leftCols(k);
    const Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 6> Nr = N.bottomRows<3>();
    Eigen::JacobiSVD<Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 6>> svd(Nr, Eigen::ComputeFullU);
    const auto sv = svd.singularValues();
    int rot_rank = 0;
    for (Eigen::Index i = 0; i < sv.size(); ++i) rot_rank += sv(i) > kRotationPartMin ? 1 : 0;
    if (rot_rank > 0) {
      s.flags |= COMOCAP_STATUS_ROTATION_UNOBSERVABLE;
      s.axis = svd.matrixU().col(0);
    }
    if (k > rot_rank) s.flags |= COMOCAP_STATUS_TRANSLATION_UNOBSERVABLE;
  }
  return s;
}

void ObservabilityMonitor::mark_group(size_t user, double now, unsigned char* in_group) const {
  in_group[user] = 1;
  bool grew = true;
  while (grew) {
    grew = false;
    for (size_t a = 0; a < users_; ++a) {
      if (!in_group[a]) continue;
      for (size_t b = 0; b < users_; ++b) {
        if (!in_group[b] && now - std::max(link_time_[a * users_ + b], link_time_[b * users_ + a]) < kLinkMemoryTaus * tau_) {
          in_group[b] = 1;
          grew = true;
        }
      }
    }
  }
}

void ObservabilityMonitor::group_information(const unsigned char* in_group, double now,
                                             const std::vector<Vec3>& centroids, Mat6d* info_c,
                                             Vec3* centre) const {
  Mat6d info = Mat6d::Zero();
  Vec3 c = Vec3::Zero();
  int members = 0;
  for (size_t a = 0; a < users_; ++a) {
    if (!in_group[a]) continue;
    info += user_info_[a].info * decay(user_info_[a].t, now);
    c += centroids[a];
    ++members;
  }
  c /= std::max(members, 1);
  // Express the twist about the group's centre: [dt; dw] (origin) = T [dt'; dw'] (centre).
  Mat6d T = Mat6d::Identity();
  T.block<3, 3>(0, 3) = skew(c);
  *info_c = T.transpose() * info * T;
  *centre = c;
}

int ObservabilityMonitor::weak_directions(const Mat6d& info_c, Eigen::SelfAdjointEigenSolver<Mat6d>* es) const {
  es->compute(info_c);
  const double lmin = std::max(es->eigenvalues()(0), 0.0);
  const double weakest = lmin > 0.0 ? 1.0 / std::sqrt(lmin) : std::numeric_limits<double>::infinity();
  if (!(weakest > threshold_)) return 0;
  const double limit = 1.0 / (threshold_ * threshold_);
  int k = 0;
  while (k < 6 && es->eigenvalues()(k) < limit) ++k;
  return k;
}

void ObservabilityMonitor::weak_modes(double now, const std::vector<Vec3>& centroids, std::vector<WeakModes>* out) {
  for (size_t u = 0; u < users_; ++u) (*out)[u] = WeakModes();
  if (!rigid_) return;
  unsigned char* in_group = group_scratch_.data();
  int groups = 0;
  for (size_t u = 0; u < users_; ++u) {
    if ((*out)[u].group >= 0) continue;
    std::fill(group_scratch_.begin(), group_scratch_.end(), 0);
    mark_group(u, now, in_group);
    Mat6d info_c;
    Vec3 centre;
    group_information(in_group, now, centroids, &info_c, &centre);
    Eigen::SelfAdjointEigenSolver<Mat6d> es;
    const int k = weak_directions(info_c, &es);
    for (size_t v = 0; v < users_; ++v) {
      if (!in_group[v]) continue;
      WeakModes& w = (*out)[v];
      w.group = groups;
      w.count = k;
      w.centre = centre;
      w.basis.leftCols(k) = es.eigenvectors().leftCols(k);
    }
    ++groups;
  }
}

}  // namespace comocap::filter
