// A running scenario does not allocate: every per-cycle buffer is reserved at creation.
// This binary replaces the global operator new to count allocations.
#include <gtest/gtest.h>

#include "lab/handshake.hpp"
#include "motion/motion.hpp"
#include "sim/scenario.hpp"
#include "common/counting_new.hpp"

namespace comocap::sim {
namespace {

void expect_no_allocation(const ScenarioOptions& options) {
  MotionSet m;
  ASSERT_TRUE(lab::cmu_handshake_motion(COMOCAP_SAMPLE_DATA_DIR "/mocap/cmu", default_placement(), 0.12, &m).is_ok());
  Layout l;
  ASSERT_TRUE(make_layout("room4", &l).is_ok());
  std::unique_ptr<Scenario> s;
  const long at_start = g_allocations.load();
  ASSERT_TRUE(Scenario::create(m, l, options, &s).is_ok());
  EXPECT_GT(g_allocations.load(), at_start);  // the counter sees the set-up's allocations
  ASSERT_TRUE(s->step());  // the first cycle may touch lazily created state
  const long before = g_allocations.load();
  size_t ranges = 0;
  while (s->step()) ranges += s->ranges().size();
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(ranges, 0u);
}

TEST(ScenarioAllocation, AllPairsWithEverything) {
  ScenarioOptions o;
  o.headset = true;
  o.geometric_occlusion = true;
  o.nlos_probability = 0.1;
  o.dropout_probability = 0.1;
  expect_no_allocation(o);
}

TEST(ScenarioAllocation, Broadcast) {
  ScenarioOptions o;
  o.timing = Timing::Broadcast;
  o.headset = true;
  o.paper_occlusion = true;
  expect_no_allocation(o);
}

}  // namespace
}  // namespace comocap::sim
