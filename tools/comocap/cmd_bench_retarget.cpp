// `comocap bench retarget`: the person solver and avatar retargeting on the CMU handshake.
//
//   comocap bench retarget --json FILE [--avatar FILE [--bone-map FILE]]... [--runs N]
//
// Two people (CMU subjects 18 and 19, aligned so their right hands meet: see docs/retargeting.md)
// wear the 13 default transceiver sites. For each input ("truth": the sites' true positions; the
// filter run needs the simulator, see the report) it calibrates each person on the first 0.5 s,
// solves every frame and poses every avatar on both people, and prints:
//   mpjpe_mm          mean per-joint position error of the solved skeletons (21 joints) vs the BVH;
//   contact_error_mm  per avatar: at the handshake frames (tracked right-hand distance below the
//                     contact distance), |avatars' right-hand distance - tracked distance|, mean;
//   solve_us_median   per avatar per frame (person solve + avatar pose + skinning), median of runs;
// and, as a baseline in the same run, the time of rotation transfer alone (no IK).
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
#include "retarget/bvh_reference.hpp"
#include "retarget/room.hpp"
#include "sim/bvh.hpp"

namespace comocap::tool {
namespace {

using retarget::kJointCount;
using Clock = std::chrono::steady_clock;

struct AvatarArg {
  std::string path, bone_map;
};

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Person {
  sim::BvhClip clip;
  retarget::BvhReference ref;
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();  // alignment applied to this person
};

// Alignment of the two separately captured actors (PROVENANCE.md: about 0.25-0.3 m off along the
// approach axis): person B is moved along the horizontal line between the two right wrists at
// their closest frame, so that their closest distance becomes kHandshakeGap (two hands clasped:
// the wrist joints sit about a palm's width apart).
constexpr double kHandshakeGap = 0.09;

Status align(Person* a, Person* b) {
  std::array<Vec3, kJointCount> ja, jb;
  double best = 1e9;
  int best_frame = 1;
  for (int f = 1; f < std::min(a->clip.frames, b->clip.frames); ++f) {
    a->ref.joint_positions(f, &ja);
    b->ref.joint_positions(f, &jb);
    const double d = (ja[retarget::kRightHand] - jb[retarget::kRightHand]).norm();
    if (d < best) { best = d; best_frame = f; }
  }
  a->ref.joint_positions(best_frame, &ja);
  b->ref.joint_positions(best_frame, &jb);
  Vec3 d = jb[retarget::kRightHand] - ja[retarget::kRightHand];
  const double vertical = d.y();
  d.y() = 0;
  const double horizontal = d.norm();
  const double wanted = std::sqrt(std::max(0.0, kHandshakeGap * kHandshakeGap - vertical * vertical));
  if (horizontal > 1e-6) b->shift = -(horizontal - wanted) * d / horizontal;
  return Status::ok();
}

struct RunResult {
  double mpjpe_mm = 0, mpjpe_max_mm = 0, mpjpe_all_mm = 0;
  std::vector<double> contact_error_mm;      // per avatar file
  std::vector<double> contact_error_max_mm;
  std::vector<double> contact_error_no_ik_mm;
  int contact_frames = 0;
  double solve_us_median = 0, transfer_only_us_median = 0;
  std::array<double, kJointCount> per_joint_mm{};
};

int run_bench(const std::string& json_path, const std::vector<AvatarArg>& avatar_args, int runs,
              const std::string& mocap_dir, bool quiet) {
  Person people[2];
  const char* files[2] = {"18_01.bvh", "19_01.bvh"};
  for (int p = 0; p < 2; ++p) {
    Status st = sim::load_bvh(mocap_dir + "/" + files[p], sim::kCmuUnitM, &people[p].clip);
    if (!st) { std::fprintf(stderr, "bench retarget: %s\n", st.message().c_str()); return kExitBadInput; }
    st = retarget::BvhReference::create(people[p].clip, &people[p].ref);
    if (!st) { std::fprintf(stderr, "bench retarget: %s: %s\n", files[p], st.message().c_str()); return kExitBadInput; }
  }
  align(&people[0], &people[1]);
  std::vector<avatar::Model> models(avatar_args.size());
  for (size_t i = 0; i < avatar_args.size(); ++i) {
    avatar::ImportOptions options;
    options.bone_map_path = avatar_args[i].bone_map;
    Status st = avatar::load_avatar(avatar_args[i].path, options, &models[i]);
    if (!st) { std::fprintf(stderr, "bench retarget: %s\n", st.message().c_str()); return kExitBadInput; }
  }
  const int frames = std::min(people[0].clip.frames, people[1].clip.frames);
  const std::vector<retarget::Site> sites = retarget::default_sites();
  const size_t S = sites.size();
  // Ground truth per frame: site positions and joint positions, with the alignment shift.
  std::vector<std::vector<Vec3>> site_truth(2 * frames);
  std::vector<std::array<Vec3, kJointCount>> joint_truth(2 * frames);
  for (int p = 0; p < 2; ++p)
    for (int f = 0; f < frames; ++f) {
      people[p].ref.site_positions(f, sites, &site_truth[p * frames + f]);
      for (auto& v : site_truth[p * frames + f]) v += people[p].shift;
      people[p].ref.joint_positions(f, &joint_truth[p * frames + f]);
      for (auto& v : joint_truth[p * frames + f]) v += people[p].shift;
    }
  const int calib_first = 0, calib_frames = 120, calib_step = 4;  // 1 s at 120 Hz (frame 0: T-pose)
  const double truth_sigma = 0.001;

  auto run_once = [&](bool transfer_only, RunResult* out) -> Status {
    retarget::Room room;
    for (int p = 0; p < 2; ++p) room.add_person(sites);
    for (size_t a = 0; a < models.size(); ++a)
      for (int p = 0; p < 2; ++p) {
        std::unique_ptr<retarget::AvatarRetargeter> r;
        COMOCAP_RETURN_IF_ERROR(retarget::AvatarRetargeter::create(models[a], &r));
        room.add_avatar(p, std::move(r));
      }
    std::vector<retarget::Observation> obs(2 * S);
    auto fill = [&](int p, int f) {
      for (size_t i = 0; i < S; ++i) {
        retarget::Observation& o = obs[p * S + i];
        o.position = site_truth[p * frames + f][i];
        o.covariance = Mat3::Identity() * truth_sigma * truth_sigma;
        o.valid = true;
      }
    };
    for (int p = 0; p < 2; ++p) {
      std::vector<retarget::Observation> window;
      int n = 0;
      for (int f = calib_first; f < calib_first + calib_frames && f < frames; f += calib_step, ++n) {
        fill(p, f);
        window.insert(window.end(), obs.begin() + p * S, obs.begin() + (p + 1) * S);
      }
      COMOCAP_RETURN_IF_ERROR(room.person(p).calibrate(window, n));
      // Replay from the start of the capture with the calibrated body.
      fill(p, 1);
      room.person(p).set_pose(room.person(p).pose());
    }
    std::vector<double> us;
    double err_sum = 0, err_all = 0;
    long err_n = 0, err_all_n = 0;
    out->per_joint_mm.fill(0);
    out->contact_error_mm.assign(models.size(), 0);
    out->contact_error_max_mm.assign(models.size(), 0);
    out->contact_error_no_ik_mm.assign(models.size(), 0);
    out->contact_frames = 0;
    double max_err = 0;
    retarget::ContactConfig contacts;
    for (int f = 1; f < frames; ++f) {
      for (int p = 0; p < 2; ++p) fill(p, f);
      const auto t0 = Clock::now();
      if (!transfer_only) {
        for (int p = 0; p < 2; ++p) COMOCAP_RETURN_IF_ERROR(room.person(p).solve(&obs[p * S]));
      }
      room.pose_avatars();
      const auto t1 = Clock::now();
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / static_cast<double>(room.avatar_count()));
      if (transfer_only) continue;
      for (int p = 0; p < 2; ++p)
        for (int j = 0; j < kJointCount; ++j) {
          const double e = (room.person(p).world().position[j] - joint_truth[p * frames + f][j]).norm();
          out->per_joint_mm[j] += e;
          err_all += e;
          ++err_all_n;
          if (!retarget::is_mpjpe_joint(j)) continue;
          err_sum += e;
          max_err = std::max(max_err, e);
          ++err_n;
        }
      const double tracked = (room.person(0).world().position[retarget::kRightHand] -
                              room.person(1).world().position[retarget::kRightHand]).norm();
      if (tracked < contacts.contact_distance) {
        ++out->contact_frames;
        for (size_t a = 0; a < models.size(); ++a) {
          const double d = (room.avatar(static_cast<int>(2 * a)).hand_position(1) -
                            room.avatar(static_cast<int>(2 * a + 1)).hand_position(1)).norm();
          const double e = std::abs(d - tracked) * 1000;
          out->contact_error_mm[a] += e;
          out->contact_error_max_mm[a] = std::max(out->contact_error_max_mm[a], e);
        }
      }
    }
    if (!transfer_only) {
      out->mpjpe_mm = 1000 * err_sum / static_cast<double>(err_n);
      out->mpjpe_max_mm = 1000 * max_err;
      out->mpjpe_all_mm = 1000 * err_all / static_cast<double>(err_all_n);
      for (auto& v : out->per_joint_mm) v *= 1000.0 / (2.0 * (frames - 1));
      for (size_t a = 0; a < models.size(); ++a)
        if (out->contact_frames) out->contact_error_mm[a] /= out->contact_frames;
    }
    (transfer_only ? out->transfer_only_us_median : out->solve_us_median) = median(us);
    return Status::ok();
  };

