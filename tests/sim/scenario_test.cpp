#include "sim/scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

namespace comocap::sim {
namespace {

// Two users with two points each, standing still for `duration` seconds.
MotionSet still_pair(double duration) {
  MotionSet m;
  m.times = {0.0, duration};
  const Vec3 pts[2][2] = {{{0.0, 1.7, 0.5}, {0.3, 1.0, 0.5}}, {{0.2, 1.6, -0.5}, {-0.3, 1.1, -0.5}}};
  for (int u = 0; u < 2; ++u) {
    MotionUser mu;
    mu.name = u == 0 ? "A" : "B";
    mu.points = {"head", "right_wrist"};
    for (int s = 0; s < 2; ++s)
      for (int k = 0; k < 2; ++k) mu.point_samples.push_back(pts[u][k]);
    m.users.push_back(mu);
  }
  return m;
}

Layout room4() {
  Layout l;
  EXPECT_TRUE(make_layout("room4", &l).is_ok());
  return l;
}

std::map<std::pair<uint32_t, uint32_t>, double> true_ranges(const Scenario& s) {
  std::map<std::pair<uint32_t, uint32_t>, double> out;
  const auto& ids = s.body_ids();
  const auto& truth = s.truth();
  for (size_t i = 0; i < ids.size(); ++i) {
    for (size_t e = 0; e < s.env_ids().size(); ++e)
      out[{ids[i], s.env_ids()[e]}] = (truth[i] - s.layout().transceivers[e].position).norm();
    for (size_t j = 0; j < ids.size(); ++j)
      if (j != i) out[{ids[i], ids[j]}] = (truth[i] - truth[j]).norm();
  }
  return out;
}

TEST(Scenario, RigIdsAndCounts) {
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(still_pair(1.0), room4(), ScenarioOptions(), &s).is_ok());
  EXPECT_EQ(s->rig().users().size(), 2u);
  EXPECT_EQ(s->rig().body_count(), 4u);
  EXPECT_EQ(s->rig().environment_count(), 4u);
  EXPECT_EQ(s->body_ids()[3], 201u);
  EXPECT_EQ(s->env_ids()[0], 1000u);
  EXPECT_EQ(s->cycles(), 121);
  ASSERT_TRUE(s->step());
  EXPECT_EQ(s->ranges().size(), 4u * 4u + 6u);  // body-env + all body pairs
}

TEST(Scenario, GaussianNoiseHasTheSetMeanAndSigma) {
  ScenarioOptions o;
  o.noise_sigma_m = 0.002;
  o.seed = 42;
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(still_pair(20.0), room4(), o, &s).is_ok());
  double sum = 0, sq = 0;
  long n = 0;
  std::map<std::pair<uint32_t, uint32_t>, double> truth;
  while (s->step()) {
    if (truth.empty()) truth = true_ranges(*s);
    for (const auto& m : s->ranges()) {
      const double e = m.range - truth.at({m.from, m.to});
      sum += e;
      sq += e * e;
      ++n;
      EXPECT_DOUBLE_EQ(m.sigma, 0.002);
    }
  }
  ASSERT_GT(n, 50000);
  const double mean = sum / n, sd = std::sqrt(sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 4.0 * 0.002 / std::sqrt(static_cast<double>(n)));
  EXPECT_NEAR(sd, 0.002, 0.002 * 0.02);
}

TEST(Scenario, NlosIsAlwaysLongerAndDropoutsHaveTheirRate) {
  ScenarioOptions o;
  o.noise_sigma_m = 0.0;
  o.nlos_probability = 0.2;
  o.nlos_mean_m = 0.1;
  o.dropout_probability = 0.1;
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(still_pair(10.0), room4(), o, &s).is_ok());
  long longer = 0, total = 0;
  double excess = 0;
  std::map<std::pair<uint32_t, uint32_t>, double> truth;
  while (s->step()) {
    if (truth.empty()) truth = true_ranges(*s);
    for (const auto& m : s->ranges()) {
      const double e = m.range - truth.at({m.from, m.to});
      EXPECT_GE(e, -1e-12);
      if (e > 1e-12) ++longer, excess += e;
      ++total;
    }
  }
  const auto& c = s->counters();
  EXPECT_EQ(static_cast<uint64_t>(total), c.ranges - c.dropouts);
  EXPECT_NEAR(static_cast<double>(c.dropouts) / c.ranges, 0.1, 0.01);
  EXPECT_NEAR(static_cast<double>(longer) / total, 0.2, 0.01);
  EXPECT_NEAR(excess / longer, 0.1, 0.005);
}

