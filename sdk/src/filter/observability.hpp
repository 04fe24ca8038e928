// Observability and health monitor.
//
// Ranges between body transceivers (intra- and inter-user) do not change when the whole group
// moves rigidly, so only environment ranges and position fixes tie the group to the room. The
// monitor keeps, with exponential forgetting, the Fisher information those anchoring measurements
// give about a rigid motion (translation t, rotation w about the room origin) of each user:
//   range from p to a fixed e:  d r = u . dt + ((p x u) . dw),   u = (p - e) / |p - e|
//   position fix of p:          d p = dt - [p]x dw
// Users linked by inter-user ranges move as one group, so their information is summed. A mode
// whose standard deviation exceeds a threshold is reported as unobservable. For env-only, which
// does not tie transceivers to each other, each transceiver is its own group (3-D information).
// A plain EKF gives no such warning: its covariance, linearised about a wrong estimate, stays
// small in exactly these directions.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <vector>

#include "core/types.hpp"

namespace comocap::filter {

using Mat6d = Eigen::Matrix<double, 6, 6>;

// The weak rigid modes of a group of users (see status()): twists [dt; dw] about a centre, each
// column a direction in which the anchoring measurements give less than the threshold. A body
// transceiver at p moving with v moves along a twist by dp = dt + dw x (p - centre), dv = dw x v.
struct WeakModes {
  int group = -1;                 // users with the same group label are linked
  int count = 0;                  // 0: the group's rigid motion is observable
  Vec3 centre = Vec3::Zero();
  Eigen::Matrix<double, 6, 6> basis = Eigen::Matrix<double, 6, 6>::Zero();  // columns [0, count)
};

struct UserStatus {
  uint32_t user_id = 0;
  uint32_t flags = 0;           // COMOCAP_STATUS_*
  Vec3 axis = Vec3::Zero();     // worst rotation axis when rotation is unobservable
  double weakest_sigma = 0.0;   // m (rotation at 1 m lever)
  double nis_mean = 0.0;
};

class ObservabilityMonitor {
 public:
  // rigid_users: users are held rigid by intra ranges (all methods but env-only).
  void reset(size_t users, const std::vector<int>& body_user, bool rigid_users, double tau_s,
             double threshold_m);
  void add_anchor_range(double t, int body, const Vec3& p, const Vec3& u, double variance);
  void add_fix(double t, int body, const Vec3& p, const Mat3& information);
  void add_link(double t, int user_a, int user_b);
  void add_innovation(double t, int user, double nis, bool gated);
  // centroids: per user, the centre of its estimated transceivers; initialised: per body.
  UserStatus status(int user, double now, const std::vector<Vec3>& centroids,
                    const std::vector<unsigned char>& initialised) const;
  // Every user's group and the group's weak modes, as status() finds them (rigid users only;
  // otherwise every count is 0). out has one entry per user. No allocation: the scratch is sized
  // by reset().
  void weak_modes(double now, const std::vector<Vec3>& centroids, std::vector<WeakModes>* out);

 private:
  struct Decayed6 {
    Mat6d info = Mat6d::Zero();
    double t = 0.0;
  };
  struct Decayed3 {
    Mat3 info = Mat3::Zero();
    double t = 0.0;
  };
  double decay(double from, double to) const;
  // Marks the users linked to `user` (directly or through others) within 3 tau of now.
  void mark_group(size_t user, double now, unsigned char* in_group) const;
  // The group's anchoring information about a twist about its centre (mean of the centroids).
  void group_information(const unsigned char* in_group, double now, const std::vector<Vec3>& centroids,
                         Mat6d* info_c, Vec3* centre) const;
  // The eigenvectors of info_c weaker than the threshold, and their count.
  int weak_directions(const Mat6d& info_c, Eigen::SelfAdjointEigenSolver<Mat6d>* es) const;
  double decay_single(double from, double to) const;
  // A lone transceiver's information forgets within 0.1 s: the geometry it would gain from its own
  // motion is not to be trusted, since under the PV model with a human-motion q its position
  // diffuses by sqrt(q T^3 / 3), centimetres, over that time. A rigid group's null modes (rotation
  // about the anchors) are exact at every instant, so its information may be kept longer (tau).
  static constexpr double kSingleTau = 0.1;

  bool rigid_ = true;
  double tau_ = 1.0, threshold_ = 0.05;
  std::vector<int> body_user_;
  std::vector<Decayed6> user_info_;
  std::vector<Decayed3> body_info_;
  std::vector<double> link_time_;  // [users x users], -inf = never
  std::vector<double> nis_avg_, gated_avg_, health_t_;
  std::vector<unsigned char> group_scratch_;  // weak_modes(): [users]
  size_t users_ = 0;
};

}  // namespace comocap::filter
