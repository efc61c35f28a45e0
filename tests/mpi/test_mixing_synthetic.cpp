// fluidbed-test: ranks=1,2,3 timeout=300 labels=io
// The mixing analysis on a synthetic series whose mixing numbers follow M = 1 - A e^{-gamma t} cos(omega t) with
// known A, gamma, omega per window and direction (test_mixing_support.hpp): the fit recovers them and t95, on every
// rank count, against the analytic values; M(t) is bitwise the same whether one rank or all ranks analyse the
// run; the porosity PDF has its known spikes; the CSV files and the plots appear.
#include "test_mixing_support.hpp"

#include <fstream>
#include <sstream>

using namespace fb::analysis::mixing;
using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::mixing::Synthetic;
using fb::testing::mixing::TempDir;

namespace {
double rel(double a, double b) { return std::fabs(a - b) / std::fabs(b); }
std::string slurp(const std::string &path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// One series for the whole binary (writing it is the slow part).
struct Fixture {
  TempDir tmp;
  Synthetic syn;
  std::string run;
  Fixture() {
    run = tmp.path + "/p4bar";
    if (syn.write(run) != 0) run.clear();
  }
};
// Built on first use, removed in the environment's TearDown: inside RUN_ALL_TESTS, while MPI is still up.
Fixture *g_fixture = nullptr;
Fixture &fixture() {
  if (!g_fixture) g_fixture = new Fixture;
  return *g_fixture;
}
struct Cleanup : ::testing::Environment {
  void TearDown() override {
    delete g_fixture;
    g_fixture = nullptr;
  }
};
[[maybe_unused]] ::testing::Environment *const g_cleanup = ::testing::AddGlobalTestEnvironment(new Cleanup);
} // namespace

TEST(MixingSynthetic, FitRecoversKnownCurvesOnEveryRankCount) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  const Synthetic &s = fx.syn;
  RunResult r;
  auto opt = s.options(fx.tmp.path + "/out");
  opt.pdf_cell_mean = true; // the PDF check at the end: cell time averages
  ASSERT_EQ(analyse_run(PETSC_COMM_WORLD, fx.run, opt, &r), 0);
  EXPECT_EQ(r.n_particles, s.N);
  EXPECT_EQ(r.n_snapshots, s.K * s.J);
  EXPECT_EQ(r.gas_pressure, "400000");
  ASSERT_EQ((int)r.windows.size(), s.K);
  ASSERT_EQ((int)r.fits.size(), 3 * s.K);
  for (const auto &f : r.fits) {
    const int k = f.window, d = f.direction;
    SCOPED_TRACE("window " + std::to_string(k) + " direction " + std::to_string(d));
    ASSERT_EQ((int)f.M.size(), s.J);
    EXPECT_NEAR(f.t_start, (double)k, 1e-12);
    // The data: M follows the prescribed curve to rounding.
    double worst = 0;
    for (size_t j = 0; j < f.M.size(); ++j)
      worst = std::max(worst, std::fabs(f.M[j] - model(s.A(k, d), s.gamma(k, d), s.omega(k, d), f.t[j])));
    EXPECT_LT(worst, 1e-12);
    // The fit: well inside the 1 % asked for; tight, so rank-count effects would show.
    EXPECT_LT(rel(f.fit.A, s.A(k, d)), 1e-6) << f.fit.A;
    EXPECT_LT(rel(f.fit.gamma, s.gamma(k, d)), 1e-6) << f.fit.gamma;
    EXPECT_LT(rel(f.fit.omega, s.omega(k, d)), 1e-6) << f.fit.omega;
    EXPECT_LT(rel(f.fit.t95, s.t95(k, d)), 1e-6) << f.fit.t95;
    EXPECT_TRUE(f.fit.converged);
  }
  for (int d = 0; d < 3; ++d) {
    std::vector<double> t95;
    for (int k = 0; k < s.K; ++k) t95.push_back(s.t95(k, d));
    Stats want = mean_two_sigma(t95);
    EXPECT_EQ(r.t95[d].n, s.K);
    EXPECT_LT(rel(r.t95[d].mean, want.mean), 1e-6);
    EXPECT_LT(rel(r.t95[d].two_sigma, want.two_sigma), 1e-4);
  }
  // Porosity PDF: three spikes of one third each in 50 bins of width 0.02 (the +-0.02 alternation averages out).
  ASSERT_TRUE(r.has_pdf);
  EXPECT_EQ(r.pdf_snapshots, s.K * s.J);
  ASSERT_EQ(r.pdf.size(), 50u);
  double area = 0;
  for (int b = 0; b < 50; ++b) {
    area += r.pdf[b] * 0.02;
    const bool spike = b == 20 || b == 32 || b == 47;
    EXPECT_NEAR(r.pdf[b], spike ? (1.0 / 3.0) / 0.02 : 0.0, 1e-9) << "bin " << b;
  }
  EXPECT_NEAR(area, 1.0, 1e-12);
}

// The default PDF takes every cell of every snapshot as a sample: the +-0.02 alternation splits each spike in
// two of one sixth each, 0.39/0.43 (bins 19, 21), 0.63/0.67 (31, 33), 0.93/0.97 (46, 48).
TEST(MixingSynthetic, InstantaneousPorosityPdf) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  RunResult r;
  ASSERT_EQ(analyse_run(PETSC_COMM_WORLD, fx.run, fx.syn.options(fx.tmp.path + "/out_inst"), &r), 0);
  ASSERT_TRUE(r.has_pdf);
  ASSERT_EQ(r.pdf.size(), 50u);
  double area = 0;
  for (int b = 0; b < 50; ++b) {
    area += r.pdf[b] * 0.02;
    const bool spike = b == 19 || b == 21 || b == 31 || b == 33 || b == 46 || b == 48;
    EXPECT_NEAR(r.pdf[b], spike ? (1.0 / 6.0) / 0.02 : 0.0, 1e-9) << "bin " << b;
  }
  EXPECT_NEAR(area, 1.0, 1e-12);
}