TEST(Scenario, SameSeedSameMeasurementsAndResetRepeats) {
  ScenarioOptions o;
  o.seed = 9;
  std::unique_ptr<Scenario> a, b;
  ASSERT_TRUE(Scenario::create(still_pair(0.5), room4(), o, &a).is_ok());
  ASSERT_TRUE(Scenario::create(still_pair(0.5), room4(), o, &b).is_ok());
  std::vector<double> first;
  while (a->step()) {
    ASSERT_TRUE(b->step());
    for (size_t i = 0; i < a->ranges().size(); ++i) {
      EXPECT_EQ(a->ranges()[i].range, b->ranges()[i].range);
      first.push_back(a->ranges()[i].range);
    }
  }
  a->reset();
  size_t k = 0;
  while (a->step())
    for (const auto& m : a->ranges()) EXPECT_EQ(m.range, first[k++]);
  EXPECT_EQ(k, first.size());
}

TEST(Scenario, PaperOcclusionMapping) {
  // room4: three of the four environment transceivers are dropped for every user.
  auto m4 = paper_occlusion_mask(2, 4);
  EXPECT_EQ(m4, (std::vector<unsigned char>{1, 0, 0, 0, 1, 0, 0, 0}));
  // paper2: the four user x tripod links, one kept.
  auto m2 = paper_occlusion_mask(2, 2);
  EXPECT_EQ(m2, (std::vector<unsigned char>{1, 0, 0, 0}));
  ScenarioOptions o;
  o.paper_occlusion = true;
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(still_pair(0.1), room4(), o, &s).is_ok());
  ASSERT_TRUE(s->step());
  for (const auto& m : s->ranges()) {
    if (m.to >= 1000) {
      EXPECT_EQ(m.to, 1000u);
    }
  }
  EXPECT_EQ(s->ranges().size(), 4u + 6u);
  EXPECT_EQ(s->counters().paper_occluded, 12u);
}

TEST(Scenario, GeometricOcclusionByCapsules) {
  MotionSet m = still_pair(0.1);
  // User A gets a vertical torso capsule of radius 0.1 m at x = 0, z = 0.
  MotionUser& a = m.users[0];
  a.joint_names = {"hips", "neck"};
  a.joint_samples = {{0, 0.8, 0}, {0, 1.5, 0}, {0, 0.8, 0}, {0, 1.5, 0}};
  a.capsules = {{0, 1, 0.1}};
  m.users[1].joint_names = {"hips", "neck"};
  m.users[1].joint_samples = {{5, 0.8, 5}, {5, 1.5, 5}, {5, 0.8, 5}, {5, 1.5, 5}};
  m.users[1].capsules = {{0, 1, 0.1}};
  ScenarioOptions o;
  o.geometric_occlusion = true;
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(m, room4(), o, &s).is_ok());
  ASSERT_TRUE(s->step());
  EXPECT_TRUE(s->blocked(Vec3(-1, 1.2, 0), Vec3(1, 1.2, 0)));      // straight through
  EXPECT_FALSE(s->blocked(Vec3(-1, 1.2, 0.3), Vec3(1, 1.2, 0.3)));  // passes in front
  EXPECT_FALSE(s->blocked(Vec3(-1, 2.0, 0), Vec3(1, 2.0, 0)));      // above the head
  // A transceiver on the surface (x = 0.11): outwards is free, through the body is blocked.
  EXPECT_FALSE(s->blocked(Vec3(0.11, 1.2, 0), Vec3(2, 1.2, 0)));
  EXPECT_TRUE(s->blocked(Vec3(0.11, 1.2, 0), Vec3(-2, 1.2, 0)));
  // CSV motion has no skeleton: geometric occlusion is refused.
  EXPECT_EQ(Scenario::create(still_pair(0.1), room4(), o, &s).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
}

