// fluidbed-test: ranks=1 timeout=60 labels=io
// The trend of t95 with pressure (pressure_trend.hpp): a weighted straight line through the runs' mean t95. The
// expected numbers are worked out by hand from the normal equations (in the comments), not from the code.
#include "fluidbed/analysis/pressure_trend.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace fb::analysis::mixing;

// Five runs on the line y = 1 - 0.05 x with equal SEs 0.1 (x = log2 of 1, 2, 4, 8, 16 bar). The slope's standard
// error is se / sqrt(sum (x - mean)^2) = 0.1 / sqrt(10); chi^2 = 0.
TEST(PressureTrend, PointsOnALineGiveItsSlopeAndTheTextbookError) {
  const std::vector<double> x{0, 1, 2, 3, 4}, y{1.0, 0.95, 0.90, 0.85, 0.80}, se(5, 0.1);
  const Trend t = weighted_line(x, y, se);
  ASSERT_TRUE(t.valid()) << t.note;
  EXPECT_EQ(t.n, 5);
  EXPECT_NEAR(t.slope, -0.05, 1e-14);
  EXPECT_NEAR(t.intercept, 1.0, 1e-14);
  EXPECT_NEAR(t.chi2_dof, 0.0, 1e-24);
  EXPECT_NEAR(t.slope_se, 0.1 / std::sqrt(10.0), 1e-15); // chi^2/dof < 1: not scaled
  EXPECT_DOUBLE_EQ(t.slope_se, t.slope_se_raw);
  EXPECT_NEAR(t.t_ratio(), -0.05 / (0.1 / std::sqrt(10.0)), 1e-12);
  EXPECT_TRUE(t.note.empty()) << t.note;
}

// x = 0, 1, 2; y = 1, 0.8, 0.9; se = 0.1, 0.2, 0.1, weights 100, 25, 100. Sums: S 225, Sx 225, Sxx 425, Sy 210,
// Sxy 200, D = S Sxx - Sx^2 = 45000: b = (S Sxy - Sx Sy) / D = -0.05, a = (Sxx Sy - Sx Sxy) / D = 44250 / 45000,
// residuals 1/60, -2/15, 1/60: chi^2 = 100/3600 + 25 (4/225) + 100/3600 = 0.5 on 1 degree of freedom (not
// scaled), var b = S / D = 0.005. The weights decide: unweighted, the slope would be -0.05 too but a = 0.9667.
TEST(PressureTrend, WeightsAreOneOverTheSquaredStandardError) {
  const Trend t = weighted_line({0, 1, 2}, {1.0, 0.8, 0.9}, {0.1, 0.2, 0.1});
  ASSERT_TRUE(t.valid()) << t.note;
  EXPECT_NEAR(t.slope, -0.05, 1e-14);
  EXPECT_NEAR(t.intercept, 44250.0 / 45000.0, 1e-14);
  EXPECT_NEAR(t.chi2_dof, 0.5, 1e-13);
  EXPECT_NEAR(t.slope_se, std::sqrt(0.005), 1e-15);
}

// x = 0, 1, 2; y = 1, 0.6, 0.9; se 0.1 each: S 300, Sx 300, Sxx 500, Sy 250, Sxy 240, D 60000, b = -0.05,
// a = 53000 / 60000; residuals 7/60, -7/30, 7/60: chi^2 = 100 (49/3600 + 49/900 + 49/3600) = 49/6 = 8.1667 on 1
// degree of freedom. The SEs understate the scatter: the slope's error sqrt(S / D) = sqrt(0.005) is scaled by
// sqrt(49/6), to 0.20207.
TEST(PressureTrend, ScatterBeyondTheErrorsWidensTheSlopeError) {
  const Trend t = weighted_line({0, 1, 2}, {1.0, 0.6, 0.9}, {0.1, 0.1, 0.1});
  ASSERT_TRUE(t.valid()) << t.note;
  EXPECT_NEAR(t.slope, -0.05, 1e-14);
  EXPECT_NEAR(t.intercept, 53000.0 / 60000.0, 1e-14);
  EXPECT_NEAR(t.chi2_dof, 49.0 / 6.0, 1e-12);
  EXPECT_NEAR(t.slope_se_raw, std::sqrt(0.005), 1e-15);
  EXPECT_NEAR(t.slope_se, std::sqrt(0.005) * std::sqrt(49.0 / 6.0), 1e-14);
  EXPECT_NEAR(t.slope_se, 0.2020726, 1e-7);
}

// A run without a standard error (one measured window) is left out and named; the rest still give the line.
TEST(PressureTrend, PointsWithoutAStandardErrorAreLeftOutAndNamed) {
  const double nan = std::nan("");
  const Trend t = weighted_line({0, 1, 2, 3, 4}, {1.0, 0.95, 0.5, 0.85, 0.80}, {0.1, 0.1, nan, 0.1, 0.0});
  ASSERT_TRUE(t.valid()) << t.note;
  EXPECT_EQ(t.n, 3);
  EXPECT_NEAR(t.slope, -0.05, 1e-14);
  EXPECT_NE(t.note.find("point 3, 5"), std::string::npos) << t.note;
}

TEST(PressureTrend, TooFewPointsOrOnePressureGiveNoTrend) {
  Trend t = weighted_line({0, 1}, {1.0, 0.9}, {0.1, 0.1});
  EXPECT_FALSE(t.valid());
  EXPECT_NE(t.note.find("3 or more points"), std::string::npos) << t.note;
  t = weighted_line({2, 2, 2}, {1.0, 0.9, 0.8}, {0.1, 0.1, 0.1});
  EXPECT_FALSE(t.valid());
  EXPECT_TRUE(std::isnan(t.slope));
  EXPECT_NE(t.note.find("one pressure"), std::string::npos) << t.note;
  // three runs at 3 bar with unequal weights: their weighted mean of log2(3) may differ from it in the last bit,
  // which must not give a slope of round-off over round-off
  const double x3 = std::log2(3.0);
  t = weighted_line({x3, x3, x3}, {1.0, 0.9, 0.8}, {0.1, 0.3, 0.07});
  EXPECT_FALSE(t.valid());
  EXPECT_TRUE(std::isnan(t.slope)) << t.slope;
  EXPECT_NE(t.note.find("one pressure"), std::string::npos) << t.note;
}
