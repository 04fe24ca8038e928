#include "lab/evaluate.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace comocap::sim {
namespace {

TEST(Evaluate, RigidFitRemovesRotationAndTranslation) {
  std::vector<Vec3> truth = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  const Eigen::Isometry3d T = Eigen::Translation3d(0.3, -0.2, 1.0) * Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized());
  std::vector<Vec3> est;
  for (const auto& p : truth) est.push_back(T * p);
  EXPECT_NEAR(rigid_fit_rms(est, truth), 0.0, 1e-9);
  est[0] += Vec3(0.01, 0, 0);
  const double r = rigid_fit_rms(est, truth);
  EXPECT_GT(r, 0.001);
  EXPECT_LT(r, 0.01 / std::sqrt(5.0) + 1e-9);
}

TEST(Evaluate, TracksTheCsvPairInRoom4) {
  MotionSet m;
  ASSERT_TRUE(load_trajectory_csv(COMOCAP_TEST_DATA_DIR "/sim/traj_good.csv", &m).is_ok());
  Layout l;
  ASSERT_TRUE(make_layout("room4", &l).is_ok());
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(m, l, ScenarioOptions(), &s).is_ok());
  EvalSetup setup;
  setup.wrist_point = "hand";
  setup.near_m = 10.0;
  EvalResult comocap_r, env_r;
  ASSERT_TRUE(evaluate(s.get(), setup, &comocap_r).is_ok());
  setup.config.method = filter::Method::EnvOnly;
  ASSERT_TRUE(evaluate(s.get(), setup, &env_r).is_ok());
  EXPECT_LT(comocap_r.rms_mm, 3.0);
  EXPECT_EQ(comocap_r.unscored, 0);
  EXPECT_GT(comocap_r.near_frames, 50);
  EXPECT_GT(comocap_r.measurements_per_cycle, 20.0);  // 4 x 4 environment + 6 body pairs
  EXPECT_NEAR(env_r.measurements_per_cycle, 16.0, 1e-9);
  EXPECT_LT(comocap_r.rel_wrist_rms_mm_near, env_r.rel_wrist_rms_mm_near);
  setup.wrist_point = "foot";
  EXPECT_EQ(evaluate(s.get(), setup, &env_r).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
}

}  // namespace
}  // namespace comocap::sim
