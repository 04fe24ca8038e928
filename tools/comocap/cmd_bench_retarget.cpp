// `comocap bench retarget`: the person solver and avatar retargeting on the CMU handshake.
//
//   comocap bench retarget --json FILE [--avatar FILE [--bone-map FILE]]... [--runs N]
//
// The paper issue's default scenario: CMU subjects 18 and 19 (sim::motion_from_bvh_pair, frame 0
// skipped), aligned so their right wrists come to 0.12 m (sim::align_pair), wearing the
// simulator's 13 transceivers (sim::default_placement), four room transceivers (room4), 2 mm range
// noise at 120 Hz, tracked by the `comocap` filter. Two inputs to the retargeting:
//   filter - the filter's estimates and covariances;
//   truth  - the transceivers' true positions (1 mm sigma), so solver error and filter error can
//            be told apart.
// For each, every person is calibrated on the window [0.5 s, 1.5 s) and then solved frame by frame
// from 0.5 s, every avatar posed on both people, and it reports:
//   mpjpe_mm          mean per-joint position error of the solved skeletons against the BVH's own
//                     joints over the 17 standard joints (all 21: mpjpe_all21_mm), frames >= 0.5 s;
//   contact_error_mm  per avatar: at the handshake frames (tracked right-hand distance below the
//                     contact distance, 0.20 m), mean |avatars' right-hand distance - tracked|;
//   solve_us_median   per avatar per frame (person solve + avatar pose + contact + skinning, with
//                     one avatar per person), median over frames, median of --runs runs; and the
//                     baseline in the same run: rotation transfer alone (no person IK).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "avatar/gltf_import.hpp"
#include "command.hpp"
#include "filter/tracker.hpp"
#include "motion/motion.hpp"
#include "motion/placement.hpp"
#include "retarget/bvh_reference.hpp"
#include "retarget/room.hpp"
#include "sim/scenario.hpp"