  nlohmann::json report;
  report["scenario"] = {{"mocap", {files[0], files[1]}}, {"frames", frames}, {"rate_hz", 1.0 / people[0].clip.frame_time},
                        {"handshake_gap_m", kHandshakeGap}, {"person_b_shift_m", {people[1].shift.x(), people[1].shift.y(), people[1].shift.z()}},
                        {"sites", S}, {"calibration_frames", calib_frames}, {"runs", runs}};
  for (const char* input : {"truth"}) {
    std::vector<RunResult> results(runs);
    std::vector<double> solve, transfer;
    for (int r = 0; r < runs; ++r) {
      RunResult baseline;
      Status st = run_once(false, &results[r]);
      if (st.is_ok()) st = run_once(true, &baseline);
      results[r].transfer_only_us_median = baseline.transfer_only_us_median;
      if (!st) { std::fprintf(stderr, "bench retarget: %s\n", st.message().c_str()); return kExitFailure; }
      solve.push_back(results[r].solve_us_median);
      transfer.push_back(results[r].transfer_only_us_median);
    }
    const RunResult& R = results[0];  // accuracy is deterministic; times vary
    nlohmann::json j;
    j["mpjpe_mm"] = R.mpjpe_mm;
    j["mpjpe_max_mm"] = R.mpjpe_max_mm;
    j["mpjpe_all21_mm"] = R.mpjpe_all_mm;
    nlohmann::json per_joint;
    for (int k = 0; k < kJointCount; ++k) per_joint[retarget::joint_info(k).name] = R.per_joint_mm[k];
    j["mpjpe_per_joint_mm"] = per_joint;
    j["contact_frames"] = R.contact_frames;
    nlohmann::json contact;
    for (size_t a = 0; a < models.size(); ++a)
      contact.push_back({{"avatar", avatar_args[a].path}, {"contact_error_mm", R.contact_error_mm[a]},
                         {"contact_error_max_mm", R.contact_error_max_mm[a]}});
    j["avatars"] = contact;
    j["solve_us_median"] = median(solve);
    j["solve_us_runs"] = solve;
    j["baseline_transfer_only_us_median"] = median(transfer);
    j["solve_over_baseline"] = median(solve) / median(transfer);
    report[input] = j;
    if (!quiet) {
      std::printf("%-6s mpjpe_mm %.2f (17 joints; max %.1f; all 21 joints %.2f)  solve_us_median %.1f (transfer-only baseline %.1f, x%.1f)\n", input, R.mpjpe_mm,
                  R.mpjpe_max_mm, R.mpjpe_all_mm, median(solve), median(transfer), median(solve) / median(transfer));
      for (size_t a = 0; a < models.size(); ++a)
        std::printf("       %s: contact_error_mm %.2f (max %.2f) over %d handshake frames\n", avatar_args[a].path.c_str(),
                    R.contact_error_mm[a], R.contact_error_max_mm[a], R.contact_frames);
      std::printf("       per joint mm:");
      for (int k = 0; k < kJointCount; ++k) std::printf(" %s %.1f", retarget::joint_info(k).name, R.per_joint_mm[k]);
      std::printf("\n");
    }
  }
  std::ofstream f(json_path);
  if (!f) { std::fprintf(stderr, "bench retarget: cannot write %s\n", json_path.c_str()); return kExitBadInput; }
  f << report.dump(2) << "\n";
  return f.good() ? kExitOk : kExitFailure;
}

const Register kRegister("bench", "retarget", "person solver and avatar retargeting on the CMU handshake",
                         [](CLI::App& sub) -> std::function<int()> {
                           auto json = std::make_shared<std::string>();
                           auto avatars = std::make_shared<std::vector<AvatarArg>>();
                           auto runs = std::make_shared<int>(3);
                           auto quiet = std::make_shared<bool>(false);
                           auto mocap = std::make_shared<std::string>(std::string(COMOCAP_SOURCE_DIR) + "/samples/data/mocap/cmu");
                           sub.add_option("--json", *json, "write the figures to this JSON file")->required();
                           // --avatar may repeat; a --bone-map applies to the --avatar before it.
                           sub.add_option_function<std::vector<std::string>>(
                               "--avatar", [avatars](const std::vector<std::string>& v) {
                                 for (const auto& p : v) avatars->push_back({p, ""});
                               }, "avatar .glb/.vrm (repeatable)")->trigger_on_parse();
                           sub.add_option_function<std::string>(
                               "--bone-map", [avatars](const std::string& m) {
                                 if (!avatars->empty()) avatars->back().bone_map = m;
                               }, "JSON bone map for the preceding --avatar")->trigger_on_parse();
                           sub.add_option("--runs", *runs, "timed repetitions (median reported)")->check(CLI::Range(1, 50));
                           sub.add_option("--mocap-dir", *mocap, "folder with 18_01.bvh and 19_01.bvh");
                           sub.add_flag("--quiet", *quiet, "print nothing but errors");
                           return [=] { return run_bench(*json, *avatars, *runs, *mocap, *quiet); };
                         });

}  // namespace
}  // namespace comocap::tool
