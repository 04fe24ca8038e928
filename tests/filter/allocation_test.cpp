// No heap allocation per measurement once the tracker runs: a counting global operator new
// watches push + advance after a warm-up, for every method and structure.
#include <gtest/gtest.h>

#include <algorithm>

#include "common/counting_new.hpp"
#include "filter/tracker.hpp"
#include "lab/filter_scene.hpp"

namespace comocap::filter {
namespace {

// How the ranges of a frame are stamped: all at the frame time (one step, positions only), or
// spread over the frame and pushed out of order, grouped into one step (the full update) or each
// its own step (the queue is partitioned, then sorted).
enum class Stamps { kFrameTime, kSpreadGrouped, kSpreadEach };

// The last parameter: reference workspaces (0: the default; 1: fewer than the references, so
// that they are marginalised in batches).
class NoAllocation : public ::testing::TestWithParam<std::tuple<Method, Structure, uint32_t, Stamps, uint32_t>> {};

TEST_P(NoAllocation, AfterWarmUp) {
  const auto [method, structure, threads, stamps, workspaces] = GetParam();
  testing::Scene s = testing::make_scene(3, 13, 4);
  testing::Truth truth = testing::initial_truth(s);
  TrackerConfig c;
  c.method = method;
  c.structure = structure;
  c.threads = threads;
  c.reference_workspaces = workspaces;
  c.process_noise_q = 1.0;
  c.max_reference_users = 1;  // ms-comocap chooses its reference users (3 users here)
  c.group_window = stamps == Stamps::kSpreadGrouped ? 0.01 : 0.0;
  std::unique_ptr<Tracker> t;
  ASSERT_TRUE(Tracker::create(s.rig, c, &t));
  std::mt19937_64 rng(3);
  // Measurements prepared up front: the test counts the tracker's allocations, not its own.
  std::vector<std::vector<RangeMeasurement>> frames;
  for (int f = 1; f <= 60; ++f) {
    testing::step_truth(&truth, 1.0, 0.01, rng);
    frames.push_back(testing::all_ranges(s, truth, f * 0.01, 0.002, rng));
    if (stamps != Stamps::kFrameTime) {
      auto& ms = frames.back();
      for (size_t i = 0; i < ms.size(); ++i) ms[i].time -= 1e-4 * static_cast<double>((i * 37) % 50);
      std::shuffle(ms.begin(), ms.end(), rng);
    }
    PositionFix fix;
    fix.time = f * 0.01;
    fix.transceiver = s.body_ids[0];
    fix.position = truth.p[0];
    fix.covariance = Mat3::Identity() * 1e-6;
    (void)fix;
  }
  long during = 0;
  for (int f = 1; f <= 60; ++f) {
    if (f == 21) {
      g_allocations = 0;
      g_counting = true;
    }
    for (const auto& m : frames[static_cast<size_t>(f - 1)]) ASSERT_TRUE(t->push_range(m));
    PositionFix fix;
    fix.time = f * 0.01;
    fix.transceiver = s.body_ids[0];
    fix.position = t->state().segment<3>(0);
    fix.covariance = Mat3::Identity() * 1e-6;
    ASSERT_TRUE(t->push_fix(fix));
    ASSERT_TRUE(t->advance(f * 0.01));
  }
  g_counting = false;
  during = g_allocations.load();
  EXPECT_EQ(during, 0) << method_name(method) << " allocated " << during << " times in 40 steps";
}

INSTANTIATE_TEST_SUITE_P(
    Methods, NoAllocation,
    ::testing::Values(std::make_tuple(Method::Joint, Structure::Aggregate, 0u, Stamps::kFrameTime, 0u),
                      std::make_tuple(Method::Comocap, Structure::Aggregate, 0u, Stamps::kFrameTime, 0u),
                      std::make_tuple(Method::MsComocap, Structure::Aggregate, 0u, Stamps::kFrameTime, 0u),
                      std::make_tuple(Method::Comocap, Structure::Decoupled, 0u, Stamps::kFrameTime, 0u),
                      std::make_tuple(Method::MsComocap, Structure::Decoupled, 0u, Stamps::kFrameTime, 0u),
                      std::make_tuple(Method::EnvOnly, Structure::Decoupled, 0u, Stamps::kFrameTime, 0u),
                      std::make_tuple(Method::Comocap, Structure::Decoupled, 2u, Stamps::kFrameTime, 0u),
                      std::make_tuple(Method::Joint, Structure::Aggregate, 0u, Stamps::kSpreadEach, 0u),
                      std::make_tuple(Method::MsComocap, Structure::Decoupled, 0u, Stamps::kSpreadGrouped, 0u),
                      std::make_tuple(Method::MsComocap, Structure::Decoupled, 0u, Stamps::kSpreadEach, 0u),
                      std::make_tuple(Method::Comocap, Structure::Decoupled, 2u, Stamps::kSpreadGrouped, 0u),
                      std::make_tuple(Method::Comocap, Structure::Decoupled, 0u, Stamps::kSpreadGrouped, 1u),
                      std::make_tuple(Method::Comocap, Structure::Decoupled, 2u, Stamps::kFrameTime, 1u)));

}  // namespace
}  // namespace comocap::filter
