#include "motion/motion.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>

#include "core/limits.hpp"
#include "motion/text_file.hpp"

namespace comocap::sim {

// ---- sampling ------------------------------------------------------------------------------

void MotionSet::bracket(double t, size_t* i0, double* w) const {
  if (times.size() < 2 || t <= times.front()) {
    *i0 = 0;
    *w = 0.0;
    return;
  }
  if (t >= times.back()) {
    *i0 = times.size() - 2;
    *w = 1.0;
    return;
  }
  const auto it = std::upper_bound(times.begin(), times.end(), t);
  const size_t i1 = static_cast<size_t>(it - times.begin());
  *i0 = i1 - 1;
  *w = (t - times[*i0]) / (times[i1] - times[*i0]);
}

int MotionSet::point_index(int user, const std::string& name) const {
  const auto& pts = users[static_cast<size_t>(user)].points;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (pts[i] == name) return static_cast<int>(i);
  }
  return -1;
}

namespace {
Vec3 lerp_sample(const std::vector<Vec3>& samples, size_t width, size_t i0, double w, size_t k,
                 size_t n_times) {
  const Vec3& a = samples[i0 * width + k];
  if (w == 0.0 || n_times < 2) return a;
  return (1.0 - w) * a + w * samples[(i0 + 1) * width + k];
}
}  // namespace

Vec3 MotionSet::point_at(int user, int point, double t) const {
  size_t i0;
  double w;
  bracket(t, &i0, &w);
  const MotionUser& u = users[static_cast<size_t>(user)];
  return lerp_sample(u.point_samples, u.points.size(), i0, w, static_cast<size_t>(point), times.size());
}

Vec3 MotionSet::joint_at(int user, int joint, double t) const {
  size_t i0;
  double w;
  bracket(t, &i0, &w);
  const MotionUser& u = users[static_cast<size_t>(user)];
  return lerp_sample(u.joint_samples, u.joint_names.size(), i0, w, static_cast<size_t>(joint), times.size());
}

void MotionSet::points_at(int user, double t, Vec3* out) const {
  size_t i0;
  double w;
  bracket(t, &i0, &w);
  const MotionUser& u = users[static_cast<size_t>(user)];
  for (size_t k = 0; k < u.points.size(); ++k) {
    out[k] = lerp_sample(u.point_samples, u.points.size(), i0, w, k, times.size());
  }
}

void MotionSet::joints_at(int user, double t, Vec3* out) const {
  size_t i0;
  double w;
  bracket(t, &i0, &w);
  const MotionUser& u = users[static_cast<size_t>(user)];
  for (size_t k = 0; k < u.joint_names.size(); ++k) {
    out[k] = lerp_sample(u.joint_samples, u.joint_names.size(), i0, w, k, times.size());
  }
}

void MotionSet::translate(int user, const Vec3& delta) {
  MotionUser& u = users[static_cast<size_t>(user)];
  for (auto& p : u.point_samples) p += delta;
  for (auto& p : u.joint_samples) p += delta;
}

// ---- BVH pair ------------------------------------------------------------------------------

