// Transmitter scheduling by expected information gain: the gain formula by hand, the greedy's
// choices and diminishing returns, agreement with an exact brute-force pick on small rigs, bad
// requests, and no heap allocation per call.
#include "filter/schedule.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>

#include "common/counting_new.hpp"
#include "filter/tracker.hpp"
#include "lab/filter_scene.hpp"

namespace comocap::filter {
namespace {

constexpr double kSigma = 0.002;

// Two users of two transceivers and two anchors, every body transceiver set with its own
// isotropic sigma (no cross-covariance yet), so that the gain is a sum of closed forms.
struct Toy {
  testing::Scene scene;
  testing::Truth truth;
  std::unique_ptr<Tracker> tracker;
};

Toy make_toy(const std::vector<double>& body_sigmas, Method method = Method::Comocap, double anchor_sigma = 0.0) {
  Toy t;
  t.scene = testing::make_scene(2, 2, 0);
  const Vec3 anchors[2] = {{-3, 0.2, -3}, {3, 2.5, 3}};
  for (int e = 0; e < 2; ++e) {
    TransceiverDesc d;
    d.id = static_cast<uint32_t>(1000 + e);
    d.position = anchors[e];
    d.position_sigma = anchor_sigma;
    t.scene.rig.add_transceiver(d);
    t.scene.env_ids.push_back(d.id);
    t.scene.env_pos.push_back(d.position);
  }
  t.truth = testing::initial_truth(t.scene);
  TrackerConfig c;
  c.method = method;
  c.default_range_sigma = kSigma;
  EXPECT_TRUE(Tracker::create(t.scene.rig, c, &t.tracker));
  for (size_t i = 0; i < t.scene.body_ids.size(); ++i) {
    EXPECT_TRUE(t.tracker->set_initial_state(t.scene.body_ids[i], t.truth.p[i], Vec3::Zero(), body_sigmas[i], 0.1));
  }
  return t;
}

double pair_term(double s) { return 0.5 * std::log1p(s / (kSigma * kSigma)); }

TEST(Schedule, GainFormulaByHandOnTwoUserToy) {
  const std::vector<double> sig = {0.01, 0.03, 0.02, 0.05};
  const double anchor_sigma = 0.004;
  Toy t = make_toy(sig, Method::Comocap, anchor_sigma);
  std::unique_ptr<Scheduler> s;
  ASSERT_TRUE(Scheduler::create(*t.tracker, &s));
  const double a2 = anchor_sigma * anchor_sigma;
  // Body 0 fires: heard by the three other bodies and both anchors; isotropic, so any direction.
  double hand = 0.0;
  for (int j = 1; j < 4; ++j) hand += pair_term(sig[0] * sig[0] + sig[static_cast<size_t>(j)] * sig[static_cast<size_t>(j)]);
  hand += 2.0 * pair_term(sig[0] * sig[0] + a2);
  double g = 0.0;
  ASSERT_TRUE(s->firing_gain(t.scene.body_ids[0], kSigma, GainModel::Sum, &g));
  EXPECT_NEAR(g, hand, 1e-9 * hand);
  // An anchor fires: heard by the four bodies only (room-to-room carries nothing).
  hand = 0.0;
  for (int j = 0; j < 4; ++j) hand += pair_term(sig[static_cast<size_t>(j)] * sig[static_cast<size_t>(j)] + a2);
  ASSERT_TRUE(s->firing_gain(t.scene.env_ids[1], kSigma, GainModel::Sum, &g));
  EXPECT_NEAR(g, hand, 1e-9 * hand);
  // Another sigma: R enters as sigma^2.
  hand = 0.0;
  for (int j = 0; j < 4; ++j) hand += 0.5 * std::log1p((sig[static_cast<size_t>(j)] * sig[static_cast<size_t>(j)] + a2) / 1e-4);
  ASSERT_TRUE(s->firing_gain(t.scene.env_ids[1], 0.01, GainModel::Sum, &g));
  EXPECT_NEAR(g, hand, 1e-9 * hand);
  // The chain model: a room transmitter's position is fixed, so its terms do not interact and
  // the chain equals the sum; a body transmitter's terms share its error, so the chain is less.
  double chain = 0.0, sum = 0.0;
  ASSERT_TRUE(s->firing_gain(t.scene.env_ids[1], kSigma, GainModel::Chain, &chain));
  ASSERT_TRUE(s->firing_gain(t.scene.env_ids[1], kSigma, GainModel::Sum, &sum));
  EXPECT_NEAR(chain, sum, 1e-9 * sum);
  for (uint32_t id : t.scene.body_ids) {
    ASSERT_TRUE(s->firing_gain(id, kSigma, GainModel::Chain, &chain));
    ASSERT_TRUE(s->firing_gain(id, kSigma, GainModel::Sum, &sum));
    EXPECT_LT(chain, sum) << id;
    EXPECT_GT(chain, 0.0) << id;
  }
  // The chain by hand for body 0: receivers in rig order (101, 200, 201, 1000, 1001); each term
  // uses the transmitter's variance along the line after the ranges before it, each range
  // folded in with the receiver's variance along the line added to the noise.
  const double r = kSigma * kSigma;
  Mat3 p0 = Mat3::Identity() * (sig[0] * sig[0]);
  std::vector<std::pair<Vec3, double>> receivers;  // position, isotropic variance
  for (size_t j = 1; j < 4; ++j) receivers.push_back({t.truth.p[j], sig[j] * sig[j]});
  for (const Vec3& e : t.scene.env_pos) receivers.push_back({e, a2});
  double by_hand = 0.0;
  for (const auto& [pos, var] : receivers) {
    const Vec3 u = (pos - t.truth.p[0]).normalized();
    const double qt = u.dot(p0 * u);
    by_hand += 0.5 * std::log1p((qt + var) / r);
    const Vec3 k = p0 * u;
    p0 -= k * k.transpose() / (qt + var + r);
  }
  ASSERT_TRUE(s->firing_gain(t.scene.body_ids[0], kSigma, GainModel::Chain, &chain));
  EXPECT_NEAR(chain, by_hand, 1e-9 * by_hand);
}

// After an update the covariances are anisotropic and correlated within a user: the gain must
// use u^T Cov(p_tx - p_rx) u with the tracker's relative() covariance along the estimates' line.
TEST(Schedule, GainUsesRelativeCovarianceAlongTheLine) {
  Toy t = make_toy({0.05, 0.05, 0.05, 0.05});
  std::mt19937_64 rng(5);
  auto ranges = testing::all_ranges(t.scene, t.truth, 0.01, kSigma, rng);
  for (const auto& m : ranges) ASSERT_TRUE(t.tracker->push_range(m));
  ASSERT_TRUE(t.tracker->advance(0.01));
  std::unique_ptr<Scheduler> s;
  ASSERT_TRUE(Scheduler::create(*t.tracker, &s));
  const uint32_t tx = t.scene.body_ids[1];
  double hand = 0.0;
  std::vector<uint32_t> all = t.scene.body_ids;
  all.insert(all.end(), t.scene.env_ids.begin(), t.scene.env_ids.end());
  for (uint32_t rx : all) {
    if (rx == tx) continue;
    Vec3 offset;
    Mat3 cov;
    ASSERT_TRUE(t.tracker->relative(tx, rx, &offset, &cov));
    const Vec3 u = offset.normalized();
    hand += pair_term(u.dot(cov * u));
  }
  double g = 0.0;
  ASSERT_TRUE(s->firing_gain(tx, kSigma, GainModel::Sum, &g));
  EXPECT_NEAR(g, hand, 1e-9 * hand);
  // The intra-user pair is correlated: its relative variance is below the sum of the marginals.
  Vec3 offset;
  Mat3 rel;
  ASSERT_TRUE(t.tracker->relative(t.scene.body_ids[0], t.scene.body_ids[1], &offset, &rel));
  TransceiverEstimate e0, e1;
  ASSERT_TRUE(t.tracker->estimate(t.scene.body_ids[0], &e0));
  ASSERT_TRUE(t.tracker->estimate(t.scene.body_ids[1], &e1));
  const Vec3 u = offset.normalized();
  EXPECT_LT(u.dot(rel * u), u.dot((e0.covariance + e1.covariance) * u));
}

TEST(Schedule, MostUncertainTransceiverIsChosenFirst) {
  for (int which = 0; which < 4; ++which) {
    std::vector<double> sig(4, 0.01);
    sig[static_cast<size_t>(which)] = 0.2;
    Toy t = make_toy(sig);
    std::unique_ptr<Scheduler> s;
    ASSERT_TRUE(Scheduler::create(*t.tracker, &s));
    ScheduleRequest r;
    r.slots = 1;
    ScheduledFiring f[1];
    ASSERT_TRUE(s->choose(r, f, 1));
    EXPECT_EQ(f[0].id, t.scene.body_ids[static_cast<size_t>(which)]);
    double g = 0.0;
    ASSERT_TRUE(s->firing_gain(f[0].id, kSigma, GainModel::Chain, &g));
    EXPECT_NEAR(f[0].gain, g, 1e-12 * g);
  }
}

TEST(Schedule, DiminishingReturns) {
  // One very uncertain transceiver: it is fired first, and once its ranges are folded in the
  // next slot goes to the next most uncertain one instead of the same transmitter again.
  Toy t = make_toy({0.01, 0.2, 0.02, 0.05});
  std::unique_ptr<Scheduler> s;
  ASSERT_TRUE(Scheduler::create(*t.tracker, &s));
  ScheduleRequest r;
  r.slots = 3;
  ScheduledFiring f[3];
  ASSERT_TRUE(s->choose(r, f, 3));
  EXPECT_EQ(f[0].id, t.scene.body_ids[1]);
  EXPECT_EQ(f[1].id, t.scene.body_ids[3]);
  EXPECT_NE(f[2].id, f[1].id);
  EXPECT_GT(f[0].gain, f[1].gain);
  EXPECT_GE(f[1].gain, f[2].gain);
  // The same transmitter is repeated when it is the only candidate, at a falling gain.
  const uint32_t only = t.scene.body_ids[2];
  r.candidates = &only;
  r.candidate_count = 1;
  ASSERT_TRUE(s->choose(r, f, 3));
  for (int k = 0; k < 3; ++k) EXPECT_EQ(f[k].id, only);
  EXPECT_GT(f[0].gain, f[1].gain);
  EXPECT_GT(f[1].gain, f[2].gain);
  // A candidate list restricts the choice.
  const uint32_t two[2] = {t.scene.body_ids[0], t.scene.env_ids[0]};
  r.candidates = two;
  r.candidate_count = 2;
  r.slots = 1;
  ASSERT_TRUE(s->choose(r, f, 1));
  EXPECT_TRUE(f[0].id == two[0] || f[0].id == two[1]);
}

TEST(Schedule, UninitialisedTransceiverIsHeardFirst) {
  testing::Scene scene = testing::make_scene(2, 2, 3);
  testing::Truth truth = testing::initial_truth(scene);
  TrackerConfig c;
  std::unique_ptr<Tracker> tracker;
  ASSERT_TRUE(Tracker::create(scene.rig, c, &tracker));
  for (size_t i = 0; i < 3; ++i) ASSERT_TRUE(tracker->set_initial_state(scene.body_ids[i], truth.p[i], Vec3::Zero(), 0.05, 0.1));
  std::unique_ptr<Scheduler> s;
  ASSERT_TRUE(Scheduler::create(*tracker, &s));
  ScheduleRequest r;
  r.slots = 2;
  ScheduledFiring f[2];
  ASSERT_TRUE(s->choose(r, f, 2));
  EXPECT_EQ(f[0].id, scene.body_ids[3]);
  EXPECT_NE(f[1].id, scene.body_ids[3]);  // once heard by all, it is no longer the best
}

// ---- exact brute force: 0.5 log det(I + H P H^T / R) with the tracker's full covariance --------

struct Exact {
  const Tracker& t;
  std::vector<uint32_t> all;
  double r;
  Eigen::MatrixXd P;  // positions of body transceivers, rig order
  double gain(const std::vector<uint32_t>& firings) const {
    std::vector<Eigen::RowVectorXd> rows;
    const Eigen::Index nb = P.rows() / 3;
    for (uint32_t tx : firings) {
      for (uint32_t rx : all) {
        const int bt = t.body_index(tx), br = t.body_index(rx);
        if (rx == tx || (bt < 0 && br < 0)) continue;
        TransceiverEstimate et, er;
        t.estimate(tx, &et);
        t.estimate(rx, &er);
        const Vec3 u = (er.position - et.position).normalized();
        Eigen::RowVectorXd h = Eigen::RowVectorXd::Zero(3 * nb);
        if (bt >= 0) h.segment<3>(3 * bt) = -u.transpose();
        if (br >= 0) h.segment<3>(3 * br) = u.transpose();
        rows.push_back(h);
      }
    }
    Eigen::MatrixXd H(static_cast<Eigen::Index>(rows.size()), 3 * nb);
    for (size_t i = 0; i < rows.size(); ++i) H.row(static_cast<Eigen::Index>(i)) = rows[i];
    Eigen::MatrixXd S = H * P * H.transpose();
    S.diagonal().array() += r;
    Eigen::LLT<Eigen::MatrixXd> llt(S);
    const double logdet = 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
    return 0.5 * (logdet - static_cast<double>(H.rows()) * std::log(r));
  }
};

Exact make_exact(const Tracker& t, const testing::Scene& scene) {
  Exact e{t, scene.body_ids, kSigma * kSigma, Eigen::MatrixXd()};
  e.all.insert(e.all.end(), scene.env_ids.begin(), scene.env_ids.end());
  const Eigen::MatrixXd full = t.covariance();
  const Eigen::Index nb = full.rows() / 6;
  e.P.resize(3 * nb, 3 * nb);
  for (Eigen::Index a = 0; a < nb; ++a)
    for (Eigen::Index b = 0; b < nb; ++b) e.P.block<3, 3>(3 * a, 3 * b) = full.block<3, 3>(6 * a, 6 * b);
  return e;
}

// A small rig (2 users x 3, 3 anchors) with uneven uncertainty: random initial sigmas in
// [0.005, max_sigma], then one step of a random subset of ranges, so covariances are anisotropic
// and correlated. dominant >= 0: that body transceiver starts at 0.3 m instead.
struct Case {
  testing::Scene scene;
  std::unique_ptr<Tracker> tracker;
};

Case make_case(uint64_t seed, Method method, double max_sigma, int dominant) {
  Case c;
  c.scene = testing::make_scene(2, 3, 3);
  testing::Truth truth = testing::initial_truth(c.scene);
  TrackerConfig cfg;
  cfg.method = method;
  cfg.structure = Structure::Aggregate;
  cfg.default_range_sigma = kSigma;
  EXPECT_TRUE(Tracker::create(c.scene.rig, cfg, &c.tracker));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> sig(0.005, max_sigma), keep(0.0, 1.0);
  for (size_t i = 0; i < c.scene.body_ids.size(); ++i) {
    const double sigma = static_cast<int>(i) == dominant ? 0.3 : sig(rng);
    EXPECT_TRUE(c.tracker->set_initial_state(c.scene.body_ids[i], truth.p[i], Vec3::Zero(), sigma, 0.1));
  }
  for (const auto& m : testing::all_ranges(c.scene, truth, 0.01, kSigma, rng)) {
    if (keep(rng) < 0.3) {
      EXPECT_TRUE(c.tracker->push_range(m));
    }
  }
  EXPECT_TRUE(c.tracker->advance(0.01));
  return c;
}

std::vector<uint32_t> all_ids(const testing::Scene& s) {
  std::vector<uint32_t> v = s.body_ids;
  v.insert(v.end(), s.env_ids.begin(), s.env_ids.end());
  return v;
}

struct Agreement {
  int cases = 0, first_agree = 0, plan_agree = 0;
  double first_worst = 1.0, plan_worst = 1.0;  // exact gain of the greedy's choice / exact best
};

// Greedy first pick and two-slot plan against the exact best single firing and best pair.
Agreement compare_with_exact(double max_sigma, bool dominant, GainModel model) {
  Agreement a;
  for (Method method : {Method::Joint, Method::Comocap}) {
    for (uint64_t seed = 1; seed <= 20; ++seed) {
      Case c = make_case(seed, method, max_sigma, dominant ? static_cast<int>(seed % 6) : -1);
      std::unique_ptr<Scheduler> s;
      EXPECT_TRUE(Scheduler::create(*c.tracker, &s));
      const Exact exact = make_exact(*c.tracker, c.scene);
      const std::vector<uint32_t> ids = all_ids(c.scene);
      double best1 = -1.0, best2 = -1.0;
      for (size_t i = 0; i < ids.size(); ++i) {
        best1 = std::max(best1, exact.gain({ids[i]}));
        for (size_t j = i; j < ids.size(); ++j) best2 = std::max(best2, exact.gain({ids[i], ids[j]}));
      }
      ScheduleRequest r;
      r.slots = 2;
      r.model = model;
      ScheduledFiring f[2];
      EXPECT_TRUE(s->choose(r, f, 2));
      const double got1 = exact.gain({f[0].id}), got2 = exact.gain({f[0].id, f[1].id});
      ++a.cases;
      a.first_agree += got1 >= best1 * (1.0 - 1e-12);
      a.plan_agree += got2 >= best2 * (1.0 - 1e-12);
      a.first_worst = std::min(a.first_worst, got1 / best1);
      a.plan_worst = std::min(a.plan_worst, got2 / best2);
    }
  }
  return a;
}

// What is claimed, measured on 40 random small rigs per setting (joint and comocap trackers):
//  - the chain model's first pick is the exact best in most cases and never loses more than 10%
//    (one dominant uncertainty) or 15% (comparable uncertainties) of the exact best gain;
//  - the chain model agrees with the exact pick at least as often as the plain sum, whose terms
//    count a body transmitter's own error once per receiver;
//  - the two-slot greedy plan (per-transceiver marginals between firings) keeps at least 70% of
//    the exact best pair's gain; it is not claimed to be the exact best pair.
// The agreement counts are printed.
TEST(Schedule, AgreementWithExactBruteForce) {
  for (bool dominant : {true, false}) {
    const double max_sigma = dominant ? 0.05 : 0.15;
    const Agreement sum = compare_with_exact(max_sigma, dominant, GainModel::Sum);
    const Agreement chain = compare_with_exact(max_sigma, dominant, GainModel::Chain);
    for (const auto& [name, a] : {std::pair<const char*, const Agreement&>{"sum", sum}, {"chain", chain}}) {
      std::printf("%-10s %-5s first pick exact best %2d/%d (worst %.3f), two-slot plan exact best %2d/%d (worst %.3f)\n",
                  dominant ? "dominant" : "comparable", name, a.first_agree, a.cases, a.first_worst, a.plan_agree,
                  a.cases, a.plan_worst);
    }
    EXPECT_GE(chain.first_worst, dominant ? 0.90 : 0.85);
    EXPECT_GE(chain.first_agree, sum.first_agree);
    EXPECT_GT(2 * chain.first_agree, chain.cases);
    EXPECT_GE(chain.plan_worst, 0.70);
  }
}

// ---- bad requests ------------------------------------------------------------------------------

TEST(Schedule, BadRequestsReturnTheirCodesAndWriteNothing) {
  Toy t = make_toy({0.01, 0.2, 0.02, 0.05});
  std::unique_ptr<Scheduler> s;
  ASSERT_TRUE(Scheduler::create(*t.tracker, &s));
  const ScheduledFiring sentinel{77u, -3.0};
  ScheduledFiring f[3] = {sentinel, sentinel, sentinel};
  auto untouched = [&] {
    for (const auto& x : f)
      if (x.id != sentinel.id || x.gain != sentinel.gain) return false;
    return true;
  };
  const Eigen::VectorXd state_before = t.tracker->state();
  const Eigen::MatrixXd cov_before = t.tracker->covariance();

  ScheduleRequest r;
  r.slots = 0;
  Status st = s->choose(r, f, 3);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(st.message().find("slots"), std::string::npos) << st.message();

  r.slots = Scheduler::kMaxSlots + 1;
  EXPECT_EQ(s->choose(r, f, 3).code(), COMOCAP_ERROR_INVALID_ARGUMENT);

  r.slots = 2;
  const uint32_t unknown[2] = {t.scene.body_ids[0], 424242u};
  r.candidates = unknown;
  r.candidate_count = 2;
  st = s->choose(r, f, 3);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_UNKNOWN_ID);
  EXPECT_NE(st.message().find("candidates[1]"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("424242"), std::string::npos) << st.message();

  const uint32_t dup[3] = {t.scene.body_ids[0], t.scene.env_ids[0], t.scene.body_ids[0]};
  r.candidates = dup;
  r.candidate_count = 3;
  st = s->choose(r, f, 3);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_DUPLICATE_ID);
  EXPECT_NE(st.message().find("candidates[2]"), std::string::npos) << st.message();

