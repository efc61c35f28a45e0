// fluidbed-test: ranks=1 timeout=60 labels=io
// The serial pieces of the mixing analysis: the damped-oscillator fit with TAO, its starts, its status
// (measured / not converged / out of range / extrapolated, docs/mixing.md), t95, the analysis windows and the
// window statistics.
#include "fluidbed/analysis/mixing.hpp"
#include "test_util.hpp"

#include <random>

using namespace fb::analysis::mixing;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;

namespace {
void sample(double A, double g, double w, double T, double dt, std::vector<double> *t, std::vector<double> *M) {
  t->clear(), M->clear();
  for (int j = 0; j * dt <= T + 1e-12; ++j) t->push_back(j * dt), M->push_back(model(A, g, w, j * dt));
}
double rel(double a, double b) { return std::fabs(a - b) / std::fabs(b); }
} // namespace

struct Case {
  double A, gamma, omega;
};
class FitExact : public ::testing::TestWithParam<Case> {};

TEST_P(FitExact, RecoversParametersOfNoiseFreeData) {
  const Case c = GetParam();
  std::vector<double> t, M;
  sample(c.A, c.gamma, c.omega, 2.0, 0.01, &t, &M);
  Fit f;
  ASSERT_EQ(fit_mixing_curve(t, M, 2.0, &f), 0);
  EXPECT_LT(rel(f.A, c.A), 1e-6) << f.A;
  EXPECT_LT(rel(f.gamma, c.gamma), 1e-6) << f.gamma;
  if (c.omega > 0) EXPECT_LT(rel(f.omega, c.omega), 1e-6) << f.omega;
  else EXPECT_LT(f.omega, 1e-3);
  const double t95 = -std::log(0.05 / c.A) / c.gamma;
  EXPECT_LT(rel(f.t95, t95), 1e-6);
  EXPECT_LT(f.rms, 1e-8);
  EXPECT_TRUE(f.converged) << "TAO reason " << f.reason << " after " << f.iterations << " iterations";
  // Inside the 2-s window the fit is measured; the slow bed (t95 = 3.9 s) extrapolates.
  EXPECT_EQ(f.status, t95 <= 2.0 ? FitStatus::Measured : FitStatus::Extrapolated) << f.note;
}

// Paper-like (1 bar: M = 1 at 0.17 s, inverted near 0.31 s, mixed by ~1.8 s), faster and slower beds, an
// under-sampled fast oscillation and an over-damped one.
INSTANTIATE_TEST_SUITE_P(Curves, FitExact,
                         ::testing::Values(Case{1.0, 1.7, 9.2}, Case{0.95, 3.0, 15.0}, Case{1.1, 0.8, 4.0},
                                           Case{1.0, 2.5, 30.0}, Case{0.9, 2.0, 0.0}, Case{1.0, 6.0, 2.0}));

TEST(Fit, NoisyDataWithinAFewPercent) {
  std::vector<double> t, M;
  sample(1.0, 1.7, 9.2, 2.0, 0.01, &t, &M);
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (auto &m : M) m += noise(rng);
  Fit f;
  ASSERT_EQ(fit_mixing_curve(t, M, 2.0, &f), 0);
  EXPECT_LT(rel(f.A, 1.0), 0.05);
  EXPECT_LT(rel(f.gamma, 1.7), 0.05);
  EXPECT_LT(rel(f.omega, 9.2), 0.02);
  EXPECT_NEAR(f.rms, 0.02, 0.004);
  EXPECT_TRUE(f.converged) << "TAO reason " << f.reason << " after " << f.iterations << " iterations";
  EXPECT_EQ(f.status, FitStatus::Measured) << f.note;
}

// Noise near M = 1 crosses 1 many times once the bed is mixed, so the crossing count overestimates omega; the
// first crossing (a quarter period) does not. The fit keeps the best of all starts.
TEST(Fit, FirstCrossingStartAndMultiStart) {
  std::vector<double> t, M;
  sample(1.0, 2.5, 8.0, 2.0, 0.02, &t, &M);
  std::vector<FitParams> starts = initial_guesses(t, M);
  ASSERT_EQ(starts.size(), 10u); // two bases, each with omega and gamma doubled and halved
  // exact data: the first crossing is at pi / (2 omega); linear interpolation between samples 0.02 s apart
  EXPECT_LT(rel(starts[5].omega, 8.0), 0.01) << starts[5].omega;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.03);
  for (auto &m : M) m += noise(rng);
  const FitParams g0 = initial_guess(t, M);
  EXPECT_GT(rel(g0.omega, 8.0), 0.3) << g0.omega; // the crossing count is fooled by the noise ...
  starts = initial_guesses(t, M);
  EXPECT_LT(rel(starts[5].omega, 8.0), 0.1) << starts[5].omega; // ... the first crossing is not
  Fit f;
  ASSERT_EQ(fit_mixing_curve(t, M, 2.0, &f), 0);
  EXPECT_EQ(f.starts, 10);
  EXPECT_LT(rel(f.omega, 8.0), 0.03) << f.omega;
  EXPECT_EQ(f.status, FitStatus::Measured) << f.note;
}