namespace comocap::tool {
namespace {

using retarget::kJointCount;
using Clock = std::chrono::steady_clock;

struct AvatarArg {
  std::string path, bone_map;
};

struct Args {
  std::string json;
  std::vector<AvatarArg> avatars;
  int runs = 3;
  std::string mocap_dir = std::string(COMOCAP_SOURCE_DIR) + "/samples/data/mocap/cmu";
  std::string env = "room4";
  std::string placement;  // JSON placement file; empty: the simulator's default
  double noise_mm = 2.0, contact_m = 0.12;
  uint64_t seed = 1;
  bool quiet = false;
};

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int fail(const Status& s, int code) {
  std::fprintf(stderr, "comocap bench retarget: %s\n", s.message().c_str());
  return code;
}

constexpr double kSettleS = 0.5, kCalibrationEndS = 1.5;
constexpr int kCalibrationStep = 4;

// Per input: frames x users x sites observations.
using Observations = std::vector<retarget::Observation>;

struct Result {
  double mpjpe_mm = 0, mpjpe_all_mm = 0, mpjpe_max_mm = 0;
  std::array<double, kJointCount> per_joint_mm{};
  std::vector<double> contact_mm, contact_max_mm, contact_no_ik_mm;
  int contact_frames = 0;
  double solve_us = 0, baseline_us = 0;
};

struct Setup {
  const sim::MotionSet* motion;
  std::vector<retarget::Site> sites;
  std::vector<std::array<int, kJointCount>> joint_column;  // per user: canonical joint -> motion joint
  std::vector<avatar::Model>* models;
  int frames;
};

// One pass over the frames with one avatar file (or all, for accuracy).
Status run(const Setup& s, const Observations& obs, const std::vector<size_t>& model_set, bool people_ik, bool contacts_on,
           Result* out) {
  const size_t S = s.sites.size();
  retarget::Room room;
  retarget::ContactConfig cc;
  cc.enabled = contacts_on;
  room.set_contact_config(cc);
  for (int u = 0; u < 2; ++u) room.add_person(s.sites);
  for (size_t m : model_set)
    for (int u = 0; u < 2; ++u) {
      std::unique_ptr<retarget::AvatarRetargeter> r;
      COMOCAP_RETURN_IF_ERROR(retarget::AvatarRetargeter::create((*s.models)[m], &r));
      room.add_avatar(u, std::move(r));
    }
  const auto& times = s.motion->times;
  int first = 0;
  while (first < s.frames && times[first] < kSettleS - 1e-9) ++first;
  for (int u = 0; u < 2; ++u) {
    Observations window;
    int n = 0;
    for (int f = first; f < s.frames && times[f] < kCalibrationEndS; f += kCalibrationStep, ++n)
      window.insert(window.end(), obs.begin() + (static_cast<size_t>(f) * 2 + u) * S,
                    obs.begin() + (static_cast<size_t>(f) * 2 + u + 1) * S);
    COMOCAP_RETURN_IF_ERROR(room.person(u).calibrate(window, n));
    room.person(u).set_pose(room.person(u).pose());
  }
  std::vector<double> us;
  us.reserve(s.frames);
  double sum = 0, sum_all = 0, worst = 0;
  long n = 0, n_all = 0;
  out->per_joint_mm.fill(0);
  out->contact_mm.assign(model_set.size(), 0);
  out->contact_max_mm.assign(model_set.size(), 0);
  out->contact_frames = 0;
  for (int f = first; f < s.frames; ++f) {
    const auto t0 = Clock::now();
    if (people_ik)
      for (int u = 0; u < 2; ++u) COMOCAP_RETURN_IF_ERROR(room.person(u).solve(&obs[(static_cast<size_t>(f) * 2 + u) * S]));
    room.pose_avatars();
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / static_cast<double>(room.avatar_count()));
    if (!people_ik) continue;
    for (int u = 0; u < 2; ++u) {
      std::vector<Vec3> truth(s.motion->users[u].joint_names.size());
      s.motion->joints_at(u, times[f], truth.data());
      for (int j = 0; j < kJointCount; ++j) {
        const double e = (room.person(u).world().position[j] - truth[s.joint_column[u][j]]).norm();
        out->per_joint_mm[j] += e;
        sum_all += e;
        ++n_all;
        if (!retarget::is_mpjpe_joint(j)) continue;
        sum += e;
        worst = std::max(worst, e);
        ++n;
      }
    }
    const double tracked = (room.person(0).world().position[retarget::kRightHand] -
                            room.person(1).world().position[retarget::kRightHand]).norm();
    if (tracked < cc.contact_distance) {
      ++out->contact_frames;
      for (size_t a = 0; a < model_set.size(); ++a) {
        const double d = (room.avatar(static_cast<int>(2 * a)).hand_position(1) - room.avatar(static_cast<int>(2 * a + 1)).hand_position(1)).norm();
        const double e = 1000 * std::abs(d - tracked);
        out->contact_mm[a] += e;
        out->contact_max_mm[a] = std::max(out->contact_max_mm[a], e);
      }
    }
  }
  if (people_ik) {
    out->mpjpe_mm = 1000 * sum / static_cast<double>(n);
    out->mpjpe_all_mm = 1000 * sum_all / static_cast<double>(n_all);
    out->mpjpe_max_mm = 1000 * worst;
    for (auto& v : out->per_joint_mm) v *= 1000.0 / (2.0 * (s.frames - first));
    for (auto& v : out->contact_mm)
      if (out->contact_frames) v /= out->contact_frames;
  }
  out->solve_us = median(us);
  return Status::ok();
}

int run_bench(const Args& a) {
  // ---- the scenario: the simulator's BVH pair, placement, alignment and layout ----------------
  sim::Placement placement = sim::default_placement();
  if (!a.placement.empty()) {
    Status ps = sim::load_placement_json(a.placement, &placement);
    if (!ps) return fail(ps, kExitBadInput);
  }
  sim::MotionSet motion;
  Status st = sim::motion_from_bvh_pair(a.mocap_dir + "/18_01.bvh", a.mocap_dir + "/19_01.bvh", sim::kCmuUnitM, placement, &motion);
  if (!st) return fail(st, kExitBadInput);
  st = sim::align_pair(&motion, "right_wrist", a.contact_m);
  if (!st) return fail(st, kExitFailure);
  sim::Layout layout;
  st = sim::make_layout(a.env, &layout);
  if (!st) return fail(st, kExitBadInput);
  Setup setup;
  setup.motion = &motion;
  setup.frames = static_cast<int>(motion.times.size());
  st = retarget::sites_from_placement(placement, &setup.sites);  // worn where instructed, within 5 mm
  if (!st) return fail(st, kExitBadInput);
  for (int u = 0; u < 2; ++u) {
    std::array<int, kJointCount> col{};
    const auto& names = motion.users[u].joint_names;
    for (int j = 0; j < kJointCount; ++j) {
      auto it = std::find(names.begin(), names.end(), retarget::cmu_joint_name(j));
      if (it == names.end()) return fail(Status(COMOCAP_ERROR_INVALID_ARGUMENT, std::string("BVH lacks ") + retarget::cmu_joint_name(j)), kExitBadInput);
      col[j] = static_cast<int>(it - names.begin());
    }
    setup.joint_column.push_back(col);
  }
  std::vector<avatar::Model> models(a.avatars.size());
  for (size_t i = 0; i < a.avatars.size(); ++i) {
    avatar::ImportOptions options;
    options.bone_map_path = a.avatars[i].bone_map;
    st = avatar::load_avatar(a.avatars[i].path, options, &models[i]);
    if (!st) return fail(st, kExitBadInput);
  }
  setup.models = &models;
  const size_t S = setup.sites.size();

  // ---- observations: truth, and the filter over the simulated ranges ---------------------------
  Observations truth_obs(static_cast<size_t>(setup.frames) * 2 * S), filter_obs(truth_obs.size());
  std::vector<Vec3> points(S);
  for (int f = 0; f < setup.frames; ++f)
    for (int u = 0; u < 2; ++u) {
      motion.points_at(u, motion.times[f], points.data());
      for (size_t i = 0; i < S; ++i) {
        auto& o = truth_obs[(static_cast<size_t>(f) * 2 + u) * S + i];
        o.position = points[i];
        o.covariance = Mat3::Identity() * 1e-6;
        o.valid = true;
      }
    }
  sim::ScenarioOptions so;
  so.rate_hz = 1.0 / (motion.times[1] - motion.times[0]);
  so.noise_sigma_m = a.noise_mm / 1000.0;
  so.seed = a.seed;
  std::unique_ptr<sim::Scenario> scenario;
  st = sim::Scenario::create(motion, layout, so, &scenario);
  if (!st) return fail(st, kExitFailure);
  std::unique_ptr<filter::Tracker> tracker;
  filter::TrackerConfig tc;
  tc.method = filter::Method::Comocap;
  st = filter::Tracker::create(scenario->rig(), tc, &tracker);
  if (!st) return fail(st, kExitFailure);
  double filter_sq = 0;
  long filter_n = 0;
  for (int k = 0; scenario->step(); ++k) {
    for (const auto& m : scenario->ranges()) (void)tracker->push_range(m);  // gated or refused ones are the filter's business
    st = tracker->advance(scenario->time());
    if (!st) return fail(st, kExitFailure);
    // The scenario's cycles are the motion's samples (same rate, from t = 0).
    const int f = static_cast<int>(std::lround(scenario->time() * so.rate_hz));
    if (f < 0 || f >= setup.frames) continue;
    for (size_t b = 0; b < scenario->body_ids().size(); ++b) {
      const int u = scenario->body_user()[b];
      const size_t i = b - static_cast<size_t>(scenario->body_slot(u, 0));
      filter::TransceiverEstimate e;
      auto& o = filter_obs[(static_cast<size_t>(f) * 2 + u) * S + i];
      o.valid = tracker->estimate(scenario->body_ids()[b], &e) && e.initialised;
      o.position = e.position;
      o.covariance = e.covariance;
      if (o.valid && scenario->time() >= kSettleS) {
        filter_sq += (e.position - scenario->truth()[b]).squaredNorm();
        ++filter_n;
      }
    }
  }
  const double filter_rms_mm = filter_n ? 1000 * std::sqrt(filter_sq / filter_n) : NAN;

  // ---- retargeting -----------------------------------------------------------------------------
  std::vector<size_t> all(models.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  nlohmann::json report;
  report["scenario"] = {{"mocap", {"18_01.bvh", "19_01.bvh"}}, {"frames", setup.frames}, {"rate_hz", so.rate_hz},
                        {"env", a.env}, {"noise_mm", a.noise_mm}, {"seed", a.seed}, {"method", "comocap"},
                        {"alignment_contact_m", motion.alignment.contact_m}, {"alignment_shift_m", motion.alignment.shift_m},
                        {"sites", S}, {"placement", a.placement.empty() ? "built-in" : a.placement}, {"settle_s", kSettleS}, {"calibration_window_s", {kSettleS, kCalibrationEndS}},
                        {"runs", a.runs}, {"filter_rms_mm", filter_rms_mm}};
  for (const char* input : {"filter", "truth"}) {
    const Observations& obs = std::string(input) == "filter" ? filter_obs : truth_obs;
    Result acc;
    st = run(setup, obs, all, true, true, &acc);
    if (!st) return fail(st, kExitFailure);
    nlohmann::json j;
    j["mpjpe_mm"] = acc.mpjpe_mm;
    j["mpjpe_all21_mm"] = acc.mpjpe_all_mm;
    j["mpjpe_max_mm"] = acc.mpjpe_max_mm;
    nlohmann::json pj;
    for (int k = 0; k < kJointCount; ++k) pj[retarget::joint_info(k).name] = acc.per_joint_mm[k];
    j["mpjpe_per_joint_mm"] = pj;
    j["contact_frames"] = acc.contact_frames;
    if (!a.quiet)
      std::printf("%-6s mpjpe_mm %.2f (17 joints; worst %.1f; all 21: %.2f)\n", input, acc.mpjpe_mm, acc.mpjpe_max_mm, acc.mpjpe_all_mm);
    nlohmann::json avatars = nlohmann::json::array();
    for (size_t m = 0; m < models.size(); ++m) {
      // Contact: this avatar on both people; without contact IK as a reference.
      Result with, without;
      if (!(st = run(setup, obs, {m}, true, true, &with)) || !(st = run(setup, obs, {m}, true, false, &without)))
        return fail(st, kExitFailure);
      std::vector<double> solve, base;
      for (int r = 0; r < a.runs; ++r) {
        Result t, b;
        if (!(st = run(setup, obs, {m}, true, true, &t)) || !(st = run(setup, obs, {m}, false, true, &b))) return fail(st, kExitFailure);
        solve.push_back(t.solve_us);
        base.push_back(b.solve_us);
      }
      const double su = median(solve), bu = median(base);
      avatars.push_back({{"avatar", a.avatars[m].path}, {"contact_error_mm", with.contact_mm[0]},
                         {"contact_error_max_mm", with.contact_max_mm[0]}, {"contact_error_without_contact_ik_mm", without.contact_mm[0]},
                         {"contact_frames", with.contact_frames}, {"solve_us_median", su}, {"solve_us_runs", solve},
                         {"baseline_transfer_only_us_median", bu}, {"solve_over_baseline", su / bu}});
      if (!a.quiet)
        std::printf("       %s: contact_error_mm %.2f (max %.2f; %.1f without contact IK; %d frames)  solve_us_median %.1f "
                    "(transfer-only baseline %.1f, x%.1f)\n",
                    a.avatars[m].path.c_str(), with.contact_mm[0], with.contact_max_mm[0], without.contact_mm[0], with.contact_frames, su, bu,
                    su / bu);
    }
    j["avatars"] = avatars;
    report[input] = j;
  }
  if (!a.quiet) std::printf("filter transceiver rms %.2f mm after %.1f s\n", filter_rms_mm, kSettleS);
  std::ofstream f(a.json);
  if (!f) return fail(Status(COMOCAP_ERROR_FILE_IO, "cannot write " + a.json), kExitBadInput);
  f << report.dump(2) << "\n";
  return f.good() ? kExitOk : kExitFailure;
}

const Register kRegister("bench", "retarget", "person solver and avatar retargeting on the CMU handshake",
                         [](CLI::App& sub) -> std::function<int()> {
                           auto a = std::make_shared<Args>();
                           sub.add_option("--json", a->json, "write the figures to this JSON file")->required();
                           // --avatar may repeat; a --bone-map applies to the --avatar before it.
                           sub.add_option_function<std::string>(
                                  "--avatar", [a](const std::string& p) { a->avatars.push_back({p, ""}); }, "avatar .glb/.vrm (repeatable)")
                               ->trigger_on_parse()
                               ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
                           sub.add_option_function<std::string>(
                                  "--bone-map",
                                  [a](const std::string& m) {
                                    if (a->avatars.empty()) throw CLI::ValidationError("--bone-map", "must follow an --avatar");
                                    a->avatars.back().bone_map = m;
                                  },
                                  "JSON bone map for the preceding --avatar")
                               ->trigger_on_parse()
                               ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
                           sub.add_option("--runs", a->runs, "timed repetitions (median reported)")->check(CLI::Range(1, 50));
                           sub.add_option("--mocap-dir", a->mocap_dir, "folder with 18_01.bvh and 19_01.bvh");
                           sub.add_option("--placement", a->placement, "JSON transceiver placement (the simulator's format)");
                           sub.add_option("--env", a->env, "environment layout: paper2, room4, room8 or a JSON file");
                           sub.add_option("--noise-mm", a->noise_mm, "range noise sigma (mm)");
                           sub.add_option("--seed", a->seed, "random seed");
                           sub.add_option("--contact-m", a->contact_m, "closest right-wrist distance after the pair alignment (m)");
                           sub.add_flag("--quiet", a->quiet, "print nothing but errors");
                           return [a] {
                             if (a->avatars.empty()) return fail(Status(COMOCAP_ERROR_INVALID_ARGUMENT, "give at least one --avatar"), kExitBadInput);
                             return run_bench(*a);
                           };
                         });

}  // namespace
}  // namespace comocap::tool
