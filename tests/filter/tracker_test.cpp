// The cooperative EKF: agreement with a dense textbook EKF, consistency (NEES), observability
// flags, initialisation, ordering and every kind of bad input.
#include "filter/tracker.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <map>
#include <vector>

#include "filter/motion_model.hpp"
#include "lab/filter_scene.hpp"
#include "lab/textbook_ekf.hpp"

namespace comocap::filter {
namespace {

using testing::all_ranges;
using testing::initial_truth;
using testing::make_scene;
using testing::Scene;
using testing::step_truth;
using testing::Truth;

TrackerConfig config_for(Method m, double q, Structure structure = Structure::Aggregate) {
  TrackerConfig c;
  c.method = m;
  c.structure = structure;
  c.process_noise_q = q;
  c.gate_chi2 = 0.0;
  return c;
}

void start_from(Tracker& t, lab::TextbookEkf* dense, const Scene& s, const Truth& truth, double ps, double vs) {
  for (size_t i = 0; i < s.body_ids.size(); ++i) {
    ASSERT_TRUE(t.set_initial_state(s.body_ids[i], truth.p[i], truth.v[i], ps, vs));
    if (dense) {
      dense->x.segment<3>(6 * static_cast<Eigen::Index>(i)) = truth.p[i];
      dense->x.segment<3>(6 * static_cast<Eigen::Index>(i) + 3) = truth.v[i];
      dense->P.block<3, 3>(6 * i, 6 * i) = Mat3::Identity() * ps * ps;
      dense->P.block<3, 3>(6 * i + 3, 6 * i + 3) = Mat3::Identity() * vs * vs;
    }
  }
}

class DenseAgreement : public ::testing::TestWithParam<std::tuple<Method, int>> {};

TEST_P(DenseAgreement, MatchesTextbookEkfTo1e9) {
  const auto [method, users] = GetParam();
  const double q = 1.0, dt = 0.01, sigma = 0.002;
  Scene s = make_scene(users, 3);
  Truth truth = initial_truth(s);
  std::unique_ptr<Tracker> t;
  ASSERT_TRUE(Tracker::create(s.rig, config_for(method, q), &t));
  lab::TextbookEkf dense(s, method, q);
  start_from(*t, &dense, s, truth, 0.01, 0.1);
  std::mt19937_64 rng(5);
  for (int f = 1; f <= 40; ++f) {
    step_truth(&truth, q, dt, rng);
    const auto ms = all_ranges(s, truth, f * dt, sigma, rng);
    for (const auto& m : ms) ASSERT_TRUE(t->push_range(m));
    ASSERT_TRUE(t->advance(f * dt));
    if (f > 1) dense.predict(dt);
    dense.step(ms);
  }
  EXPECT_LT((t->state() - dense.x).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((t->covariance() - dense.P).cwiseAbs().maxCoeff(), 1e-9 * dense.P.cwiseAbs().maxCoeff());
  EXPECT_TRUE(t->covariance().isApprox(dense.P, 1e-9));
}

INSTANTIATE_TEST_SUITE_P(Methods, DenseAgreement,
                         ::testing::Values(std::make_tuple(Method::Joint, 2), std::make_tuple(Method::Joint, 3),
                                           std::make_tuple(Method::Comocap, 2),
                                           std::make_tuple(Method::Comocap, 3)));

TEST(Tracker, ComocapEqualsJointForTwoUsersUpToOrder) {
  // With two users there is no reference-reference block: the paper's scheme is the joint EKF,
  // applied in the target-in-turn order. With linear measurements sequential scalar updates commute
  // exactly; a range is relinearised at the estimate left by the updates before it, so the order
  // changes each Jacobian by about e / r (e the estimate's error, r the range) and each update by
  // about e^2 / r: second order in the errors. Scaling every noise by s (range sigma, q by s^2,
  // the initial sigmas) scales e by s, so that difference by s^2, while a bookkeeping fault (a
  // range dropped, applied twice or with another sigma) changes the estimate in proportion to the
  // innovations, by s (one range a cycle given a sigma 5 % off: 9.5e-5 m and 5.4e-3 m/s apart, a
  // tenth of that at s = 0.1). Both runs below use the same draws (seed 9).
  auto run = [](double scale, double* dp, double* dv, double* err) {
    Scene s = make_scene(2, 4);
    Truth truth = initial_truth(s);
    const double q = scale * scale;
    std::unique_ptr<Tracker> a, b;
    ASSERT_TRUE(Tracker::create(s.rig, config_for(Method::Joint, q), &a));
    ASSERT_TRUE(Tracker::create(s.rig, config_for(Method::Comocap, q), &b));
    start_from(*a, nullptr, s, truth, 0.01 * scale, 0.1 * scale);
    start_from(*b, nullptr, s, truth, 0.01 * scale, 0.1 * scale);
    std::mt19937_64 rng(9);
    for (int f = 1; f <= 50; ++f) {
      step_truth(&truth, q, 0.01, rng);
      for (const auto& m : all_ranges(s, truth, f * 0.01, 0.002 * scale, rng)) {
        a->push_range(m);
        b->push_range(m);
      }
      a->advance(f * 0.01);
      b->advance(f * 0.01);
    }
    *dp = *dv = *err = 0;
    for (size_t i = 0; i < truth.p.size(); ++i) {
      const Eigen::Index o = 6 * static_cast<Eigen::Index>(i);
      *dp = std::max(*dp, (a->state() - b->state()).segment<3>(o).cwiseAbs().maxCoeff());
      *dv = std::max(*dv, (a->state() - b->state()).segment<3>(o + 3).cwiseAbs().maxCoeff());
      *err = std::max(*err, (a->state().segment<3>(o) - truth.p[i]).cwiseAbs().maxCoeff());
    }
    std::printf("noise scale %g: max |joint - comocap| %.3g m, %.3g m/s; joint's max position error %.3g m\n", scale, *dp,
                *dv, *err);
  };
  double dp = 0, dv = 0, err = 0, dp_small = 0, dv_small = 0, err_small = 0;
  run(1.0, &dp, &dv, &err);
  run(0.1, &dp_small, &dv_small, &err_small);
  // Sigma 2 mm: the error reaches e = 2.6 mm, so e^2 / (1 m) = 7e-6 m; measured 6.6e-6 m and
  // 1.6e-4 m/s (the velocity follows the position by the filter's velocity-to-position gain ratio,
  // about 25 /s here). Bounds three times that.
  ASSERT_LT(err, 0.005);
  EXPECT_LT(dp, 2e-5);
  EXPECT_LT(dv, 5e-4);
  // Second order: a tenth of the noise, about a hundredth of the difference (measured 1/190 and
  // 1/80); a first-order fault would give a tenth. The bound is between: 1/30.
  EXPECT_LT(dp_small, dp / 30);
  EXPECT_LT(dv_small, dv / 30);
}

// ---- lost lock ---------------------------------------------------------------------------------

class LostLock : public ::testing::TestWithParam<std::tuple<Method, Structure>> {};

TEST_P(LostLock, TransceiverThatJumpsIsReacquiredByMultilateration) {
  // At 1 s one transceiver's truth jumps 0.4 m (a tag knocked off, a swap, a capture glitch that
  // stays): every range of it is then 100 sigma off, the gate refuses them all, and a filter
  // without recovery keeps it where it was. With the default reacquire_after (0.2 s) the tracker
  // puts it back by multilateration from the ranges it heard while in doubt. The clean part of
  // the run (before the jump) must not trigger it.
  const auto [method, structure] = GetParam();
  const double q = 1.0, dt = 0.01, sigma = 0.002;
  auto run = [&, method = method, structure = structure](double reacquire_after, double* err_at_1_5,
                                                         double* err_end, double* nees_end, uint64_t* before,
                                                         uint64_t* after) {
    Scene s = make_scene(2, 4);
    Truth truth = initial_truth(s);
    TrackerConfig c = config_for(method, q, structure);
    c.gate_chi2 = 16.0;
    c.reacquire_after = reacquire_after;
    std::unique_ptr<Tracker> t;
    ASSERT_TRUE(Tracker::create(s.rig, c, &t));
    start_from(*t, nullptr, s, truth, 0.01, 0.1);
    std::mt19937_64 rng(31);
    for (int f = 1; f <= 250; ++f) {
      step_truth(&truth, q, dt, rng);
      if (f == 100) {
        *before = t->diagnostics().total_reacquired;
        truth.p[1] += Vec3(0.4, 0.0, 0.0);
      }
      for (const auto& m : all_ranges(s, truth, f * dt, sigma, rng)) ASSERT_TRUE(t->push_range(m));
      ASSERT_TRUE(t->advance(f * dt));
      TransceiverEstimate e;
      ASSERT_TRUE(t->estimate(s.body_ids[1], &e));
      ASSERT_TRUE(e.initialised);
      const Vec3 err = e.position - truth.p[1];
      if (f == 150) *err_at_1_5 = err.norm();
      if (f == 250) {
        *err_end = err.norm();
        *nees_end = err.dot(e.covariance.ldlt().solve(err));
      }
    }
    *after = t->diagnostics().total_reacquired;
  };
  double e15 = 0, e_end = 0, nees = 0;
  uint64_t before = 0, after = 0;
  run(0.0, &e15, &e_end, &nees, &before, &after);
  std::printf("%s, no recovery: error 0.5 s after the jump %.4f m, at 2.5 s %.4f m\n", method_name(method), e15, e_end);
  EXPECT_GT(e_end, 0.2) << "without recovery the gate keeps the transceiver where it was";
  EXPECT_EQ(after, 0u);
  run(0.2, &e15, &e_end, &nees, &before, &after);
  std::printf("%s, reacquire_after 0.2 s: error 0.5 s after the jump %.4f m, at 2.5 s %.4f m (NEES %.2f), "
              "reacquired %llu\n",
              method_name(method), e15, e_end, nees, static_cast<unsigned long long>(after));
  EXPECT_EQ(before, 0u) << "a clean run put a transceiver back";
  EXPECT_GE(after, 1u);
  EXPECT_LT(e15, 0.01) << "not back within 0.5 s";
  EXPECT_LT(e_end, 0.005);
  EXPECT_LT(nees, 16.27);  // chi-square(3) 99.9 %
}

INSTANTIATE_TEST_SUITE_P(Methods, LostLock,
                         ::testing::Values(std::make_tuple(Method::Comocap, Structure::Decoupled),
                                           std::make_tuple(Method::EnvOnly, Structure::Decoupled),
                                           std::make_tuple(Method::MsComocap, Structure::Decoupled),
                                           std::make_tuple(Method::Joint, Structure::Aggregate),
                                           std::make_tuple(Method::Comocap, Structure::Aggregate)));

// ---- consistency ------------------------------------------------------------------------------

// Wilson-Hilferty approximation of the chi-square quantile for k dof at standard-normal z.
double chi2_quantile(double k, double z) {
  const double c = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - c + z * std::sqrt(c), 3.0);
}

class Consistency : public ::testing::TestWithParam<std::tuple<Method, Structure>> {};

TEST_P(Consistency, AverageNeesInside95PercentBounds) {
  // Truth moves exactly as the PV model with the filter's q; M independent runs; the NEES of the
  // full state at the last step, averaged over runs, is chi-square with M * dim dof / M.
  const auto [method, structure] = GetParam();
  const double q = 1.0, dt = 0.01, sigma = 0.002, p0 = 0.01, v0 = 0.05;
  const int runs = 24, steps = 150;
  Scene s = make_scene(2, 4);
  const int dim = static_cast<int>(6 * s.body_ids.size());
  double nees_sum = 0.0;
  for (int run = 0; run < runs; ++run) {
    std::mt19937_64 rng(1000 + run);
    std::normal_distribution<double> nd;
    Truth truth = initial_truth(s);
    Truth start = truth;  // the filter starts at truth + a draw from its initial covariance
    for (size_t i = 0; i < start.p.size(); ++i) {
      start.p[i] += p0 * Vec3(nd(rng), nd(rng), nd(rng));
      start.v[i] += v0 * Vec3(nd(rng), nd(rng), nd(rng));
    }
    TrackerConfig c = config_for(method, q, structure);
    c.gate_chi2 = 16.0;
    std::unique_ptr<Tracker> t;
    ASSERT_TRUE(Tracker::create(s.rig, c, &t));
    start_from(*t, nullptr, s, start, p0, v0);
    for (int f = 1; f <= steps; ++f) {
      step_truth(&truth, q, dt, rng);
      for (const auto& m : all_ranges(s, truth, f * dt, sigma, rng)) t->push_range(m);
      t->advance(f * dt);
    }
    Eigen::VectorXd err(dim);
    for (size_t i = 0; i < s.body_ids.size(); ++i) {
      err.segment<3>(6 * static_cast<Eigen::Index>(i)) = t->state().segment<3>(6 * static_cast<Eigen::Index>(i)) - truth.p[i];
      err.segment<3>(6 * static_cast<Eigen::Index>(i) + 3) = t->state().segment<3>(6 * static_cast<Eigen::Index>(i) + 3) - truth.v[i];
    }
    nees_sum += err.dot(t->covariance().ldlt().solve(err));
  }
  const double k = static_cast<double>(runs) * dim;
  const double lo = chi2_quantile(k, -1.959964) / runs, hi = chi2_quantile(k, 1.959964) / runs;
  const double anees = nees_sum / runs;
  EXPECT_GT(anees, lo) << method_name(method);
  EXPECT_LT(anees, hi) << method_name(method);
  RecordProperty("anees", std::to_string(anees));
}

INSTANTIATE_TEST_SUITE_P(
    Methods, Consistency,
    ::testing::Values(std::make_tuple(Method::Joint, Structure::Aggregate),
                      std::make_tuple(Method::Comocap, Structure::Aggregate),
                      std::make_tuple(Method::MsComocap, Structure::Aggregate),
                      std::make_tuple(Method::EnvOnly, Structure::Aggregate),
                      std::make_tuple(Method::Comocap, Structure::Decoupled),
                      std::make_tuple(Method::MsComocap, Structure::Decoupled),
                      std::make_tuple(Method::EnvOnly, Structure::Decoupled)));

// ---- prediction to a display time (locate) ---------------------------------------------------------

// locate() carries the estimate forward by the PV model: at the tracker's time it is estimate()
// and relative() exactly; 50 ms ahead (five steps of this scene, a few display frames) the
// truth, moved on by the same model, is inside the predicted covariance: the average NEES of one
// body's position and of one inter-user vector over independent runs lies in its 99 % bounds
// (joint, the exact EKF), and is not above them for the decoupled comocap. 100 runs, seeds
// 3000-3099 (apart from the Consistency test's), and 99 % rather than 95 % bounds because four
// averages are checked at once (a 24-run draft of this test saw joint's relative ANEES at 1.81,
// below its 95 % bound, p = 0.003; 200 runs gave 3.00, and 2.86 for comocap: in bounds).
class Locate : public ::testing::TestWithParam<std::tuple<Method, Structure>> {};

TEST_P(Locate, PredictionCoversItsErrorAndEqualsTheEstimateNow) {
  const auto [method, structure] = GetParam();
  const double q = 1.0, dt = 0.01, sigma = 0.002, p0 = 0.01, v0 = 0.05;
  const int runs = 100, steps = 150, ahead = 5;
  Scene s = make_scene(2, 4);
  double nees_body = 0.0, nees_rel = 0.0;
  for (int run = 0; run < runs; ++run) {
    std::mt19937_64 rng(3000 + run);
    std::normal_distribution<double> nd;
    Truth truth = initial_truth(s);
    Truth start = truth;
    for (size_t i = 0; i < start.p.size(); ++i) {
      start.p[i] += p0 * Vec3(nd(rng), nd(rng), nd(rng));
      start.v[i] += v0 * Vec3(nd(rng), nd(rng), nd(rng));
    }
    std::unique_ptr<Tracker> t;
    ASSERT_TRUE(Tracker::create(s.rig, config_for(method, q, structure), &t));
    start_from(*t, nullptr, s, start, p0, v0);
    for (int f = 1; f <= steps; ++f) {
      step_truth(&truth, q, dt, rng);
      for (const auto& m : all_ranges(s, truth, f * dt, sigma, rng)) t->push_range(m);
      ASSERT_TRUE(t->advance(f * dt));
    }
    const uint32_t a = s.body_ids[0], b = s.body_ids[5];  // user 0's first, user 1's second
    // Now: exactly the estimate and the relative vector.
    TransceiverEstimate now, loc;
    ASSERT_TRUE(t->estimate(a, &now));
    ASSERT_TRUE(t->locate(a, t->time(), &loc));
    EXPECT_EQ(loc.position, now.position);
    EXPECT_EQ(loc.covariance, now.covariance);
    Vec3 off_now, off_loc;
    Mat3 cov_now, cov_loc;
    ASSERT_TRUE(t->relative(a, b, &off_now, &cov_now));
    ASSERT_TRUE(t->locate_relative(a, b, t->time(), &off_loc, &cov_loc));
    EXPECT_EQ(off_loc, off_now);
    EXPECT_LT((cov_loc - cov_now).norm(), 1e-18);
    // Ahead: the truth moves on by the model; the tracker does not (it is only asked).
    const double at = t->time() + ahead * dt;
    ASSERT_TRUE(t->locate(a, at, &loc));
    ASSERT_TRUE(t->locate_relative(a, b, at, &off_loc, &cov_loc));
    for (int f = 0; f < ahead; ++f) step_truth(&truth, q, dt, rng);
    const Vec3 e = loc.position - truth.p[0];
    nees_body += e.dot(loc.covariance.ldlt().solve(e));
    const Vec3 er = off_loc - (truth.p[5] - truth.p[0]);
    nees_rel += er.dot(cov_loc.ldlt().solve(er));
    EXPECT_DOUBLE_EQ(t->time(), steps * dt);  // locate changed nothing
  }
  const double k = 3.0 * runs;
  const double lo = chi2_quantile(k, -2.575829) / runs, hi = chi2_quantile(k, 2.575829) / runs;
  const double body = nees_body / runs, rel = nees_rel / runs;
  EXPECT_LT(body, hi) << method_name(method) << ": position predicted 50 ms ahead";
  EXPECT_LT(rel, hi) << method_name(method) << ": inter-user vector predicted 50 ms ahead";
  if (method == Method::Joint) {  // the exact EKF: not conservative either
    EXPECT_GT(body, lo);
    EXPECT_GT(rel, lo);
  }
  RecordProperty("anees_body", std::to_string(body));
  RecordProperty("anees_relative", std::to_string(rel));
}

INSTANTIATE_TEST_SUITE_P(Methods, Locate,
                         ::testing::Values(std::make_tuple(Method::Joint, Structure::Aggregate),
                                           std::make_tuple(Method::Comocap, Structure::Decoupled)));

// ---- the decoupled structure ---------------------------------------------------------------------

TEST(Decoupled, OneUserEqualsTheDenseBatchEkf) {
  // With one user there is no reference: the decoupled step is the textbook batch EKF (every range
  // of a step linearised at the prediction, S = H P H^T + R, K = P H^T S^-1, Joseph form).
  const double q = 1.0, dt = 0.01, sigma = 0.002;
  Scene s = make_scene(1, 5);
  Truth truth = initial_truth(s);
  std::unique_ptr<Tracker> t;
  ASSERT_TRUE(Tracker::create(s.rig, config_for(Method::Comocap, q, Structure::Decoupled), &t));
  lab::TextbookEkf dense(s, Method::Joint, q);
  start_from(*t, &dense, s, truth, 0.01, 0.1);
  std::mt19937_64 rng(21);
  for (int f = 1; f <= 30; ++f) {
    step_truth(&truth, q, dt, rng);
    const auto ms = all_ranges(s, truth, f * dt, sigma, rng);
    for (const auto& m : ms) ASSERT_TRUE(t->push_range(m));
    ASSERT_TRUE(t->advance(f * dt));
    if (f > 1) dense.predict(dt);
    // Batch: stack every row at the prediction.
    const Eigen::Index n = dense.x.size(), m = static_cast<Eigen::Index>(ms.size());
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, n);
    Eigen::VectorXd y(m);
    for (Eigen::Index i = 0; i < m; ++i) {
      const auto& r = ms[static_cast<size_t>(i)];
      const Vec3 pa = dense.body_of.count(r.from) ? Vec3(dense.x.segment<3>(6 * dense.body_of[r.from])) : dense.env.at(r.from);
      const Vec3 pb = dense.body_of.count(r.to) ? Vec3(dense.x.segment<3>(6 * dense.body_of[r.to])) : dense.env.at(r.to);
      const Vec3 u = (pa - pb).normalized();
      if (dense.body_of.count(r.from)) H.block<1, 3>(i, 6 * dense.body_of[r.from]) = u.transpose();
      if (dense.body_of.count(r.to)) H.block<1, 3>(i, 6 * dense.body_of[r.to]) = -u.transpose();
      y(i) = r.range - (pa - pb).norm();
    }
    const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(m, m) * sigma * sigma;
    const Eigen::MatrixXd S = H * dense.P * H.transpose() + R;
    const Eigen::MatrixXd K = S.llt().solve(H * dense.P).transpose();
    dense.x += K * y;
    const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(n, n) - K * H;
    dense.P = IKH * dense.P * IKH.transpose() + K * R * K.transpose();
  }
  EXPECT_LT((t->state() - dense.x).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_TRUE(t->covariance().isApprox(dense.P, 1e-8));
}

TEST(Decoupled, PositionOnlyStepEqualsTheFullStep) {
  // A step whose ranges are all at its own time has information on positions only and takes
  // the short update; moving one range 1e-12 s earlier gives the others H velocity terms (of 1e-12) and sends
  // the step through the full square-root update. Both must give the same posterior, with
  // references (two users, comocap) and without.
  for (int users : {1, 2}) {
    Scene s = make_scene(users, 4);
    Truth truth = initial_truth(s);
    TrackerConfig c = config_for(Method::Comocap, 1.0, Structure::Decoupled);
    c.group_window = 1e-6;
    std::unique_ptr<Tracker> short_path, full_path;
    ASSERT_TRUE(Tracker::create(s.rig, c, &short_path));
    ASSERT_TRUE(Tracker::create(s.rig, c, &full_path));
    start_from(*short_path, nullptr, s, truth, 0.01, 0.1);
    start_from(*full_path, nullptr, s, truth, 0.01, 0.1);
    std::mt19937_64 rng(33);
    for (int f = 1; f <= 30; ++f) {
      step_truth(&truth, 1.0, 0.01, rng);
      auto ms = all_ranges(s, truth, f * 0.01, 0.002, rng);
      for (const auto& m : ms) ASSERT_TRUE(short_path->push_range(m));
      ms.back().time -= 1e-12;  // the step starts there: every other range is 1e-12 s later
      for (const auto& m : ms) ASSERT_TRUE(full_path->push_range(m));
      ASSERT_TRUE(short_path->advance(f * 0.01));
      ASSERT_TRUE(full_path->advance(f * 0.01));
    }
    EXPECT_TRUE(short_path->state().isApprox(full_path->state(), 1e-10)) << users << " users";
    EXPECT_TRUE(short_path->covariance().isApprox(full_path->covariance(), 1e-8)) << users << " users";
    EXPECT_EQ(short_path->diagnostics().total_used, full_path->diagnostics().total_used);
  }
}

TEST(Decoupled, WorkerThreadsGiveIdenticalResults) {
  // Each user's sides, references and update on a worker: bitwise the same as one thread, for
  // comocap and for ms-comocap choosing 2 of 4 reference users, with ranges at the frame time
  // (position-only updates) and spread over a group window (full updates).
  for (Method method : {Method::Comocap, Method::MsComocap}) {
    for (bool spread : {false, true}) {
      Scene s = make_scene(5, 4);
      Truth truth = initial_truth(s);
      std::unique_ptr<Tracker> a, b;
      TrackerConfig c = config_for(method, 1.0, Structure::Decoupled);
      c.max_reference_users = 2;
      c.group_window = spread ? 0.01 : 0.0;
      ASSERT_TRUE(Tracker::create(s.rig, c, &a));
      c.threads = 3;
      ASSERT_TRUE(Tracker::create(s.rig, c, &b));
      start_from(*a, nullptr, s, truth, 0.01, 0.1);
      start_from(*b, nullptr, s, truth, 0.01, 0.1);
      std::mt19937_64 rng(17);
      for (int f = 1; f <= 40; ++f) {
        step_truth(&truth, 1.0, 0.01, rng);
        auto ms = all_ranges(s, truth, f * 0.01, 0.002, rng);
        for (size_t i = 0; spread && i < ms.size(); ++i) ms[i].time -= 1e-4 * static_cast<double>(i % 80);
        for (const auto& m : ms) {
          ASSERT_TRUE(a->push_range(m));
          ASSERT_TRUE(b->push_range(m));
        }
        ASSERT_TRUE(a->advance(f * 0.01));
        ASSERT_TRUE(b->advance(f * 0.01));
        ASSERT_EQ(a->diagnostics().used, b->diagnostics().used);
        ASSERT_EQ(a->diagnostics().deselected, b->diagnostics().deselected);
        ASSERT_EQ(a->diagnostics().nis_sum, b->diagnostics().nis_sum);
      }
      EXPECT_GT(a->diagnostics().total_used, 0u);
      if (method == Method::MsComocap) {
        EXPECT_GT(a->diagnostics().deselected, 0u);
      }
      EXPECT_EQ(a->state(), b->state()) << method_name(method) << (spread ? " spread" : "");
      EXPECT_EQ(a->covariance(), b->covariance()) << method_name(method) << (spread ? " spread" : "");
      for (uint32_t user = 1; user <= 5; ++user) {
        EXPECT_EQ(a->user_status(user).flags, b->user_status(user).flags);
      }
    }
  }
}

TEST(Decoupled, CloseToJointOnTwoUsers) {
  // Accuracy kept: the decoupled comocap's error stays within 10 % of the joint EKF's here
  // (docs/filter.md reports the measured figures of the benchmark scenes).
  Scene s = make_scene(2, 6);
  double sq[2] = {0, 0};
  for (int run = 0; run < 6; ++run) {
    Truth truth = initial_truth(s);
    std::unique_ptr<Tracker> t[2];
    ASSERT_TRUE(Tracker::create(s.rig, config_for(Method::Joint, 1.0), &t[0]));
    ASSERT_TRUE(Tracker::create(s.rig, config_for(Method::Comocap, 1.0, Structure::Decoupled), &t[1]));
    for (auto& tr : t) start_from(*tr, nullptr, s, truth, 0.01, 0.1);
    std::mt19937_64 rng(300 + run);
    for (int f = 1; f <= 100; ++f) {
      step_truth(&truth, 1.0, 0.01, rng);
      for (const auto& m : all_ranges(s, truth, f * 0.01, 0.002, rng)) {
        t[0]->push_range(m);
        t[1]->push_range(m);
      }
      for (int k = 0; k < 2; ++k) {
        t[k]->advance(f * 0.01);
        if (f <= 50) continue;
        for (size_t i = 0; i < s.body_ids.size(); ++i) {
          sq[k] += (t[k]->state().segment<3>(6 * static_cast<Eigen::Index>(i)) - truth.p[i]).squaredNorm();
        }
      }
    }
  }
  EXPECT_LT(std::sqrt(sq[1]), 1.10 * std::sqrt(sq[0]));
}

// ---- observability -----------------------------------------------------------------------------

uint32_t run_and_flags(Method method, int anchors, bool head_fixes, Vec3* axis = nullptr,
                       Structure structure = Structure::Aggregate) {
  Scene s = make_scene(2, 4, anchors);
  Truth truth = initial_truth(s);
  TrackerConfig c = config_for(method, 1.0, structure);
  std::unique_ptr<Tracker> t;
  EXPECT_TRUE(Tracker::create(s.rig, c, &t));
  start_from(*t, nullptr, s, truth, 0.01, 0.05);
  std::mt19937_64 rng(4);
  for (int f = 1; f <= 100; ++f) {
    step_truth(&truth, 1.0, 0.01, rng);
    for (const auto& m : all_ranges(s, truth, f * 0.01, 0.002, rng)) t->push_range(m);
    if (head_fixes) {
      for (int u = 0; u < 2; ++u) {
        PositionFix fix;
        fix.time = f * 0.01;
        fix.transceiver = s.body_ids[static_cast<size_t>(4 * u)];
        fix.position = truth.p[static_cast<size_t>(4 * u)];
        fix.covariance = Mat3::Identity() * 1e-6;
        EXPECT_TRUE(t->push_fix(fix));
      }
    }
    t->advance(f * 0.01);
  }
  const UserStatus st = t->user_status(1);
  if (axis) *axis = st.axis;
  return st.flags;
}

TEST(Observability, FourAnchorsObservable) {
  EXPECT_EQ(run_and_flags(Method::Comocap, 4, false), 0u);
  EXPECT_EQ(run_and_flags(Method::EnvOnly, 4, false), 0u);
}

TEST(Observability, OneAnchorLeavesRotationUnobservable) {
  EXPECT_TRUE(run_and_flags(Method::Comocap, 1, false) & COMOCAP_STATUS_ROTATION_UNOBSERVABLE);
  EXPECT_TRUE(run_and_flags(Method::Joint, 1, false) & COMOCAP_STATUS_ROTATION_UNOBSERVABLE);
  EXPECT_TRUE(run_and_flags(Method::EnvOnly, 1, false) & COMOCAP_STATUS_TRANSLATION_UNOBSERVABLE);
}

TEST(Observability, TwoAnchorsRotationAboutTheirLine) {
  Vec3 axis;
  const uint32_t flags = run_and_flags(Method::Comocap, 2, false, &axis);
  EXPECT_TRUE(flags & COMOCAP_STATUS_ROTATION_UNOBSERVABLE);
  const Vec3 line = (Vec3(3, 2.5, -3) - Vec3(-3, 0.2, -3)).normalized();  // make_scene's first two
  EXPECT_GT(std::abs(axis.dot(line)), 0.99);
}

TEST(Observability, HeadsetFixesRestoreTheRoomFrame) {
  EXPECT_EQ(run_and_flags(Method::Comocap, 1, true) &
                (COMOCAP_STATUS_ROTATION_UNOBSERVABLE | COMOCAP_STATUS_TRANSLATION_UNOBSERVABLE),
            0u);
}

// The same flags from the default (decoupled) structure, for every method that keeps users rigid.
TEST(Observability, DecoupledStructureRaisesTheSameFlags) {
  for (Method m : {Method::Comocap, Method::MsComocap}) {
    EXPECT_EQ(run_and_flags(m, 4, false, nullptr, Structure::Decoupled), 0u) << method_name(m);
    EXPECT_TRUE(run_and_flags(m, 1, false, nullptr, Structure::Decoupled) & COMOCAP_STATUS_ROTATION_UNOBSERVABLE)
        << method_name(m);
    Vec3 axis;
    EXPECT_TRUE(run_and_flags(m, 2, false, &axis, Structure::Decoupled) & COMOCAP_STATUS_ROTATION_UNOBSERVABLE)
        << method_name(m);
    const Vec3 line = (Vec3(3, 2.5, -3) - Vec3(-3, 0.2, -3)).normalized();
    EXPECT_GT(std::abs(axis.dot(line)), 0.99) << method_name(m);
    EXPECT_EQ(run_and_flags(m, 1, true, nullptr, Structure::Decoupled) &
                  (COMOCAP_STATUS_ROTATION_UNOBSERVABLE | COMOCAP_STATUS_TRANSLATION_UNOBSERVABLE),
              0u)
        << method_name(m);
  }
}

// Honest covariance when the room frame is lost: with one anchor (the group may rotate about it)
// or two (about their line), the truth moving exactly as the PV model says, the reported
// covariance must cover the error along the modes no measurement observes. Mean 3-D position
// NEES over the transceivers and frames after the first 0.5 s; 3 is what a consistent filter
// gives. Bound 9 (the target of the occlusion experiment, docs/paper-experiments.md); without the
// held modes these runs give hundreds to billions (the filter's own covariance collapses along them).
// The flag stays raised. Three users of six transceivers, 3 s, q = 1 (metres of drift).
double occluded_nees(Method method, Structure structure, int anchors, uint64_t seed, uint32_t* flags) {
  Scene s = make_scene(3, 6, anchors);
  Truth truth = initial_truth(s);
  std::unique_ptr<Tracker> t;
  EXPECT_TRUE(Tracker::create(s.rig, config_for(method, 1.0, structure), &t));
  std::mt19937_64 rng(seed);
  // The start: the truth perturbed by the initial sigmas, so that the error is what P says.
  std::normal_distribution<double> n01(0.0, 1.0);
  for (size_t i = 0; i < s.body_ids.size(); ++i) {
    const Vec3 dp(n01(rng), n01(rng), n01(rng)), dv(n01(rng), n01(rng), n01(rng));
    EXPECT_TRUE(t->set_initial_state(s.body_ids[i], truth.p[i] + 0.05 * dp, truth.v[i] + 0.1 * dv, 0.05, 0.1));
  }
  double nees = 0.0;
  long n = 0;
  for (int f = 1; f <= 300; ++f) {
    step_truth(&truth, 1.0, 0.01, rng);
    for (const auto& m : all_ranges(s, truth, f * 0.01, 0.002, rng)) t->push_range(m);
    t->advance(f * 0.01);
    if (f <= 50) continue;
    for (size_t i = 0; i < s.body_ids.size(); ++i) {
      TransceiverEstimate e;
      EXPECT_TRUE(t->estimate(s.body_ids[i], &e));
      const Vec3 err = e.position - truth.p[i];
      nees += err.dot(e.covariance.llt().solve(err));
      ++n;
    }
  }
  *flags = t->user_status(1).flags;
  return nees / static_cast<double>(n);
}

TEST(Observability, CovarianceCoversTheErrorAlongUnobservableModes) {
  struct Case {
    Method method;
    Structure structure;
  };
  // (comocap in the aggregate structure is left out: with three users it diverges whatever the
  // anchors, its dropped reference-reference blocks leave P indefinite; docs/filter.md.)
  for (const Case c : {Case{Method::Comocap, Structure::Decoupled}, Case{Method::MsComocap, Structure::Decoupled},
                       Case{Method::Joint, Structure::Aggregate}}) {
    for (int anchors : {1, 2}) {
      for (uint64_t seed : {11u, 12u}) {
        uint32_t flags = 0;
        const double nees = occluded_nees(c.method, c.structure, anchors, seed, &flags);
        const char* structure = c.structure == Structure::Decoupled ? "decoupled" : "aggregate";
        EXPECT_LT(nees, 9.0) << method_name(c.method) << " " << structure << ", " << anchors << " anchors, seed " << seed;
        EXPECT_TRUE(flags & (COMOCAP_STATUS_ROTATION_UNOBSERVABLE | COMOCAP_STATUS_TRANSLATION_UNOBSERVABLE))
            << method_name(c.method) << " " << structure << ", " << anchors << " anchors";
      }
    }
  }
}

// ---- initialisation and ordering -----------------------------------------------------------------

TEST(Tracker, MultilateratesWithoutAStart) {
  Scene s = make_scene(2, 4, 4);
  Truth truth = initial_truth(s);
  std::unique_ptr<Tracker> t;
  ASSERT_TRUE(Tracker::create(s.rig, TrackerConfig(), &t));
  std::mt19937_64 rng(2);
  for (int f = 1; f <= 30; ++f) {
    step_truth(&truth, 1.0, 0.01, rng);
    for (const auto& m : all_ranges(s, truth, f * 0.01, 0.002, rng)) t->push_range(m);
    t->advance(f * 0.01);
  }
  for (size_t i = 0; i < s.body_ids.size(); ++i) {
    TransceiverEstimate e;
    ASSERT_TRUE(t->estimate(s.body_ids[i], &e));
    EXPECT_TRUE(e.initialised);
    EXPECT_LT((e.position - truth.p[i]).norm(), 0.01);
  }
}

TEST(Tracker, OutOfOrderPushesAreAppliedInTimeOrder) {
  // The aggregate structure's scalar updates take the ranges in time order: bitwise the same
  // result. A decoupled step is one batch, summed in queue order: the same up to rounding.
  for (Structure structure : {Structure::Aggregate, Structure::Decoupled}) {
    Scene s = make_scene(2, 3);
    Truth truth = initial_truth(s);
    TrackerConfig c;
    c.structure = structure;
    std::unique_ptr<Tracker> a, b;
    ASSERT_TRUE(Tracker::create(s.rig, c, &a));
    ASSERT_TRUE(Tracker::create(s.rig, c, &b));
    start_from(*a, nullptr, s, truth, 0.01, 0.1);
    start_from(*b, nullptr, s, truth, 0.01, 0.1);
    std::mt19937_64 rng(8);
    std::vector<RangeMeasurement> all;
    for (int f = 1; f <= 12; ++f) {
      step_truth(&truth, 1.0, 0.01, rng);
      const auto ms = all_ranges(s, truth, f * 0.01, 0.002, rng);
      all.insert(all.end(), ms.begin(), ms.end());
    }
    for (const auto& m : all) a->push_range(m);
    std::vector<RangeMeasurement> shuffled = all;
    std::stable_sort(shuffled.begin(), shuffled.end(),
                     [](const auto& l, const auto& r) { return l.time > r.time; });  // newest first
    for (const auto& m : shuffled) b->push_range(m);
    ASSERT_TRUE(a->advance(0.12));
    ASSERT_TRUE(b->advance(0.12));
    EXPECT_EQ(a->diagnostics().used, b->diagnostics().used);
    if (structure == Structure::Aggregate) {
      EXPECT_EQ(a->state(), b->state());
      EXPECT_EQ(a->covariance(), b->covariance());
    } else {
      EXPECT_TRUE(a->state().isApprox(b->state(), 1e-12));
      EXPECT_TRUE(a->covariance().isApprox(b->covariance(), 1e-10));
    }
  }
}

// ---- bad input --------------------------------------------------------------------------------

TEST(TrackerBadInput, EachKindIsRefusedAndChangesNothing) {
  Scene s = make_scene(2, 3);
  Truth truth = initial_truth(s);
  std::unique_ptr<Tracker> clean, dirty;
  ASSERT_TRUE(Tracker::create(s.rig, TrackerConfig(), &clean));
  ASSERT_TRUE(Tracker::create(s.rig, TrackerConfig(), &dirty));
  start_from(*clean, nullptr, s, truth, 0.01, 0.1);
  start_from(*dirty, nullptr, s, truth, 0.01, 0.1);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const uint32_t body = s.body_ids[0], other = s.body_ids[1], anchor = s.env_ids[0];
  std::mt19937_64 rng(1);
  for (int f = 1; f <= 5; ++f) {
    const double time = f * 0.01;
    struct Case {
      RangeMeasurement m;
      comocap_result code;
    };
    const Case cases[] = {
        {{time, body, anchor, nan, 0.002, 0}, COMOCAP_ERROR_NOT_FINITE},
        {{time, body, anchor, inf, 0.002, 0}, COMOCAP_ERROR_NOT_FINITE},
        {{nan, body, anchor, 1.0, 0.002, 0}, COMOCAP_ERROR_NOT_FINITE},
        {{time, body, anchor, 1.0, nan, 0}, COMOCAP_ERROR_NOT_FINITE},
        {{time, body, anchor, -0.1, 0.002, 0}, COMOCAP_ERROR_RANGE_INVALID},
        {{time, body, anchor, 1e6, 0.002, 0}, COMOCAP_ERROR_RANGE_INVALID},
        {{time, body, anchor, 1.0, 0.0, 0}, COMOCAP_ERROR_SIGMA_INVALID},
        {{time, body, anchor, 1.0, -0.002, 0}, COMOCAP_ERROR_SIGMA_INVALID},
        {{time, body, anchor, 1.0, 1e3, 0}, COMOCAP_ERROR_SIGMA_INVALID},
        {{time, 77777, anchor, 1.0, 0.002, 0}, COMOCAP_ERROR_UNKNOWN_ID},
        {{time, body, 88888, 1.0, 0.002, 0}, COMOCAP_ERROR_UNKNOWN_ID},
        {{time, body, body, 0.0, 0.002, 0}, COMOCAP_ERROR_SELF_PAIR},
        {{time, anchor, s.env_ids[1], 3.0, 0.002, 0}, COMOCAP_ERROR_ENVIRONMENT_PAIR},
        {{time - 1.0, body, other, 0.3, 0.002, 0}, COMOCAP_ERROR_TIME_BACKWARDS},
    };
    for (const Case& c : cases) {
      if (f == 1 && c.code == COMOCAP_ERROR_TIME_BACKWARDS) continue;  // no clock before the first advance
      const size_t before = dirty->pending();
      const Status st = dirty->push_range(c.m);
      EXPECT_EQ(st.code(), c.code) << st.message();
      EXPECT_FALSE(st.message().empty());
      EXPECT_EQ(dirty->pending(), before);
    }
    PositionFix bad_fix;
    bad_fix.time = time;
    bad_fix.transceiver = body;
    bad_fix.position = Vec3(nan, 0, 0);
    EXPECT_EQ(dirty->push_fix(bad_fix).code(), COMOCAP_ERROR_NOT_FINITE);
    bad_fix.position = Vec3(0, 1, 0);
    bad_fix.covariance = -Mat3::Identity();
    EXPECT_EQ(dirty->push_fix(bad_fix).code(), COMOCAP_ERROR_COVARIANCE_INVALID);
    bad_fix.covariance << 1e-4, 5e-5, 0, 0, 1e-4, 0, 0, 0, 1e-4;  // not symmetric
    EXPECT_EQ(dirty->push_fix(bad_fix).code(), COMOCAP_ERROR_COVARIANCE_INVALID);
    bad_fix.covariance = Mat3::Identity() * 1e-6;
    bad_fix.transceiver = anchor;
    EXPECT_EQ(dirty->push_fix(bad_fix).code(), COMOCAP_ERROR_NOT_BODY_TRANSCEIVER);
    bad_fix.transceiver = 4242;
    EXPECT_EQ(dirty->push_fix(bad_fix).code(), COMOCAP_ERROR_UNKNOWN_ID);

    step_truth(&truth, 1.0, 0.01, rng);
    for (const auto& m : all_ranges(s, truth, time, 0.002, rng)) {
      ASSERT_TRUE(clean->push_range(m));
      ASSERT_TRUE(dirty->push_range(m));
    }
    ASSERT_TRUE(clean->advance(time));
    ASSERT_TRUE(dirty->advance(time));
  }
  EXPECT_EQ(dirty->advance(0.0).code(), COMOCAP_ERROR_TIME_BACKWARDS);
  EXPECT_EQ(dirty->advance(std::numeric_limits<double>::quiet_NaN()).code(), COMOCAP_ERROR_NOT_FINITE);
  EXPECT_EQ(clean->state(), dirty->state());
  EXPECT_EQ(clean->covariance(), dirty->covariance());
}

TEST(TrackerBadInput, RigsThatCannotBeTracked) {
  Rig rig;
  ASSERT_TRUE(rig.add_user({1, "a"}));
  EXPECT_EQ(rig.add_user({1, "again"}).code(), COMOCAP_ERROR_DUPLICATE_ID);
  TransceiverDesc t;
  t.id = 5;
  t.user = 1;
  ASSERT_TRUE(rig.add_transceiver(t));
  EXPECT_EQ(rig.add_transceiver(t).code(), COMOCAP_ERROR_DUPLICATE_ID);
  t.id = 6;
  t.user = 99;
  EXPECT_EQ(rig.add_transceiver(t).code(), COMOCAP_ERROR_UNKNOWN_ID);
  std::unique_ptr<Tracker> tracker;
  EXPECT_EQ(Tracker::create(rig, TrackerConfig(), &tracker).code(), COMOCAP_ERROR_NO_ENVIRONMENT);
  EXPECT_EQ(tracker, nullptr);
  TransceiverDesc e;
  e.id = 100;
  ASSERT_TRUE(rig.add_transceiver(e));
  ASSERT_TRUE(rig.add_user({2, "nobody wears anything"}));
  EXPECT_EQ(Tracker::create(rig, TrackerConfig(), &tracker).code(), COMOCAP_ERROR_RIG_INVALID);
}

TEST(TrackerBadInput, ConfigsOutOfDomain) {
  Scene s = make_scene(1, 2);
  std::unique_ptr<Tracker> t;
  TrackerConfig c;
  c.process_noise_q = -1.0;
  EXPECT_EQ(Tracker::create(s.rig, c, &t).code(), COMOCAP_ERROR_CONFIG_INVALID);
  c = TrackerConfig();
  c.selection_fraction = 0.0;
  EXPECT_EQ(Tracker::create(s.rig, c, &t).code(), COMOCAP_ERROR_CONFIG_INVALID);
  c = TrackerConfig();
  c.default_range_sigma = 0.0;
  EXPECT_EQ(Tracker::create(s.rig, c, &t).code(), COMOCAP_ERROR_CONFIG_INVALID);
  // The initialisation and observability thresholds (the defaults are the former constants).
  for (double TrackerConfig::*field : {&TrackerConfig::init_window, &TrackerConfig::multilateration_max_residual,
                                       &TrackerConfig::observability_tau, &TrackerConfig::unobservable_sigma}) {
    for (double bad : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
      c = TrackerConfig();
      c.*field = bad;
      EXPECT_EQ(Tracker::create(s.rig, c, &t).code(), COMOCAP_ERROR_CONFIG_INVALID) << bad;
    }
  }
  EXPECT_TRUE(Tracker::create(s.rig, TrackerConfig(), &t));
}

TEST(TrackerMethods, EveryMethodHasOnePolicyRowAndName) {
  // The methods are described in one place (method_policy.cpp): each has a row, a name that
  // round-trips, and joint alone ignores the structure setting.
  for (Method m : {Method::Comocap, Method::MsComocap, Method::EnvOnly, Method::Joint}) {
    const MethodPolicy& p = MethodPolicy::of(m);
    EXPECT_EQ(p.method, m);
    Method back = Method::Comocap;
    ASSERT_TRUE(method_from_name(method_name(m), &back));
    EXPECT_EQ(back, m);
    EXPECT_EQ(p.decoupled(Structure::Decoupled), m != Method::Joint) << method_name(m);
    EXPECT_FALSE(p.decoupled(Structure::Aggregate));
  }
  EXPECT_TRUE(MethodPolicy::of(Method::MsComocap).selects);
  EXPECT_FALSE(MethodPolicy::of(Method::Comocap).selects);
  EXPECT_TRUE(MethodPolicy::of(Method::EnvOnly).environment_only);
  EXPECT_FALSE(MethodPolicy::of(Method::EnvOnly).uses_range(false));
  EXPECT_TRUE(MethodPolicy::of(Method::EnvOnly).uses_range(true));
  Method none = Method::Joint;
  EXPECT_FALSE(method_from_name("kalman", &none));
}

TEST(TrackerMethods, SelectionKeepsTheTopPerKindAndTheTopInQueueOrder) {
  // Aggregate: the kept ones (largest scores, ties by queue index) first, in queue order.
  std::vector<std::pair<double, uint32_t>> scores = {{0.5, 4}, {2.0, 7}, {1.0, 1}, {2.0, 3}, {-1.0, 2}, {0.1, 9}};
  const size_t keep = MethodPolicy::select_top(&scores, 0.5);
  ASSERT_EQ(keep, 3u);
  EXPECT_EQ(scores[0].second, 1u);
  EXPECT_EQ(scores[1].second, 3u);
  EXPECT_EQ(scores[2].second, 7u);
  // Decoupled: grouped by kind, each kind's top ceil(fraction n) first (ties by index, then side).
  std::vector<SelectionCandidate> c = {{2, 1.0, 5, 0}, {0, 3.0, 1, 0}, {1, 1.0, 2, 1}, {0, 1.0, 3, 0},
                                       {2, 4.0, 6, 1}, {0, 3.0, 1, 1}, {2, 0.5, 8, 0}};
  size_t start[3], size[3], kept[3];
  MethodPolicy::select_by_kind(c.data(), c.data() + c.size(), 0.5, start, size, kept);
  EXPECT_EQ(size[0], 3u);
  EXPECT_EQ(size[1], 1u);
  EXPECT_EQ(size[2], 3u);
  EXPECT_EQ(start[0], 0u);
  EXPECT_EQ(start[1], 3u);
  EXPECT_EQ(start[2], 4u);
  EXPECT_EQ(kept[0], 2u);
  EXPECT_EQ(kept[1], 1u);
  EXPECT_EQ(kept[2], 2u);
  for (size_t k = 0; k < 3; ++k) {
    for (size_t j = 0; j < size[k]; ++j) EXPECT_EQ(c[start[k] + j].kind, static_cast<int>(k));
  }
  // Kind 0: both score-3 sides of range 1 are kept, range 3 is not.
  for (size_t j = 0; j < kept[0]; ++j) EXPECT_EQ(c[start[0] + j].index, 1u);
  // Kind 2: ranges 6 and 5 kept, 8 dropped.
  for (size_t j = 0; j < kept[2]; ++j) EXPECT_NE(c[start[2] + j].index, 8u);
  EXPECT_EQ(c[start[2] + 2].index, 8u);
}

TEST(TrackerBadInput, QueueFullIsReportedNotGrown) {
  Scene s = make_scene(1, 2);
  TrackerConfig c;
  c.max_pending = 3;
  std::unique_ptr<Tracker> t;
  ASSERT_TRUE(Tracker::create(s.rig, c, &t));
  const RangeMeasurement m{0.0, s.body_ids[0], s.env_ids[0], 2.0, 0.002, 0};
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(t->push_range(m));
  EXPECT_EQ(t->push_range(m).code(), COMOCAP_ERROR_QUEUE_FULL);
  EXPECT_EQ(t->pending(), 3u);
}

}  // namespace
}  // namespace comocap::filter