// A bed that does not mix within the window: M rising linearly to 0.3. No measured t95.
TEST(Fit, NeverMixingIsNotMeasured) {
  std::vector<double> t, M;
  for (int j = 0; j <= 100; ++j) t.push_back(0.02 * j), M.push_back(0.3 * j / 100.0);
  Fit f;
  ASSERT_EQ(fit_mixing_curve(t, M, 2.0, &f), 0);
  EXPECT_NE(f.status, FitStatus::Measured) << "t95 " << f.t95 << " A " << f.A << " gamma " << f.gamma;
  EXPECT_FALSE(f.note.empty());
}

TEST(Fit, StatusNames) {
  EXPECT_STREQ(status_name(FitStatus::Measured), "measured");
  EXPECT_STREQ(status_name(FitStatus::NotConverged), "not_converged");
  EXPECT_STREQ(status_name(FitStatus::OutOfRange), "out_of_range");
  EXPECT_STREQ(status_name(FitStatus::Extrapolated), "extrapolated");
}

TEST(Fit, InitialGuessIsNearTheTruth) {
  std::vector<double> t, M;
  sample(1.0, 1.7, 9.2, 2.0, 0.01, &t, &M);
  FitParams g = initial_guess(t, M);
  EXPECT_NEAR(g.A, 1.0, 1e-12);
  EXPECT_LT(rel(g.omega, 9.2), 0.05);
  EXPECT_LT(rel(g.gamma, 1.7), 0.3);
}

TEST(Fit, T95AndTheSmallAmplitudeRule) {
  std::string note;
  EXPECT_NEAR(t95_of(1.0, 2.0, &note), std::log(20.0) / 2.0, 1e-15);
  EXPECT_TRUE(note.empty());
  EXPECT_EQ(t95_of(0.04, 2.0, &note), 0.0);
  EXPECT_NE(note.find("A <= 0.05"), std::string::npos);
  // An already-mixed window: M ~ 1 from the start.
  std::vector<double> t, M;
  sample(0.03, 2.0, 5.0, 2.0, 0.02, &t, &M);
  Fit f;
  ASSERT_EQ(fit_mixing_curve(t, M, 2.0, &f), 0);
  EXPECT_EQ(f.t95, 0.0);
  EXPECT_NE(f.note.find("A <= 0.05"), std::string::npos);
  EXPECT_EQ(f.status, FitStatus::OutOfRange); // A far below 1: the window did not start segregated
  // Slow mixing: t95 beyond the window is flagged as extrapolated.
  sample(1.0, 0.5, 3.0, 2.0, 0.02, &t, &M);
  ASSERT_EQ(fit_mixing_curve(t, M, 2.0, &f), 0);
  EXPECT_GT(f.t95, 2.0);
  EXPECT_NE(f.note.find("beyond the window"), std::string::npos);
  EXPECT_EQ(f.status, FitStatus::Extrapolated);
  // gamma below 0.1 / window: no decay seen (t95 = 150 s)
  sample(1.0, 0.02, 3.0, 2.0, 0.02, &t, &M);
  ASSERT_EQ(fit_mixing_curve(t, M, 2.0, &f), 0);
  EXPECT_EQ(f.status, FitStatus::OutOfRange) << f.note;
  EXPECT_NE(f.note.find("no decay seen"), std::string::npos) << f.note;
  // A above 1.5: the model's start lies far from M(0) = 0
  sample(2.0, 2.0, 5.0, 2.0, 0.02, &t, &M);
  ASSERT_EQ(fit_mixing_curve(t, M, 2.0, &f), 0);
  EXPECT_EQ(f.status, FitStatus::OutOfRange) << f.note;
  EXPECT_NE(f.note.find("A = 2 outside [0.5, 1.5]"), std::string::npos) << f.note;
}

TEST(Fit, TooFewSamplesIsAnError) {
  std::vector<double> t{0, 0.1, 0.2}, M{0, 0.5, 0.9};
  Fit f;
  EXPECT_NE(expect_petsc_error([&] { return fit_mixing_curve(t, M, 1.0, &f); }), 0);
  EXPECT_NE(last_error_message().find("at least 4 samples"), std::string::npos);
}

