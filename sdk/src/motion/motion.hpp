// Ground-truth motion for the simulator: per user, the positions of its transceivers (and, from a
// BVH, of its skeleton joints and bone capsules) on a common timeline, sampled at any time by
// linear interpolation. Built from a BVH pair (with the placement and the pair alignment) or from
// a CSV of named points.
#pragma once

#include <string>
#include <vector>

#include "core/status.hpp"
#include "core/types.hpp"
#include "motion/bvh.hpp"
#include "motion/placement.hpp"

namespace comocap::sim {

// A body part for the geometric occlusion model: the segment between two joints, with a radius.
struct Capsule {
  int joint_a = 0, joint_b = 0;
  double radius = 0.0;
};

struct MotionUser {
  std::string name;
  std::vector<std::string> points;       // transceiver names
  std::vector<Vec3> point_samples;       // samples x points
  std::vector<int> point_joint;          // per point: the joint it is attached to, -1 (CSV)
  std::vector<std::string> joint_names;  // empty for CSV input
  std::vector<Vec3> joint_samples;       // samples x joints
  std::vector<Capsule> capsules;
};

struct Alignment {
  bool applied = false;
  double shift_m = 0.0;             // how far B was moved along `axis` (m, signed)
  Vec3 axis = Vec3::UnitZ();        // horizontal unit vector from B towards A at the start
  double contact_m = 0.0;           // the closest wrist distance after the shift
  double closest_before_m = 0.0;    // ... and before it
  int closest_sample = -1;
};

class MotionSet {
 public:
  std::vector<double> times;  // s, increasing, times[0] = 0
  std::vector<MotionUser> users;
  Alignment alignment;
  std::string origin;  // the file(s) it was read from, for messages

  double duration() const { return times.empty() ? 0.0 : times.back(); }
  int point_index(int user, const std::string& name) const;  // -1 if absent
  // Interpolated position of one point / joint at time t (clamped to the timeline).
  Vec3 point_at(int user, int point, double t) const;
  Vec3 joint_at(int user, int joint, double t) const;
  // All points / joints of a user at t into a caller array of the right size. No allocation.
  void points_at(int user, double t, Vec3* out) const;
  void joints_at(int user, double t, Vec3* out) const;

  // Moves user `user` by `delta` (every sample).
  void translate(int user, const Vec3& delta);

 private:
  void bracket(double t, size_t* i0, double* w) const;
};

// Two BVH files (person A, B) sampled at their frames, frame 0 (the converter's T-pose) skipped,
// transceivers placed by `placement`. Errors name the file; a placement joint that a skeleton
// lacks is a PARSE error naming the placement's file and line.
Status motion_from_bvh_pair(const std::string& path_a, const std::string& path_b, double unit_m,
                            const Placement& placement, MotionSet* out);

// The pair alignment: shifts user 1 along the horizontal start direction from user 1 to user 0
// so that the closest distance between the two users' points `point` becomes contact_m. Where the
// point sits on a skeleton joint (BVH input), the joints' distance is used (the wrist itself, not
// the transceiver strapped on top of it). Walks from no shift towards the contact and stops at
// the first shift that reaches it; an error if the distance turns away before that.
Status align_pair(MotionSet* motion, const std::string& point, double contact_m);

// CSV: "time_s,user,transceiver,x,y,z" (metres, Y up; header line optional). Every user's every
// transceiver must have a sample at every time in the file. Errors name the file and line.
Status load_trajectory_csv(const std::string& path, MotionSet* out);
Status parse_trajectory_csv(const std::string& text, const std::string& origin, MotionSet* out);

}  // namespace comocap::sim
