#include "lab/bounds.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace comocap::sim {
namespace {

MotionSet one_point(const Vec3& p) {
  MotionSet m;
  m.times = {0.0, 1.0};
  MotionUser u;
  u.name = "solo";
  u.points = {"tag"};
  u.point_samples = {p, p};
  m.users.push_back(u);
  return m;
}

TEST(Bounds, SnapshotOfOrthogonalAnchors) {
  Layout l;
  l.transceivers = {{"x", Vec3(1, 0, 0)}, {"y", Vec3(0, 1, 0)}, {"z", Vec3(0, 0, 1)}};
  ScenarioOptions o;
  o.noise_sigma_m = 0.002;
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(one_point(Vec3::Zero()), l, o, &s).is_ok());
  ASSERT_TRUE(s->step());
  BoundCalculator b(*s);
  const SnapshotBound sb = b.snapshot(s->ranges(), s->fixes(), s->truth());
  EXPECT_EQ(sb.null_modes, 0);
  EXPECT_NEAR(sb.rms_m, 0.002 * std::sqrt(3.0), 1e-12);  // J = I / sigma^2
}

TEST(Bounds, TwoAnchorsLeaveOneNullMode) {
  Layout l;
  l.transceivers = {{"a", Vec3(-1, 0, 0)}, {"b", Vec3(0, 0, 1)}};
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(one_point(Vec3(0, 0.5, 0)), l, ScenarioOptions(), &s).is_ok());
  ASSERT_TRUE(s->step());
  BoundCalculator b(*s);
  const SnapshotBound sb = b.snapshot(s->ranges(), s->fixes(), s->truth());
  EXPECT_EQ(sb.null_modes, 1);
  EXPECT_TRUE(std::isfinite(sb.rms_m));
  EXPECT_GT(sb.rms_m, 0.002);
}

TEST(Bounds, PosteriorBoundDecreasesAndStaysBelowPrior) {
  Layout l;
  l.transceivers = {{"x", Vec3(1, 0, 0)}, {"y", Vec3(0, 1, 0)}, {"z", Vec3(0, 0, 1)}};
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(one_point(Vec3::Zero()), l, ScenarioOptions(), &s).is_ok());
  BoundCalculator b(*s);
  b.pcrlb_reset(10.0, 0.05, 0.5);
  const double prior = b.pcrlb_rms_m();
  EXPECT_NEAR(prior, 0.05 * std::sqrt(3.0), 1e-12);
  double prev = prior;
  int k = 0;
  while (s->step() && k++ < 30) {
    b.pcrlb_step(s->time(), s->ranges(), s->fixes(), s->truth());
    if (k > 3) {
      EXPECT_LE(b.pcrlb_rms_m(), prev * 1.0001);
    }
    prev = b.pcrlb_rms_m();
  }
  // With the motion prior the bound beats the snapshot one (sigma sqrt 3).
  EXPECT_LT(prev, 0.002 * std::sqrt(3.0));
  const auto& P = b.pcrlb_covariance();
  EXPECT_TRUE(P.isApprox(P.transpose()));
}

}  // namespace
}  // namespace comocap::sim
