// `comocap bench consistency`: a --quick run's JSON carries the fields docs/consistency.md
// promises; its seeds are disjoint from the design set's; the bounds are the chi-square bounds of an
// average of S independent chi-square(3) draws; every verdict follows from its figures by the
// documented rule; and the claims docs/consistency.md makes on the quick cases hold (all pairs:
// joint and env-only inside, comocap and ms-comocap not over-confident; broadcast: every method
// misses, env-only over-confident). A method outside its bounds elsewhere is reported by the
// command, not asserted here.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "common/run_tool.hpp"
#include "common/tool_json.hpp"

namespace {

using nlohmann::json;

// One --quick run for the tests of this file.
struct ConsistencyQuick {
  static constexpr const char* kArgs = "bench consistency --quick";
  static constexpr const char* kTag = "bench_consistency_quick";
};
using BenchConsistency = comocap::testing::SharedToolJson<ConsistencyQuick>;

const char* kMethods[] = {"comocap", "ms-comocap", "env-only", "joint"};

TEST_F(BenchConsistency, SeedsAreDisjointFromTheDesignSet) {
  // The design set as docs/consistency.md and docs/filter.md name it: bench paper seeds 1 and 2,
  // the Consistency unit test's 1000-1023, bench stress seeds 1-3.
  std::set<uint64_t> design = {1, 2, 3};
  for (uint64_t s = 1000; s <= 1023; ++s) design.insert(s);
  std::set<uint64_t> listed;
  for (const auto& d : j()["design_set"]) {
    for (uint64_t s = d["seeds"][0].get<uint64_t>(); s <= d["seeds"][1].get<uint64_t>(); ++s) listed.insert(s);
  }
  EXPECT_EQ(listed, design) << "the command's design set is the documented one";
  const auto& seeds = j()["seeds"];
  ASSERT_GE(seeds.size(), 5u) << "at least five seeds per case";
  std::set<uint64_t> distinct;
  for (const auto& s : seeds) {
    EXPECT_EQ(design.count(s.get<uint64_t>()), 0u) << "seed " << s << " is a design seed";
    distinct.insert(s.get<uint64_t>());
  }
  EXPECT_EQ(distinct.size(), seeds.size());
  for (const auto& c : j()["cases"]) EXPECT_EQ(c["seeds"], seeds) << c["name"];
}

TEST_F(BenchConsistency, QuickCasesAreEvaluationCases) {
  std::set<std::string> names;
  for (const auto& c : j()["cases"]) names.insert(c["name"].get<std::string>());
  EXPECT_EQ(names, (std::set<std::string>{"walkers3/8/all-pairs", "walkers3/8/broadcast", "cmu-pair/13/all-pairs"}));
  for (const auto& c : j()["cases"]) {
    const int users = c["users"].get<int>(), per = c["transceivers_per_user"].get<int>();
    EXPECT_EQ(c["body_transceivers"].get<int>(), users * per) << c["name"];
    EXPECT_EQ(c["environment_transceivers"].get<int>(), 4) << c["name"];
    if (c["motion"] == "walkers") {
      EXPECT_EQ(users, 3);
      EXPECT_EQ(per, 8) << "tools/comocap/data/upper_body_8.json";
      EXPECT_NEAR(c["duration_s"].get<double>(), 2.0, 1e-9);
    } else {
      EXPECT_EQ(c["motion"], "cmu-pair");
      EXPECT_EQ(users, 2);
      EXPECT_EQ(per, 13) << "the paper's full-body placement";
    }
    // 120 Hz, scored from 0.5 s.
    EXPECT_EQ(c["frames_scored"].get<long>(), std::lround(std::floor(c["duration_s"].get<double>() * 120.0 + 1e-6)) + 1 - 60)
        << c["name"];
    EXPECT_EQ(c["group_window_s"].get<double>(), c["timing"] == "broadcast" ? 1.0 / 120.0 : 0.0);
  }
}

TEST_F(BenchConsistency, BoundsAreThoseOfAnAverageOfIndependentChiSquare3) {
  // chi-square(15) quantiles 0.025 and 0.975 are 6.262 and 27.488 (tables); S = 5 seeds.
  ASSERT_EQ(j()["seeds"].size(), 5u);
  for (const auto& c : j()["cases"]) {
    EXPECT_NEAR(c["anees_bounds"][0].get<double>(), 6.262 / 5, 0.01 * 6.262 / 5) << c["name"];
    EXPECT_NEAR(c["anees_bounds"][1].get<double>(), 27.488 / 5, 0.005 * 27.488 / 5) << c["name"];
  }
}

TEST_F(BenchConsistency, EveryMethodHasItsFiguresAndItsVerdictFollowsFromThem) {
  for (const auto& c : j()["cases"]) {
    const double lo = c["anees_bounds"][0].get<double>(), hi = c["anees_bounds"][1].get<double>();
    const long values = c["frames_scored"].get<long>() * c["body_transceivers"].get<long>();
    for (const char* m : kMethods) {
      ASSERT_TRUE(c["methods"].contains(m)) << c["name"] << " " << m;
      const json& r = c["methods"][m];
      ASSERT_TRUE(r["run"].get<bool>()) << c["name"] << " " << m << ": every method runs on the quick cases";
      EXPECT_GT(r["rms_mm"].get<double>(), 0.0);
      EXPECT_EQ(r["unscored"].get<long>(), 0) << "every transceiver multilaterated before 0.5 s";
      EXPECT_EQ(r["anees_values"].get<long>() + r["anees_incomplete"].get<long>(), values);
      EXPECT_EQ(r["anees_incomplete"].get<long>(), 0) << c["name"] << " " << m;
      const double in = r["fraction_inside"].get<double>(), above = r["fraction_above"].get<double>(),
                   below = r["fraction_below"].get<double>();
      EXPECT_NEAR(in + above + below, 1.0, 1e-12);
      // The mean ANEES is the mean of the per-seed mean NEES (every seed scores the same values).
      double seed_mean = 0;
      for (const auto& v : r["nees_mean_per_seed"]) seed_mean += v.get<double>();
      seed_mean /= static_cast<double>(r["nees_mean_per_seed"].size());
      const double mean = r["nees_mean"].get<double>();
      EXPECT_NEAR(mean, seed_mean, 1e-9 * mean) << c["name"] << " " << m;
      // docs/consistency.md: inside = mean inside the bounds and at least 90 % of the ANEES inside;
      // otherwise missed: over-confident (mean above), conservative (below) or dispersed.
      const bool inside = mean >= lo && mean <= hi && in >= 0.90;
      EXPECT_EQ(r["inside"].get<bool>(), inside) << c["name"] << " " << m;
      EXPECT_EQ(r["verdict"].get<std::string>(),
                inside ? "inside"
                       : (mean > hi ? "missed: over-confident" : (mean < lo ? "missed: conservative" : "missed: dispersed")));
      EXPECT_GE(r["flagged_fraction"].get<double>(), 0.0);
      EXPECT_LE(r["flagged_fraction"].get<double>(), 1.0);
    }
  }
  // The summary counts them.
  int inside = 0, runs = 0;
  for (const auto& c : j()["cases"]) {
    for (const char* m : kMethods) {
      ++runs;
      inside += c["methods"][m]["inside"].get<bool>() ? 1 : 0;
    }
  }
  EXPECT_EQ(j()["summary"]["runs"].get<int>(), runs);
  EXPECT_EQ(j()["summary"]["inside"].get<int>(), inside);
  EXPECT_EQ(static_cast<int>(j()["summary"]["missed"].size()), runs - inside);
}

TEST_F(BenchConsistency, DocumentedClaimsHoldOnTheQuickCases) {
  // docs/consistency.md, "What is claimed": with all pairs, joint's and env-only's reported
  // covariance covers their error (inside), and comocap and ms-comocap (whose inter-user fusion
  // weight is a design choice) are at least not over-confident; the room frame stays anchored (no
  // unobservable flag). With broadcast timing every method misses, env-only over-confident.
  for (const auto& c : j()["cases"]) {
    for (const char* m : kMethods) {
      const json& r = c["methods"][m];
      const std::string what = c["name"].get<std::string>() + " " + m + ": NEES " + r["nees_mean"].dump() +
                               ", inside " + r["fraction_inside"].dump() + ", " + r["verdict"].get<std::string>();
      EXPECT_EQ(r["flagged_fraction"].get<double>(), 0.0) << what << ": four room transceivers heard";
      const std::string method = m;
      if (c["timing"] == "all-pairs") {
        if (method == "joint" || method == "env-only") {
          EXPECT_TRUE(r["inside"].get<bool>()) << what;
        } else {
          EXPECT_LE(r["nees_mean"].get<double>(), c["anees_bounds"][1].get<double>()) << what;
          EXPECT_LE(r["fraction_above"].get<double>(), 0.05) << what;
        }
      } else {
        EXPECT_FALSE(r["inside"].get<bool>()) << what;
        if (method == "env-only") {
          EXPECT_EQ(r["verdict"].get<std::string>(), "missed: over-confident") << what;
        }
      }
    }
  }
}

TEST_F(BenchConsistency, OneCaseRunsAloneWithTheSameFigures) {
  json one = comocap::testing::run_tool_json("bench consistency --case cmu-pair/13/all-pairs", "bench_consistency_one");
  ASSERT_FALSE(one.is_discarded());
  ASSERT_EQ(one["cases"].size(), 1u);
  json a = one["cases"][0], b;
  for (const auto& c : j()["cases"]) {
    if (c["name"] == a["name"]) b = c;
  }
  ASSERT_FALSE(b.is_null());
  for (json* x : {&a, &b}) {
    x->erase("tracker_seconds");
    for (const char* m : kMethods) (*x)["methods"][m].erase("tracker_seconds");
  }
  EXPECT_EQ(a, b) << "deterministic: the same case gives the same figures";
}

TEST_F(BenchConsistency, UnknownCaseIsRefused) {
  const comocap::testing::ToolRun r = comocap::testing::run_tool(
      "bench consistency --case walkers5/13/all-pairs --json " + ::testing::TempDir() +
                             "/comocap_consistency_bad.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("walkers3/13/all-pairs"), std::string::npos) << "it lists the cases: " << r.err;
}

}  // namespace