  r.candidates = nullptr;
  r.candidate_count = 2;
  EXPECT_EQ(s->choose(r, f, 3).code(), COMOCAP_ERROR_INVALID_ARGUMENT);

  r.candidate_count = 0;
  r.range_sigma = std::nan("");
  EXPECT_EQ(s->choose(r, f, 3).code(), COMOCAP_ERROR_NOT_FINITE);
  r.range_sigma = std::numeric_limits<double>::infinity();
  EXPECT_EQ(s->choose(r, f, 3).code(), COMOCAP_ERROR_NOT_FINITE);
  r.range_sigma = -0.002;
  EXPECT_EQ(s->choose(r, f, 3).code(), COMOCAP_ERROR_SIGMA_INVALID);
  r.range_sigma = 50.0;
  EXPECT_EQ(s->choose(r, f, 3).code(), COMOCAP_ERROR_SIGMA_INVALID);

  r.range_sigma = 0.0;
  r.slots = 3;
  EXPECT_EQ(s->choose(r, f, 2).code(), COMOCAP_ERROR_SIZE_INSUFFICIENT);
  EXPECT_EQ(s->choose(r, nullptr, 3).code(), COMOCAP_ERROR_SIZE_INSUFFICIENT);

  EXPECT_TRUE(untouched());
  EXPECT_TRUE(t.tracker->state().isApprox(state_before));
  EXPECT_TRUE(t.tracker->covariance().isApprox(cov_before));