namespace {

// Bone capsules of the CMU skeleton (radius in metres). Missing joints are skipped.
struct CapsuleSpec {
  const char* a;
  const char* b;
  double radius;
};
constexpr CapsuleSpec kCapsules[] = {
    {"Hips", "Spine1", 0.11},          {"Spine1", "Neck1", 0.07},
    {"Neck1", "Head", 0.05},           {"Head", "Head_end", 0.095},
    {"Spine1", "LeftArm", 0.06},       {"Spine1", "RightArm", 0.06},
    {"LeftArm", "LeftForeArm", 0.05},  {"RightArm", "RightForeArm", 0.05},
    {"LeftForeArm", "LeftHand", 0.04}, {"RightForeArm", "RightHand", 0.04},
    {"LeftUpLeg", "LeftLeg", 0.075},   {"RightUpLeg", "RightLeg", 0.075},
    {"LeftLeg", "LeftFoot", 0.055},    {"RightLeg", "RightFoot", 0.055},
    {"LeftFoot", "LeftToeBase", 0.04}, {"RightFoot", "RightToeBase", 0.04},
};

Status user_from_clip(const BvhClip& clip, const std::string& path, const Placement& placement,
                      int samples, MotionUser* out) {
  MotionUser u;
  std::vector<int> site_joint;
  for (const auto& s : placement.sites) {
    const int j = clip.joint_index(s.joint);
    if (j < 0) {
      const int line = placement.line_of("\"" + s.joint + "\"");
      return {COMOCAP_ERROR_PARSE, placement.origin + (line > 0 ? ":" + std::to_string(line) : std::string()) +
                                       ": site \"" + s.name + "\" names joint \"" + s.joint + "\", which " +
                                       path + " does not have"};
    }
    site_joint.push_back(j);
    u.points.push_back(s.name);
    u.point_joint.push_back(j);
  }
  for (const auto& j : clip.joints) u.joint_names.push_back(j.name);
  for (const auto& c : kCapsules) {
    const int a = clip.joint_index(c.a), b = clip.joint_index(c.b);
    if (a >= 0 && b >= 0) u.capsules.push_back({a, b, c.radius});
  }
  const size_t np = u.points.size(), nj = u.joint_names.size();
  u.point_samples.resize(static_cast<size_t>(samples) * np);
  u.joint_samples.resize(static_cast<size_t>(samples) * nj);
  std::vector<Eigen::Isometry3d> world;
  for (int s = 0; s < samples; ++s) {
    clip.world_transforms(s + 1, &world);  // frame 0 is the converter's T-pose
    for (size_t j = 0; j < nj; ++j) u.joint_samples[static_cast<size_t>(s) * nj + j] = world[j].translation();
    for (size_t k = 0; k < np; ++k) {
      u.point_samples[static_cast<size_t>(s) * np + k] =
          world[static_cast<size_t>(site_joint[k])] * placement.sites[k].offset;
    }
  }
  *out = std::move(u);
  return Status::ok();
}

}  // namespace

Status motion_from_bvh_pair(const std::string& path_a, const std::string& path_b, double unit_m,
                            const Placement& placement, MotionSet* out) {
  BvhClip a, b;
  COMOCAP_RETURN_IF_ERROR(load_bvh(path_a, unit_m, &a));
  COMOCAP_RETURN_IF_ERROR(load_bvh(path_b, unit_m, &b));
  if (std::fabs(a.frame_time - b.frame_time) > 1e-6) {
    return {COMOCAP_ERROR_PARSE, path_b + ": frame time " + std::to_string(b.frame_time) +
                                     " s differs from " + path_a + "'s " + std::to_string(a.frame_time) + " s"};
  }
  const int samples = std::min(a.frames, b.frames) - 1;
  if (samples < 2) {
    return {COMOCAP_ERROR_PARSE, (a.frames < b.frames ? path_a : path_b) +
                                     ": needs at least 3 frames (frame 0 is the T-pose)"};
  }
  // Per person: samples x (joints + points) positions, held to the limit before they are allocated.
  for (const BvhClip* c : {&a, &b}) {
    const uint64_t per_sample = c->joints.size() + placement.sites.size();
    if (static_cast<uint64_t>(samples) * per_sample > limits::kMaxMotionSamples) {
      return {COMOCAP_ERROR_PARSE, (c == &a ? path_a : path_b) + ": " + std::to_string(samples) + " frames x " +
                                       std::to_string(per_sample) + " joints and sites = " +
                                       std::to_string(static_cast<uint64_t>(samples) * per_sample) +
                                       " positions, more than the limit of " +
                                       std::to_string(limits::kMaxMotionSamples)};
    }
  }
  MotionSet m;
  m.origin = path_a + ", " + path_b;
  m.users.resize(2);
  COMOCAP_RETURN_IF_ERROR(user_from_clip(a, path_a, placement, samples, &m.users[0]));
  COMOCAP_RETURN_IF_ERROR(user_from_clip(b, path_b, placement, samples, &m.users[1]));
  m.users[0].name = "A";
  m.users[1].name = "B";
  m.times.resize(static_cast<size_t>(samples));
  for (int s = 0; s < samples; ++s) m.times[static_cast<size_t>(s)] = s * a.frame_time;
  *out = std::move(m);
  return Status::ok();
}