TEST(Windows, PaperDefaultsScaledDefaultsAndOptions) {
  std::vector<Window> w;
  std::string d;
  ASSERT_EQ(choose_windows(0.0, 10.0, {}, &w, &d), 0);
  ASSERT_EQ(w.size(), 8u);
  EXPECT_EQ(w[0].start, 1.0);
  EXPECT_EQ(w[7].end(), 10.0);
  EXPECT_NE(d.find("paper's eight 2-s windows"), std::string::npos) << d;
  // A longer run still gets the paper's eight windows by default.
  ASSERT_EQ(choose_windows(0.0, 20.0, {}, &w, &d), 0);
  EXPECT_EQ(w.size(), 8u);
  // A 2-s run: the same pattern scaled (start 0.2 s, 0.4 s long, every 0.2 s, eight windows).
  ASSERT_EQ(choose_windows(0.0, 2.0, {}, &w, &d), 0);
  ASSERT_EQ(w.size(), 8u);
  EXPECT_NEAR(w[0].start, 0.2, 1e-12);
  EXPECT_NEAR(w[0].length, 0.4, 1e-12);
  EXPECT_NEAR(w[7].end(), 2.0, 1e-12);
  EXPECT_NE(d.find("scaled"), std::string::npos) << d;
  // Options: as many windows as fit.
  WindowOptions o;
  o.length = 1.0, o.start = 0.0, o.stride = 0.5;
  ASSERT_EQ(choose_windows(0.0, 3.0, o, &w, &d), 0);
  EXPECT_EQ(w.size(), 5u);
  o.max_count = 2;
  ASSERT_EQ(choose_windows(0.0, 3.0, o, &w, &d), 0);
  EXPECT_EQ(w.size(), 2u);
  // Nothing fits.
  WindowOptions big;
  big.length = 5.0;
  EXPECT_NE(expect_petsc_error([&] { return choose_windows(0.0, 3.0, big, &w, &d); }), 0);
  EXPECT_NE(last_error_message().find("no window fits"), std::string::npos) << last_error_message();
}

// With the snapshot times: a stride below their median spacing is refused, one of exactly that spacing gives a
// window per snapshot, and two windows that would start at one snapshot (across a gap) are refused.
TEST(Windows, AgainstTheSnapshotTimes) {
  std::vector<double> t;
  for (int j = 0; j <= 10; ++j) t.push_back(0.1 * j);
  t.push_back(1.05); // an odd snapshot at the run's end does not make the series finer
  EXPECT_NEAR(snapshot_interval(t), 0.1, 1e-15);
  std::vector<Window> w;
  std::string d;
  WindowOptions o;
  o.length = 0.5, o.start = 0.0, o.stride = 0.1;
  ASSERT_EQ(choose_windows(t, "R", o, &w, &d), 0);
  EXPECT_EQ(w.size(), 6u); // starts 0 .. 0.5
  o.stride = 0.05;
  EXPECT_NE(expect_petsc_error([&] { return choose_windows(t, "R", o, &w, &d); }), 0);
  EXPECT_NE(last_error_message().find("run 'R': -mixing_window_stride 0.05 s is shorter than the snapshot interval, "
                                      "0.1 s"),
            std::string::npos)
      << last_error_message();
  std::vector<double> gap = {0, 0.1, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}; // median 0.1, but 0.1 .. 0.4 missing
  o.stride = 0.1;
  EXPECT_NE(expect_petsc_error([&] { return choose_windows(gap, "R", o, &w, &d); }), 0);
  EXPECT_NE(last_error_message().find("windows 2 and 3 (nominal starts 0.2 s and 0.3 s) would both start at the "
                                      "snapshot at t = 0.4 s"),
            std::string::npos)
      << last_error_message();
}

TEST(Stats, MeanAndTwoSampleSigma) {
  Stats s = mean_two_sigma({1.0, 2.0, 3.0, 4.0});
  EXPECT_EQ(s.n, 4);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.two_sigma, 2.0 * std::sqrt(5.0 / 3.0));
  EXPECT_DOUBLE_EQ(s.std_error, std::sqrt(5.0 / 3.0) / 2.0); // sigma / sqrt(n)
  Stats one = mean_two_sigma({0.7});
  EXPECT_EQ(one.mean, 0.7);
  EXPECT_TRUE(std::isnan(one.two_sigma)); // one window has no spread: not a zero error bar
  EXPECT_TRUE(std::isnan(one.std_error));
  EXPECT_EQ(mean_two_sigma({}).n, 0);
  EXPECT_TRUE(std::isnan(mean_two_sigma({}).mean));
}

TEST(FixedPoint, BitsLeaveHeadroomForTheSums) {
  for (int64_t n : {2LL, 1000LL, 286000LL, 100000000LL}) {
    FixedPoint f = fixed_point_for(n);
    // n values of at most 2 in magnitude must sum inside int64
    EXPECT_LT(std::log2((double)n) + f.bits + 1, 62.5) << n;
    EXPECT_GE(f.bits, 30) << n;
  }
}

TEST(Fit, MixingFasterThanTheSnapshotsIsFlagged) {
  std::vector<double> t, M;
  sample(1.0, 80.0, 5.0, 1.0, 0.05, &t, &M); // t95 ~ 0.037 s < 0.05 s between snapshots: gamma > 1/dt = 20 1/s
  Fit f;
  ASSERT_EQ(fit_mixing_curve(t, M, 1.0, &f), 0);
  EXPECT_NE(f.note.find("faster than the snapshots resolve"), std::string::npos) << f.note;
  // out of range, and gamma is ill-determined (every sample after the first is mixed), so TAO may not converge
  // either: not converged comes first in the status, the note has both
  EXPECT_TRUE(f.status == FitStatus::OutOfRange || f.status == FitStatus::NotConverged) << status_name(f.status);
}
