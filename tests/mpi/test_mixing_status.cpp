// fluidbed-test: ranks=1,2,3 timeout=300 labels=io;mixing
// Fits that fail honestly (docs/mixing.md "Fit status"), end to end through snapshots written by the project's
// writer (test_mixing_support.hpp, CurveSeries) and the tool's summary:
//   - a bed that never mixes (M rising linearly to 0.3 over each window) has no measured window: the summary
//     gives "none measured", n_measured 0 and an empty t95 column (not an extrapolated 1e8 s), and the chart is
//     still drawn;
//   - a noisy but mixing bed (M = 1 - A e^{-gamma t} cos(omega t) plus Gaussian noise of sigma_M = 0.03) gives a
//     measured t95 within 4 standard deviations of the true one, the standard deviation derived here from the
//     linearised least-squares covariance sigma_M^2 (J^T J)^{-1} of the samples (J: the model's derivatives at the
//     true parameters), and a standard-error column equal to sigma / sqrt(n) of its windows.
#include "test_mixing_support.hpp"

#include <fstream>
#include <sstream>

using namespace fb::analysis::mixing;
using fb::testing::comm_rank;
using fb::testing::mixing::CurveSeries;
using fb::testing::mixing::mix64;
using fb::testing::mixing::TempDir;

namespace {
std::string slurp(const std::string &path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
std::vector<std::string> split(const std::string &line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  return f;
}
// The summary row of one direction, as fields (the run path and the first 13 columns hold no comma).
std::vector<std::string> summary_row(const std::string &csv, char dir) {
  std::stringstream ss(csv);
  std::string line;
  std::getline(ss, line);
  EXPECT_EQ(line, "label,run,gas_pressure,direction,n_windows,n_measured,t95_mean,t95_2sigma,t95_stderr,A_mean,"
                  "gamma_mean,omega_mean,n_particles,fit_status");
  while (std::getline(ss, line)) {
    auto f = split(line);
    if (f.size() >= 14 && f[3] == std::string(1, dir)) return f;
  }
  ADD_FAILURE() << "no summary row for direction " << dir << " in\n" << csv;
  return std::vector<std::string>(14);
}

// Standard normal numbers from a hash: the same on every rank (each rank places its particles from them).
double gauss(uint64_t key) {
  const double u1 = ((mix64(key) >> 11) + 0.5) * 0x1.0p-53, u2 = ((mix64(key ^ 0x5bd1e995ULL) >> 11) + 0.5) * 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

// The linearised standard deviation of t95 = ln(20 A)/gamma fitted to n samples t_j = j dt with noise sigma.
double t95_sigma(double A, double g, double w, double dt, int n, double sigma) {
  double JtJ[3][3] = {};
  for (int j = 0; j < n; ++j) {
    const double t = j * dt, e = std::exp(-g * t), c = std::cos(w * t), s = std::sin(w * t);
    const double J[3] = {-e * c, A * t * e * c, A * t * e * s}; // d model / d(A, gamma, omega)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) JtJ[a][b] += J[a] * J[b];
  }
  // Inverse of the symmetric 3 x 3 by cofactors.
  const auto &m = JtJ;
  const double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1], c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2],
               c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
  const double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
  double inv[3][3];
  inv[0][0] = c00 / det, inv[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det;
  inv[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det, inv[1][0] = inv[0][1];
  const double t95 = std::log(20.0 * A) / g;
  const double gA = 1.0 / (A * g), gg = -t95 / g; // d t95 / dA, d t95 / d gamma
  const double var = sigma * sigma * (gA * gA * inv[0][0] + 2 * gA * gg * inv[0][1] + gg * gg * inv[1][1]);
  return std::sqrt(var);
}
} // namespace

TEST(MixingStatus, NeverMixingGivesNoT95) {
  TempDir tmp;
  CurveSeries s;
  s.M = [&](int, int, double t) { return 0.3 * t / s.T; };
  const std::string run = tmp.path + "/stuck";
  ASSERT_EQ(s.write(run), 0);
  Options o = s.options(tmp.path + "/out");
  o.runs = {run};
  o.plot = true; // the chart must cope with a summary without a single t95 (skipped when matplotlib is missing)
  std::vector<RunResult> res;
  ASSERT_EQ(run_tool(PETSC_COMM_WORLD, o, &res), 0);
  ASSERT_EQ(res.size(), 1u);
  const RunResult &r = res[0];
  for (const auto &f : r.fits) EXPECT_NE(f.fit.status, FitStatus::Measured) << f.fit.note << " t95 " << f.fit.t95;
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(r.t95[d].n, 0);
    EXPECT_EQ(r.n_windows[d], s.K);
    EXPECT_NE(r.fit_summary[d].find("none measured: measured 0 of 2"), std::string::npos) << r.fit_summary[d];
  }
  if (comm_rank() == 0) {
    const std::string sum = slurp(o.out_dir + "/t95_summary.csv");
    for (char d : {'x', 'y', 'z'}) {
      auto f = summary_row(sum, d);
      EXPECT_EQ(f[4], "2");  // n_windows
      EXPECT_EQ(f[5], "0");  // n_measured
      EXPECT_EQ(f[6], "");   // t95_mean
      EXPECT_EQ(f[7], "");   // t95_2sigma
      EXPECT_EQ(f[8], "");   // t95_stderr
      EXPECT_NE(f[13].find("none measured"), std::string::npos) << f[13];
    }
    const std::string w = slurp(o.out_dir + "/stuck/mixing_windows.csv");
    EXPECT_EQ(w.find(",measured,"), std::string::npos) << w;
    if (std::system("/usr/bin/python3 -c 'import matplotlib' > /dev/null 2>&1") == 0) {
      EXPECT_EQ(access((o.out_dir + "/t95_vs_run.png").c_str(), R_OK), 0);
    }
  }
}

TEST(MixingStatus, NoisyMixingGivesT95WithinItsTolerance) {
  TempDir tmp;
  CurveSeries s;
  s.K = 3;
  const double A = 1.0, g = 2.5, w = 8.0, sigma = 0.03, truth = std::log(20.0 * A) / g; // t95 = 1.198 s
  s.M = [&](int k, int d, double t) {
    const int64_t j = std::lround(t / s.dt);
    return model(A, g, w, t) + sigma * gauss((uint64_t)(k * 1000 + j) * 4 + d);
  };
  const std::string run = tmp.path + "/noisy";
  ASSERT_EQ(s.write(run), 0);
  Options o = s.options(tmp.path + "/out");
  o.runs = {run};
  std::vector<RunResult> res;
  ASSERT_EQ(run_tool(PETSC_COMM_WORLD, o, &res), 0);
  const RunResult &r = res[0];
  const double sd = t95_sigma(A, g, w, s.dt, s.samples(), sigma);
  if (comm_rank() == 0) std::printf("  true t95 %.4f s, linearised standard deviation of one window %.4f s\n", truth, sd);
  EXPECT_GT(sd, 0.005); // the noise matters ...
  EXPECT_LT(sd, 0.1);   // ... but leaves t95 determined
  for (const auto &f : r.fits) {
    SCOPED_TRACE("window " + std::to_string(f.window) + " direction " + std::to_string(f.direction));
    EXPECT_EQ(f.fit.status, FitStatus::Measured) << f.fit.note;
    EXPECT_LT(std::fabs(f.fit.t95 - truth), 4.0 * sd) << f.fit.t95;
    // rms = sigma sqrt((n - 3)/n) = 0.97 sigma for n = 51, with a spread sigma / sqrt(2n) = 0.1 sigma
    EXPECT_NEAR(f.fit.rms, sigma, 0.3 * sigma);
  }
  for (int d = 0; d < 3; ++d) {
    SCOPED_TRACE("direction " + std::to_string(d));
    ASSERT_EQ(r.t95[d].n, s.K);
    EXPECT_LT(std::fabs(r.t95[d].mean - truth), 4.0 * sd / std::sqrt((double)s.K)) << r.t95[d].mean;
    std::vector<double> v;
    for (const auto &f : r.fits)
      if (f.direction == d) v.push_back(f.fit.t95);
    double m = 0, q = 0;
    for (double x : v) m += x / v.size();
    for (double x : v) q += (x - m) * (x - m);
    EXPECT_NEAR(r.t95[d].std_error, std::sqrt(q / (v.size() - 1)) / std::sqrt((double)v.size()), 1e-12);
    EXPECT_EQ(r.fit_summary[d], "measured 3 of 3");
  }
  if (comm_rank() == 0) {
    const std::string sum = slurp(o.out_dir + "/t95_summary.csv");
    auto f = summary_row(sum, 'z');
    EXPECT_EQ(f[5], "3");
    EXPECT_NEAR(std::stod(f[6]), r.t95[2].mean, 1e-9);
    EXPECT_NEAR(std::stod(f[8]), r.t95[2].std_error, 1e-9);
    EXPECT_EQ(f[13], "measured 3 of 3");
  }
}