// ---- alignment -----------------------------------------------------------------------------

namespace {
// Closest distance over the timeline between user 0's and user 1's point (or its joint) with
// user 1 moved by `shift`.
double closest(const MotionSet& m, int pa, int pb, const Vec3& shift, int* at) {
  const MotionUser& A = m.users[0];
  const MotionUser& B = m.users[1];
  const bool joints = !A.point_joint.empty() && !B.point_joint.empty() && !A.joint_names.empty() &&
                      !B.joint_names.empty();
  const std::vector<Vec3>& sa = joints ? A.joint_samples : A.point_samples;
  const std::vector<Vec3>& sb = joints ? B.joint_samples : B.point_samples;
  const size_t na = joints ? A.joint_names.size() : A.points.size();
  const size_t nb = joints ? B.joint_names.size() : B.points.size();
  const size_t ka = static_cast<size_t>(joints ? A.point_joint[static_cast<size_t>(pa)] : pa);
  const size_t kb = static_cast<size_t>(joints ? B.point_joint[static_cast<size_t>(pb)] : pb);
  double best = INFINITY;
  for (size_t s = 0; s < m.times.size(); ++s) {
    const double d = (sa[s * na + ka] - sb[s * nb + kb] - shift).norm();
    if (d < best) {
      best = d;
      if (at) *at = static_cast<int>(s);
    }
  }
  return best;
}
}  // namespace

Status align_pair(MotionSet* m, const std::string& point, double contact_m) {
  if (m->users.size() != 2) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, "alignment needs exactly two users"};
  }
  if (!(contact_m >= 0.0) || contact_m > 5.0) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, "contact distance must lie in [0, 5] m"};
  }
  const int pa = m->point_index(0, point), pb = m->point_index(1, point);
  if (pa < 0 || pb < 0) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT, "alignment point \"" + point + "\" is not a transceiver of both users"};
  }
  // The approach axis: horizontal direction from B's to A's centroid at the start.
  Vec3 ca = Vec3::Zero(), cb = Vec3::Zero();
  const size_t na = m->users[0].points.size(), nb = m->users[1].points.size();
  for (size_t k = 0; k < na; ++k) ca += m->users[0].point_samples[k];
  for (size_t k = 0; k < nb; ++k) cb += m->users[1].point_samples[k];
  Vec3 axis = ca / static_cast<double>(na) - cb / static_cast<double>(nb);
  axis.y() = 0.0;
  if (axis.norm() < 1e-6) return {COMOCAP_ERROR_INVALID_ARGUMENT, "the two users start at one place"};
  axis.normalize();
  Alignment al;
  al.axis = axis;
  al.closest_before_m = closest(*m, pa, pb, Vec3::Zero(), &al.closest_sample);
  // g(s) = closest distance with B moved by s*axis. Walk from 0 in the direction that brings g
  // towards contact_m until it is bracketed, then bisect.
  auto g = [&](double s) { return closest(*m, pa, pb, s * axis, nullptr); };
  const double dir = al.closest_before_m > contact_m ? 1.0 : -1.0;
  double lo = 0.0, hi = 0.0, best = al.closest_before_m, best_s = 0.0;
  bool found = false;
  for (int i = 1; i <= 5000; ++i) {  // up to 5 m in 1 mm steps
    hi = dir * 0.001 * i;
    const double gi = g(hi);
    if ((gi - contact_m) * dir <= 0.0) {
      found = true;
      break;
    }
    if ((gi - best) * dir < 0.0) best = gi, best_s = hi;
    if (std::fabs(gi - best) > 0.05) break;  // turned away: the contact is out of reach
    lo = hi;
  }
  if (!found) {
    return {COMOCAP_ERROR_INVALID_ARGUMENT,
            "no shift along the approach axis brings the two \"" + point + "\" points to " +
                std::to_string(contact_m) + " m; the nearest reachable is " + std::to_string(best) +
                " m (shift " + std::to_string(best_s) + " m)"};
  }
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    ((g(mid) - contact_m) * dir > 0.0 ? lo : hi) = mid;
  }
  al.shift_m = 0.5 * (lo + hi);
  m->translate(1, al.shift_m * axis);
  al.contact_m = closest(*m, pa, pb, Vec3::Zero(), &al.closest_sample);
  al.applied = true;
  m->alignment = al;
  return Status::ok();
}

