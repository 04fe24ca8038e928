// The person solver against the CMU BVH: known poses recovered joint by joint, calibration of the
// body from a short window, missing and uncertain transceivers, and no allocation per frame.
#include "retarget/person_solver.hpp"

#include <gtest/gtest.h>

#include "common/counting_new.hpp"
#include "motion/bvh.hpp"
#include "motion/placement.hpp"
#include "retarget/bvh_reference.hpp"

namespace comocap::retarget {
namespace {

const std::string kMocap = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/mocap/cmu/";

struct Fixture {
  sim::BvhClip clip;
  BvhReference ref;
  std::vector<Site> sites = joint_centred_sites();
  explicit Fixture(const char* file) {
    Status st = sim::load_bvh(kMocap + file, sim::kCmuUnitM, &clip);
    EXPECT_TRUE(st) << st.message();
    st = BvhReference::create(clip, &ref);
    EXPECT_TRUE(st) << st.message();
  }
  std::vector<Observation> observe(int frame, double sigma = 0.001) {
    std::vector<Vec3> p;
    ref.site_positions(frame, sites, &p);
    std::vector<Observation> obs(sites.size());
    for (size_t i = 0; i < sites.size(); ++i) {
      obs[i].position = p[i];
      obs[i].covariance = Mat3::Identity() * sigma * sigma;
      obs[i].valid = true;
    }
    return obs;
  }
  // Mean error over the 17 standard joints at one frame.
  double mpjpe(const PersonSolver& s, int frame) {
    std::array<Vec3, kJointCount> truth;
    ref.joint_positions(frame, &truth);
    double sum = 0;
    int n = 0;
    for (int j = 0; j < kJointCount; ++j)
      if (is_mpjpe_joint(j)) { sum += (s.world().position[j] - truth[j]).norm(); ++n; }
    return sum / n;
  }
  // Calibrates on the first second (every 4th frame, frame 0 is the T-pose): frames 0-116. A test
  // that calibrates scores frames kFirstScored and later only, never a frame the body was fitted on.
  static constexpr int kCalibrationEnd = 120;
  static constexpr int kFirstScored = kCalibrationEnd;
  Status calibrate(PersonSolver* solver) {
    std::vector<Observation> window;
    int n = 0;
    for (int f = 0; f < kCalibrationEnd; f += 4, ++n) {
      const auto o = observe(f);
      window.insert(window.end(), o.begin(), o.end());
    }
    return solver->calibrate(window, n);
  }
};

double bone_length(const Shape& s, int j) { return s.bone[j].norm(); }

// The joints a joint-centred site sits on (shoulders, elbows, wrists, knees, ankles).
constexpr int kInstrumented[] = {kLeftUpperArm, kLeftLowerArm, kLeftHand, kRightUpperArm, kRightLowerArm,
                                 kRightHand, kLeftLowerLeg, kLeftFoot, kRightLowerLeg, kRightFoot};

// The input of these tests is noise-free (the observations are the clip's own site positions; the
// 1 mm in their covariance is a weight, not noise), so what is left at an observed joint is the
// fit's bias: a site yields to the priors until its whitened residual balances them, about
// sigma_eff^2 x (prior gradient) / lever, with sigma_eff = sqrt(1^2 + 4^2) mm (covariance plus
// the solver's skin term). For an elbow 0.2 rad off its hinge axis (prior sigma 0.25 rad) over a
// 0.25 m forearm that is 0.2 mm; a chain of joints adds a few of these. With the exact body, every
// frame of 19_01 (not asserted below) gave at most 0.5 mm at the wrists, 0.9 at the elbows, 1.6
// at the ankles, 1.7 at the shoulders and 2.2 at the knees: the bound is 3 mm. The joints no site
// sits on (hips and hip joints, spine, neck, head) follow the priors, 1-4 cm off: they are in the
// mean per-joint error only.
constexpr double kObservedJointBias = 0.003;

TEST(PersonSolver, ExactBodyRecoversBvhPosesJointByJoint) {
  Fixture fx("18_01.bvh");
  PersonSolver solver(fx.sites);
  solver.set_calibration(fx.ref.rest_shape(), fx.sites);
  double sum = 0;
  std::array<Vec3, kJointCount> truth;
  for (int f = 1; f < fx.clip.frames; ++f) {
    const auto obs = fx.observe(f);
    ASSERT_TRUE(solver.solve(obs.data()));
    sum += fx.mpjpe(solver, f);
    // Every frame, joint by joint: the instrumented joints within the fit's bias (measured here at
    // most 1.8 mm, at the left knee).
    fx.ref.joint_positions(f, &truth);
    for (int j : kInstrumented)
      ASSERT_LT((solver.world().position[j] - truth[j]).norm(), kObservedJointBias) << "frame " << f << " " << joint_info(j).name;
  }
  // Over the 17 joints, the unobserved ones included (3.35 mm here, 3.07 mm on 19_01).
  EXPECT_LT(sum / (fx.clip.frames - 1), 0.006);
}

TEST(PersonSolver, CalibratedBodyTracksBothSubjects) {
  for (const char* file : {"18_01.bvh", "19_01.bvh"}) {
    Fixture fx(file);
    PersonSolver solver(fx.sites);
    ASSERT_TRUE(fx.calibrate(&solver));
    // Limb lengths from calibration within 1.5 cm of the clip's own (measured up to 12.8 mm, at the
    // upper arm of 18_01). Not a noise figure: in a first second of nearly straight limbs where the
    // elbow and knee sit along the limb is weakly observable (the sites there have offsets to fit
    // too), so calibration can move length from one bone to the next: the upper arm plus the forearm
    // (shoulder and wrist sites at joint centres) is off by at most 2.9 mm on either clip.
    const Shape truth = fx.ref.rest_shape();
    for (int j : {kLeftLowerArm, kLeftHand, kRightLowerArm, kRightHand, kLeftLowerLeg, kLeftFoot, kRightLowerLeg, kRightFoot})
      EXPECT_NEAR(bone_length(solver.shape(), j), bone_length(truth, j), 0.015) << file << " " << joint_info(j).name;
    solver.set_pose(solver.pose());
    double sum = 0;
    int frames = 0;
    std::array<Vec3, kJointCount> joints;
    for (int f = Fixture::kFirstScored; f < fx.clip.frames; ++f) {  // after the calibration window
      const auto obs = fx.observe(f);
      ASSERT_TRUE(solver.solve(obs.data()));
      sum += fx.mpjpe(solver, f);
      ++frames;
      fx.ref.joint_positions(f, &joints);
      // Wrists and ankles carry transceivers at their centres, and nothing beyond them competes for
      // the site: the fit's bias plus the calibrated offset, whose prior is 5 mm (measured at most
      // 1.8 mm on 18_01, 1.2 mm on 19_01). Within 5 mm every frame.
      for (int j : {kLeftHand, kRightHand, kLeftFoot, kRightFoot})
        ASSERT_LT((solver.world().position[j] - joints[j]).norm(), 0.005) << file << " frame " << f << " " << joint_info(j).name;
    }
    // Over the 17 joints (6.1 mm on 18_01, 12.0 mm on 19_01): the unobserved joints (shoulder
    // girdle, hip joints, neck, head, 1-8 cm off at worst) sit where the calibrated shape puts them.
    EXPECT_LT(sum / frames, 0.015) << file;
  }
}

TEST(PersonSolver, MissingAndUncertainTransceiversKeepThePosePlausible) {
  Fixture fx("18_01.bvh");
  PersonSolver solver(fx.sites);
  solver.set_calibration(fx.ref.rest_shape(), fx.sites);
  const int wrist = site_index(fx.sites, "left_wrist"), knee = site_index(fx.sites, "right_knee");
  ASSERT_GE(wrist, 0);
  ASSERT_GE(knee, 0);
  std::array<Vec3, kJointCount> truth;
  for (int f = 1; f < fx.clip.frames; ++f) {
    auto obs = fx.observe(f);
    if (f > 100 && f < 160) obs[wrist].valid = false;                     // occluded / dropped
    if (f > 100 && f < 160) obs[knee].covariance = Mat3::Identity() * 4;  // 2 m sigma: useless
    ASSERT_TRUE(solver.solve(obs.data()));
    EXPECT_EQ(solver.observed_sites(), (f > 100 && f < 160) ? 11 : 13);
    ASSERT_TRUE(solver.world().position[kLeftHand].allFinite());
    fx.ref.joint_positions(f, &truth);
    // Other joints stay accurate (the right wrist within the fit's bias: measured 0.37 mm, as with
    // nothing missing); the unobserved hand and knee stay near where they were.
    EXPECT_LT((solver.world().position[kRightHand] - truth[kRightHand]).norm(), kObservedJointBias) << f;
    EXPECT_LT((solver.world().position[kLeftHand] - truth[kLeftHand]).norm(), 0.15) << f;
    EXPECT_LT((solver.world().position[kRightLowerLeg] - truth[kRightLowerLeg]).norm(), 0.10) << f;
  }
  // Bone lengths are held by construction.
  WorldPose w = solver.world();
  EXPECT_NEAR((w.position[kLeftHand] - w.position[kLeftLowerArm]).norm(), bone_length(solver.shape(), kLeftHand), 1e-9);
}

TEST(PersonSolver, NoAllocationPerFrame) {
  Fixture fx("18_01.bvh");
  PersonSolver solver(fx.sites);
  ASSERT_TRUE(fx.calibrate(&solver));
  std::vector<std::vector<Observation>> frames;
  for (int f = 1; f < 200; ++f) frames.push_back(fx.observe(f));
  const long before = g_allocations.load();
  for (const auto& obs : frames) ASSERT_TRUE(solver.solve(obs.data()));  // includes refinement
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(PersonSolver, DefaultPlacementTracksWithinItsObservability) {
  // The simulator's placement puts each tag on the body surface, off the joint: the joint centres
  // then move with rotations no tag sees, so the bound here is looser than with centred tags.
  Fixture fx("18_01.bvh");
  fx.sites = default_sites();
  ASSERT_EQ(fx.sites.size(), 13u);
  EXPECT_EQ(fx.sites[site_index(fx.sites, "right_wrist")].joint, kRightHand);
  PersonSolver solver(fx.sites);
  ASSERT_TRUE(fx.calibrate(&solver));
  solver.set_pose(solver.pose());
  double sum = 0;
  int frames = 0;
  for (int f = Fixture::kFirstScored; f < fx.clip.frames; ++f, ++frames) {  // after the calibration window
    const auto obs = fx.observe(f);
    ASSERT_TRUE(solver.solve(obs.data()));
    sum += fx.mpjpe(solver, f);
  }
  std::printf("default placement mpjpe %.2f mm\n", 1000 * sum / frames);
  EXPECT_LT(sum / frames, 0.020);  // 13.6 mm (16.7 mm on 19_01)
}

TEST(PersonSolver, PlacementWithAJointThatIsNotHumanoidIsRefused) {
  sim::Placement p = sim::default_placement();
  p.sites[3].joint = "LeftFingerBase";
  std::vector<Site> sites = joint_centred_sites();
  const Status st = sites_from_placement(p, &sites);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(st.message().find("LeftFingerBase"), std::string::npos) << st.message();
  EXPECT_EQ(sites.size(), 13u);  // untouched
}

TEST(PersonSolver, BadCallsAreRefused) {
  Fixture fx("18_01.bvh");
  PersonSolver solver(fx.sites);
  const auto obs = fx.observe(1);
  EXPECT_EQ(solver.solve(obs.data()).code(), COMOCAP_ERROR_NOT_CALIBRATED);
  EXPECT_EQ(solver.calibrate(obs, 2).code(), COMOCAP_ERROR_INVALID_ARGUMENT);  // 13 observations for 2 frames
  std::vector<Observation> none(fx.sites.size());  // nothing observed: no size
  EXPECT_EQ(solver.calibrate(none, 1).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_FALSE(solver.calibrated());
  SolverConfig bad;
  bad.smooth_sigma = -1;
  PersonSolver bad_solver(fx.sites, bad);
  EXPECT_EQ(bad_solver.calibrate(obs, 1).code(), COMOCAP_ERROR_CONFIG_INVALID);
}

}  // namespace
}  // namespace comocap::retarget

