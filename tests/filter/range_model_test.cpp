// The range function (eq 12) and its Jacobian (eqs 14-15) against central finite differences.
#include "filter/range_model.hpp"

#include <gtest/gtest.h>

#include <random>

namespace comocap::filter {
namespace {

TEST(RangeModel, RangeIsEuclideanDistance) {
  const RangePrediction p = predict_range(Vec3(1, 2, 3), Vec3(4, 6, 3));
  EXPECT_DOUBLE_EQ(p.range, 5.0);
  EXPECT_TRUE(p.valid);
  EXPECT_TRUE(p.unit.isApprox(Vec3(-0.6, -0.8, 0.0)));
}

TEST(RangeModel, JacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
    const RangePrediction p = predict_range(a, b);
    ASSERT_TRUE(p.valid);
    Eigen::Matrix<double, 1, 6> analytic, numeric;
    analytic << p.unit.transpose(), -p.unit.transpose();  // six non-zeros of one row of H
    const double h = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Vec3 ap = a, am = a, bp = b, bm = b;
      if (k < 3) {
        ap(k) += h;
        am(k) -= h;
      } else {
        bp(k - 3) += h;
        bm(k - 3) -= h;
      }
      numeric(k) = (predict_range(ap, bp).range - predict_range(am, bm).range) / (2 * h);
    }
    EXPECT_TRUE(analytic.isApprox(numeric, 1e-7)) << analytic << "\n" << numeric;
  }
}

TEST(RangeModel, CoincidentPointsHaveNoDirection) {
  EXPECT_FALSE(predict_range(Vec3(1, 1, 1), Vec3(1, 1, 1)).valid);
}

}  // namespace
}  // namespace comocap::filter