  // The same scheduler still answers a good request afterwards, and the same as a fresh one.
  ASSERT_TRUE(s->choose(r, f, 3));
  std::unique_ptr<Scheduler> fresh;
  ASSERT_TRUE(Scheduler::create(*t.tracker, &fresh));
  ScheduledFiring g[3];
  ASSERT_TRUE(fresh->choose(r, g, 3));
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(f[k].id, g[k].id);
    EXPECT_EQ(f[k].gain, g[k].gain);
  }
  double gain = 0.0;
  EXPECT_FALSE(s->firing_gain(424242u, kSigma, GainModel::Chain, &gain));
}

// ---- no heap allocation per call ---------------------------------------------------------------

TEST(Schedule, NoHeapAllocationPerCall) {
  for (Method method : {Method::MsComocap, Method::Joint}) {
    testing::Scene scene = testing::make_scene(3, 13, 4);
    testing::Truth truth = testing::initial_truth(scene);
    TrackerConfig c;
    c.method = method;
    std::unique_ptr<Tracker> tracker;
    ASSERT_TRUE(Tracker::create(scene.rig, c, &tracker));
    // One transceiver left uninitialised, so that path is counted too.
    for (size_t i = 1; i < scene.body_ids.size(); ++i)
      ASSERT_TRUE(tracker->set_initial_state(scene.body_ids[i], truth.p[i], Vec3::Zero(), 0.02, 0.1));
    std::unique_ptr<Scheduler> s;
    ASSERT_TRUE(Scheduler::create(*tracker, &s));
    std::vector<uint32_t> some(scene.body_ids.begin(), scene.body_ids.begin() + 10);
    std::vector<ScheduledFiring> out(16);
    ScheduleRequest all_req, some_req;
    all_req.slots = 16;
    some_req.slots = 8;
    some_req.candidates = some.data();
    some_req.candidate_count = some.size();
    some_req.range_sigma = 0.003;
    some_req.model = GainModel::Sum;
    g_allocations = 0;
    g_counting = true;
    bool ok = true;
    for (int call = 0; call < 5; ++call) {
      ok = ok && s->choose(all_req, out.data(), out.size()).is_ok();
      ok = ok && s->choose(some_req, out.data(), out.size()).is_ok();
    }
    g_counting = false;
    EXPECT_TRUE(ok);
    EXPECT_EQ(g_allocations.load(), 0) << method_name(method);
  }
}

}  // namespace
}  // namespace comocap::filter