TEST(MixingSynthetic, MixingNumbersAreBitwiseIndependentOfTheRankCount) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  Options o = fx.syn.options(fx.tmp.path + "/out_self");
  RunResult all, self;
  ASSERT_EQ(analyse_run(PETSC_COMM_WORLD, fx.run, o, &all), 0);
  // Every rank alone (1 rank) against all ranks together: the integer sums make M identical bit for bit.
  ASSERT_EQ(analyse_run(PETSC_COMM_SELF, fx.run, o, &self), 0);
  bool same = all.fits.size() == self.fits.size();
  for (size_t i = 0; same && i < all.fits.size(); ++i) {
    same = all.fits[i].M == self.fits[i].M && all.fits[i].t == self.fits[i].t;
    same = same && all.fits[i].fit.A == self.fits[i].fit.A && all.fits[i].fit.t95 == self.fits[i].fit.t95;
  }
  EXPECT_TRUE(all_ranks(same));
}

TEST(MixingSynthetic, ToolWritesCsvFilesAndPlots) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  Options o = fx.syn.options(fx.tmp.path + "/tool");
  o.plot = true; // matplotlib may be missing: then the tool says so and the CSVs remain
  o.directions = {true, false, true};
  std::vector<RunResult> res;
  o.runs = {fx.run, fx.run}; // the same run twice: the second label gets a suffix
  ASSERT_EQ(run_tool(PETSC_COMM_WORLD, o, &res), 0);
  ASSERT_EQ(res.size(), 2u);
  EXPECT_EQ(res[0].label, "p4bar");
  EXPECT_EQ(res[1].label, "p4bar_2");
  if (comm_rank() == 0) {
    const std::string d = o.out_dir + "/p4bar/";
    std::string w = slurp(d + "mixing_windows.csv");
    EXPECT_EQ(w.rfind("window,direction,t_start,t_end,n_samples,A,gamma,omega,t95,rms,converged,status,note\n", 0), 0u);
    EXPECT_NE(w.find(",measured,"), std::string::npos) << w;
    EXPECT_NE(w.find("\n0,x,0,"), std::string::npos) << w;
    EXPECT_EQ(w.find(",y,"), std::string::npos); // y not analysed
    std::string mx = slurp(d + "mixing_M_x.csv");
    EXPECT_EQ(mx.rfind("window,t_abs,t,M,M_fit\n", 0), 0u);
    EXPECT_EQ(std::count(mx.begin(), mx.end(), '\n'), 1 + fx.syn.K * fx.syn.J);
    EXPECT_TRUE(slurp(d + "mixing_M_y.csv").empty());
    EXPECT_NE(slurp(d + "porosity_pdf.csv").find("bin_lo,bin_hi,bin_centre,pdf"), std::string::npos);
    std::string sum = slurp(o.out_dir + "/t95_summary.csv");
    EXPECT_NE(sum.find("p4bar,"), std::string::npos);
    EXPECT_NE(sum.find(",400000,z,3,"), std::string::npos) << sum;
    // two runs, both at 4 bar: the trend of t95 with pressure has a row per analysed direction saying why there is
    // none (three runs with a standard error are needed; docs/mixing.md)
    std::string tr = slurp(o.out_dir + "/t95_pressure_trend.csv");
    EXPECT_EQ(tr.rfind("direction,n_runs,slope_per_doubling,slope_se,slope_se_from_errors,slope_in_se,t95_at_1bar,"
                       "chi2_dof,resolved,note\n", 0), 0u) << tr;
    EXPECT_NE(tr.find("\nz,2,nan,nan,nan,nan,nan,nan,no trend,\"a trend needs 3 or more points"), std::string::npos)
        << tr;
    EXPECT_EQ(tr.find("\ny,"), std::string::npos) << tr; // y not analysed
    const bool have_mpl = std::system("/usr/bin/python3 -c 'import matplotlib' > /dev/null 2>&1") == 0;
    EXPECT_EQ(access((o.out_dir + "/p4bar_2/mixing_windows.csv").c_str(), R_OK), 0);
    if (have_mpl) {
      for (const char *png : {"mixing_M_p4bar.png", "t95_vs_run.png", "porosity_pdf.png"})
        EXPECT_EQ(access((o.out_dir + "/" + png).c_str(), R_OK), 0) << png;
    }
  }
}

TEST(MixingSynthetic, MissingPythonKeepsTheCsvFiles) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  Options o = fx.syn.options(fx.tmp.path + "/nopython");
  o.plot = true;
  o.python = "/nonexistent/python3";
  o.directions = {false, false, true};
  o.runs = {fx.run};
  std::vector<RunResult> res;
  ASSERT_EQ(run_tool(PETSC_COMM_WORLD, o, &res), 0); // says so, no error
  if (comm_rank() == 0) {
    EXPECT_EQ(access((o.out_dir + "/t95_summary.csv").c_str(), R_OK), 0);
    EXPECT_NE(access((o.out_dir + "/t95_vs_run.png").c_str(), R_OK), 0);
  }
}
