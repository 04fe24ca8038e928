// The measurement queue and stepper on its own (measurement_queue.hpp): the steps it cuts from
// the unsorted queue (partitioned, then sorted after a few steps) are those of the sorted queue,
// in the same order, and validation and the pending limit are the queue's.
#include "filter/measurement_queue.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include "lab/filter_scene.hpp"

namespace comocap::filter {
namespace {

struct Cut {
  double start;
  std::vector<uint64_t> ranges;  // the ranges' push order (seq), sorted
  size_t fixes;
};

std::vector<Cut> cut_steps(const Rig& rig, const FilterState& state, const TrackerConfig& c,
                           const std::vector<RangeMeasurement>& ms, bool sorted, double t) {
  MeasurementQueue q;
  q.reset(&rig, &c, &state);
  for (const RangeMeasurement& m : ms) EXPECT_TRUE(q.push_range(m, std::numeric_limits<double>::quiet_NaN()));
  std::vector<Cut> cuts;
  q.begin(sorted);
  StepSpan s;
  while (q.next_step(t, &s)) {
    Cut cut{s.start, {}, s.f_end - s.f_begin};
    // The push order of a range: its index in `ms` (time and range identify it here).
    for (size_t i = s.r_begin; i < s.r_end; ++i) {
      const RangeMeasurement& m = q.ranges()[i].m;
      const auto it = std::find_if(ms.begin(), ms.end(), [&m](const RangeMeasurement& o) {
        return o.time == m.time && o.range == m.range && o.from == m.from && o.to == m.to;
      });
      cut.ranges.push_back(static_cast<uint64_t>(it - ms.begin()));
    }
    std::sort(cut.ranges.begin(), cut.ranges.end());
    cuts.push_back(cut);
  }
  q.finish();
  EXPECT_EQ(q.pending(), static_cast<size_t>(std::count_if(ms.begin(), ms.end(), [t](const RangeMeasurement& m) { return m.time > t; })));
  return cuts;
}

TEST(MeasurementQueue, PartitionedStepsAreTheSortedOnes) {
  testing::Scene sc = testing::make_scene(2, 3, 4);
  FilterState state;
  state.build(sc.rig);
  state.allocate();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> when(0.0, 0.2);
  for (double window : {0.0, 0.01}) {
    TrackerConfig c;
    c.group_window = window;
    std::vector<RangeMeasurement> ms;
    for (int k = 0; k < 200; ++k) {
      RangeMeasurement m;
      m.from = sc.body_ids[static_cast<size_t>(k) % sc.body_ids.size()];
      m.to = sc.env_ids[static_cast<size_t>(k) % sc.env_ids.size()];
      m.time = std::round(when(rng) * 400.0) / 400.0;  // shared times, out of order
      m.range = 1.0 + 0.001 * k;
      m.sigma = 0.002;
      ms.push_back(m);
    }
    const std::vector<Cut> sorted = cut_steps(sc.rig, state, c, ms, true, 0.15);
    const std::vector<Cut> partitioned = cut_steps(sc.rig, state, c, ms, false, 0.15);
    ASSERT_EQ(sorted.size(), partitioned.size()) << window;
    ASSERT_GT(sorted.size(), 8u);  // past the partitioned steps, into the sorted rest
    for (size_t i = 0; i < sorted.size(); ++i) {
      EXPECT_EQ(sorted[i].start, partitioned[i].start) << i;
      EXPECT_EQ(sorted[i].ranges, partitioned[i].ranges) << i;
      if (i > 0) {
        EXPECT_GT(sorted[i].start, sorted[i - 1].start + window);
      }
    }
  }
}

TEST(MeasurementQueue, RefusesAndCountsWhatItCannotHold) {
  testing::Scene sc = testing::make_scene(1, 2, 4);
  FilterState state;
  state.build(sc.rig);
  state.allocate();
  TrackerConfig c;
  c.max_pending = 2;
  MeasurementQueue q;
  q.reset(&sc.rig, &c, &state);
  RangeMeasurement m;
  m.from = sc.body_ids[0];
  m.to = sc.env_ids[0];
  m.time = 1.0;
  m.range = 2.0;
  m.sigma = 0.002;
  EXPECT_TRUE(q.push_range(m, 1.0));
  RangeMeasurement old = m;
  old.time = 1.0 - c.time_tolerance - 0.01;
  EXPECT_EQ(q.push_range(old, 1.0).code(), COMOCAP_ERROR_TIME_BACKWARDS);
  RangeMeasurement env = m;
  env.from = sc.env_ids[1];
  EXPECT_EQ(q.push_range(env, 1.0).code(), COMOCAP_ERROR_ENVIRONMENT_PAIR);
  EXPECT_TRUE(q.push_range(m, 1.0));
  EXPECT_EQ(q.push_range(m, 1.0).code(), COMOCAP_ERROR_QUEUE_FULL);
  EXPECT_EQ(q.pending(), 2u);
  EXPECT_EQ(q.take_refused(), 3u);
  EXPECT_EQ(q.take_refused(), 0u);
  RangeMeasurement dflt = m;
  dflt.flags = kRangeFlagDefaultSigma;
  dflt.sigma = 0.0;
  c.max_pending = 3;  // the queue reads the config it was given
  EXPECT_TRUE(q.push_range(dflt, 1.0));
  EXPECT_EQ(q.ranges().back().m.sigma, c.default_range_sigma);
}

}  // namespace
}  // namespace comocap::filter