TEST(Scenario, BroadcastStampsTimeOfFlight) {
  ScenarioOptions o;
  o.timing = Timing::Broadcast;
  o.noise_sigma_m = 0.0;
  o.rate_hz = 10.0;
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(still_pair(1.0), room4(), o, &s).is_ok());
  ASSERT_TRUE(s->step());
  ASSERT_TRUE(s->step());
  const auto truth = true_ranges(*s);
  EXPECT_EQ(s->ranges().size(), 2u * 4u * 4u + 4u * 3u);
  const double slot = 1.0 / (10.0 * 8.0);
  std::map<uint32_t, int> order;  // transmitter slot: body 0..3, env 4..7
  for (size_t i = 0; i < 4; ++i) order[s->body_ids()[i]] = static_cast<int>(i);
  for (size_t e = 0; e < 4; ++e) order[s->env_ids()[e]] = 4 + static_cast<int>(e);
  for (const auto& m : s->ranges()) {
    const double d = m.from >= 1000 ? truth.at({m.to, m.from}) : truth.at({m.from, m.to});
    EXPECT_NEAR(m.range, d, 1e-9);
    EXPECT_NEAR(m.time, 0.1 + order[m.from] * slot + d / 343.0, 1e-9);
  }
}

TEST(Scenario, HeadsetFixesAt90Hz) {
  ScenarioOptions o;
  o.headset = true;
  std::unique_ptr<Scenario> s;
  ASSERT_TRUE(Scenario::create(still_pair(2.0), room4(), o, &s).is_ok());
  double sq = 0;
  long n = 0;
  double last = -1;
  while (s->step()) {
    for (const auto& f : s->fixes()) {
      EXPECT_LE(f.time, s->time() + 1e-12);
      EXPECT_GE(f.time, last - 1e-12);
      last = f.time;
      EXPECT_TRUE(f.transceiver == 100u || f.transceiver == 200u);
      EXPECT_TRUE(f.covariance.isApprox(Mat3::Identity() * 1e-6));
      const Vec3 truth = f.transceiver == 100u ? Vec3(0.0, 1.7, 0.5) : Vec3(0.2, 1.6, -0.5);
      sq += (f.position - truth).squaredNorm();
      ++n;
    }
  }
  EXPECT_EQ(n, 2 * 181);  // t = 0, 1/90, ..., 2 s
  EXPECT_NEAR(std::sqrt(sq / (3.0 * n)), 0.001, 0.0001);
  ScenarioOptions no_head = o;
  no_head.headset_point = "helmet";
  EXPECT_EQ(Scenario::create(still_pair(2.0), room4(), no_head, &s).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
}

TEST(Scenario, BadOptionsRefused) {
  std::unique_ptr<Scenario> s;
  ScenarioOptions o;
  o.rate_hz = 0;
  EXPECT_FALSE(Scenario::create(still_pair(1.0), room4(), o, &s).is_ok());
  o = ScenarioOptions();
  o.nlos_probability = 2;
  EXPECT_FALSE(Scenario::create(still_pair(1.0), room4(), o, &s).is_ok());
  EXPECT_EQ(Scenario::create(still_pair(1.0), Layout(), ScenarioOptions(), &s).code(), COMOCAP_ERROR_NO_ENVIRONMENT);
  EXPECT_EQ(s, nullptr);
}

TEST(Geometry, SegmentDistance) {
  EXPECT_NEAR(segment_distance(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, 1, -1), Vec3(0.5, 1, 1)), 1.0, 1e-12);
  EXPECT_NEAR(segment_distance(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(3, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(segment_distance(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 2, 0), Vec3(1, 2, 0)), 2.0, 1e-12);
}

// A trajectory spanning 3e7 s at 120 Hz is 3.6e9 cycles: more than an int holds and than the
// limit; refused with the file's name, not wrapped into a negative count.
TEST(Scenario, CycleCountOverTheLimitRefused) {
  MotionSet m;
  ASSERT_TRUE(parse_trajectory_csv("0,A,head,0,1,0\n30000000,A,head,0,1,0\n", "long.csv", &m).is_ok());
  std::unique_ptr<Scenario> s;
  const Status st = Scenario::create(std::move(m), room4(), ScenarioOptions(), &s);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_INVALID_ARGUMENT) << st.message();
  EXPECT_EQ(st.message(), "long.csv: lasts 3e+07 s; at 120 Hz that is 3.6e+09 cycles, more than the limit of 1000000000");
  EXPECT_EQ(s, nullptr);
  // Just under the limit at the highest rate: accepted, with the count exact.
  ASSERT_TRUE(parse_trajectory_csv("0,A,head,0,1,0\n99999.9999,A,head,0,1,0\n", "long.csv", &m).is_ok());
  ScenarioOptions o;
  o.rate_hz = 10000.0;
  ASSERT_TRUE(Scenario::create(std::move(m), room4(), o, &s).is_ok());
  EXPECT_EQ(s->cycles(), 999999999 + 1);
}

}  // namespace
}  // namespace comocap::sim