// ---- CSV -----------------------------------------------------------------------------------

namespace {
bool to_double(const std::string& s, double* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}
std::string trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t' || s[a] == '\r')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\r')) --b;
  return s.substr(a, b - a);
}
}  // namespace

Status parse_trajectory_csv(const std::string& text, const std::string& origin, MotionSet* out) {
  struct Row {
    double t;
    int user, point, line;
    Vec3 p;
  };
  if (text.size() > limits::kMaxMotionFileBytes) {
    return {COMOCAP_ERROR_PARSE, origin + ": " + std::to_string(text.size()) + " bytes, more than the limit of " +
                                     std::to_string(limits::kMaxMotionFileBytes) + " bytes"};
  }
  std::vector<Row> rows;
  std::vector<std::string> user_names;
  std::vector<std::vector<std::string>> point_names;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  auto err = [&](int at, const std::string& what) {
    return Status(COMOCAP_ERROR_PARSE, origin + ":" + std::to_string(at) + ": " + what);
  };
  bool ended_with_newline = text.empty() || text.back() == '\n';
  while (std::getline(in, line)) {
    ++line_no;
    const std::string tl = trim(line);
    if (tl.empty() || tl[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ls(tl);
    std::string cell;
    while (std::getline(ls, cell, ',')) f.push_back(trim(cell));
    if (!tl.empty() && tl.back() == ',') f.push_back("");
    if (rows.empty() && !f.empty() && f[0] == "time_s") continue;  // header
    if (f.size() != 6) {
      const bool last = in.peek() == EOF && !ended_with_newline;
      return Status(last && f.size() < 6 ? COMOCAP_ERROR_TRUNCATED : COMOCAP_ERROR_PARSE,
                    origin + ":" + std::to_string(line_no) + ": expected 6 fields " +
                        "(time_s,user,transceiver,x,y,z), found " + std::to_string(f.size()));
    }
    Row r;
    r.line = line_no;
    if (!to_double(f[0], &r.t)) return err(line_no, "time \"" + f[0] + "\" is not a number");
    const char* axes[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
      if (!to_double(f[static_cast<size_t>(3 + a)], &r.p[a])) {
        return err(line_no, std::string(axes[a]) + " \"" + f[static_cast<size_t>(3 + a)] + "\" is not a number");
      }
    }
    if (f[1].empty() || f[2].empty()) return err(line_no, "empty user or transceiver name");
    auto u = std::find(user_names.begin(), user_names.end(), f[1]);
    if (u == user_names.end()) {
      if (user_names.size() >= 64) return err(line_no, "more than 64 users");
      user_names.push_back(f[1]);
      point_names.emplace_back();
      u = user_names.end() - 1;
    }
    r.user = static_cast<int>(u - user_names.begin());
    auto& pts = point_names[static_cast<size_t>(r.user)];
    auto p = std::find(pts.begin(), pts.end(), f[2]);
    if (p == pts.end()) {
      if (pts.size() >= 99) return err(line_no, "more than 99 transceivers for user \"" + f[1] + "\"");
      pts.push_back(f[2]);
      p = pts.end() - 1;
    }
    r.point = static_cast<int>(p - pts.begin());
    if (rows.size() >= limits::kMaxTrajectoryRows) {
      return err(line_no, "more than " + std::to_string(limits::kMaxTrajectoryRows) + " samples, the limit of one file");
    }
    rows.push_back(r);
  }
  if (rows.empty()) return err(line_no, "no samples");
  // The timeline: distinct times; every point needs one sample at each.
  std::vector<double> times;
  for (const Row& r : rows) times.push_back(r.t);
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  if (times.size() < 2) return err(rows.back().line, "needs samples at two or more times");
  // Every point needs exactly one sample at each time. Checked on the rows sorted by (user, time,
  // point) rather than on the grid, so that nothing larger than the rows is allocated before the
  // file is known to fill the grid exactly.
  std::vector<size_t> time_of(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    time_of[i] = static_cast<size_t>(std::lower_bound(times.begin(), times.end(), rows[i].t) - times.begin());
  }
  std::vector<size_t> order(rows.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto key_less = [&](size_t a, size_t b) {
    const Row &ra = rows[a], &rb = rows[b];
    if (ra.user != rb.user) return ra.user < rb.user;
    if (time_of[a] != time_of[b]) return time_of[a] < time_of[b];
    return ra.point < rb.point;
  };
  std::stable_sort(order.begin(), order.end(), key_less);  // equal keys stay in file order
  // The first row (in file order) that repeats an earlier row's key.
  size_t dup = rows.size(), dup_first = 0;
  for (size_t i = 1; i < order.size(); ++i) {
    if (!key_less(order[i - 1], order[i]) && order[i] < dup) {
      dup = order[i];
      size_t f = i - 1;
      while (f > 0 && !key_less(order[f - 1], order[f])) --f;
      dup_first = order[f];
    }
  }
  if (dup < rows.size()) {
    const Row& r = rows[dup];
    return err(r.line, "a second sample of " + user_names[static_cast<size_t>(r.user)] + "/" +
                           point_names[static_cast<size_t>(r.user)][static_cast<size_t>(r.point)] +
                           " at t=" + std::to_string(r.t) + " (first at line " + std::to_string(rows[dup_first].line) + ")");
  }
  uint64_t needed = 0;
  for (const auto& pts : point_names) needed += static_cast<uint64_t>(times.size()) * pts.size();
  if (needed != rows.size()) {
    // Distinct keys, fewer than the grid: the first key of the grid order that no row has.
    size_t at = 0;
    for (size_t u = 0; u < user_names.size(); ++u) {
      for (size_t ti = 0; ti < times.size(); ++ti) {
        for (size_t k = 0; k < point_names[u].size(); ++k) {
          const bool present = at < order.size() && static_cast<size_t>(rows[order[at]].user) == u &&
                               time_of[order[at]] == ti && static_cast<size_t>(rows[order[at]].point) == k;
          if (!present) {
            return err(line_no, "file ends without a sample of " + user_names[u] + "/" + point_names[u][k] +
                                    " at t=" + std::to_string(times[ti]) +
                                    " s (every transceiver needs one at every time)");
          }
          ++at;
        }
      }
    }
  }
  MotionSet m;
  m.origin = origin;
  m.users.resize(user_names.size());
  for (size_t u = 0; u < user_names.size(); ++u) {
    m.users[u].name = user_names[u];
    m.users[u].points = point_names[u];
    m.users[u].point_samples.assign(times.size() * point_names[u].size(), Vec3::Zero());
  }
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    const size_t w = point_names[static_cast<size_t>(r.user)].size();
    m.users[static_cast<size_t>(r.user)].point_samples[time_of[i] * w + static_cast<size_t>(r.point)] = r.p;
  }
  // Times from the file's own start: finite, and still increasing once shifted (far from zero,
  // two neighbouring times can round to one).
  const double t0 = times.front();
  for (size_t i = 0; i < times.size(); ++i) {
    const double t = times[i] - t0;
    if (!std::isfinite(t) || (i > 0 && !(t > times[i - 1]))) {
      return err(rows.front().line, "times span from " + std::to_string(t0) + " s: too wide or too finely spaced to keep apart");
    }
    times[i] = t;
  }
  m.times = std::move(times);
  *out = std::move(m);
  return Status::ok();
}

Status load_trajectory_csv(const std::string& path, MotionSet* out) {
  std::string text;
  COMOCAP_RETURN_IF_ERROR(read_text_file(path, limits::kMaxMotionFileBytes, &text));
  return parse_trajectory_csv(text, path, out);
}

}  // namespace comocap::sim
