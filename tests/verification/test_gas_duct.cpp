// fluidbed-test: ranks=1,2 timeout=180 labels=gas
// Laminar flow in a square duct with no-slip walls against the analytic Fourier-series profile.
//
// Duct of side W = 10 mm (15 x 15 cells, odd so that a cell centre sits on the axis), length 4W (24 cells),
// uniform inflow U = 1.5 mm/s of air (Re = U W / nu = 1: the entrance length is ~0.6 W, so the section at
// z = 2W is developed and 2W upstream of the zero-gradient outlet). Started from rest, the profile develops by
// viscous diffusion; its slowest mode decays like exp(-2 pi^2 nu t / W^2), e-folding 0.34 s; 2.5 s of flow time are
// 7.4 e-foldings: transient below 1e-3.
//
// Analytic (e.g. White, Viscous Fluid Flow, eq. 3-48), -a < x, y < a:
//   w(x, y) ~ sum_{n odd} (-1)^((n-1)/2) n^-3 [1 - cosh(n pi y / 2a) / cosh(n pi / 2)] cos(n pi x / 2a)
//   mean    ~ sum_{n odd} n^-4 (2 - 4 tanh(n pi / 2) / (n pi)) / pi,   w_max / w_mean = 2.0963.
// Tolerance 2 %: the second-order scheme has an O((h/W)^2) error, measured 1.3 % at 15 cells and 3.4 % at 9;
// the test also checks that order and the Richardson-extrapolated ratio.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "test_gas_case.hpp"

using fb::testing::GasCase;

namespace {
double series(double x, double y, double a) { // w shape, unnormalised
  double s = 0;
  for (int n = 1; n < 200; n += 2) {
    double sg = ((n - 1) / 2) % 2 ? -1.0 : 1.0;
    double ch = std::cosh(n * M_PI * y / (2 * a)) / std::cosh(n * M_PI / 2);
    s += sg / (n * (double)n * n) * (1 - ch) * std::cos(n * M_PI * x / (2 * a));
  }
  return s;
}
double series_mean() {
  double s = 0;
  for (int n = 1; n < 200; n += 2) s += (2.0 - 4.0 * std::tanh(n * M_PI / 2) / (n * M_PI)) / (M_PI * std::pow(n, 4));
  return s;
}
} // namespace

TEST(GasDuct, AnalyticSeriesReference) {
  // The reference itself: the classical ratio for a square duct.
  EXPECT_NEAR(series(0, 0, 1) / series_mean(), 2.0963, 1e-4);
}

namespace {
struct DuctResult {
  double ratio, l2;
};

// Runs the duct on N x N x NZ cells to t = steps dt and samples the z-face plane k (z = 2W).
DuctResult run_duct(int N, int NZ, int k_sample, int steps, double dt) {
  const double W = 0.01, U = 1.5e-3;
  GasCase c;
  char opts[512];
  // The operator is the same every step here (eps, B fixed), so the AMG hierarchy is built once.
  std::snprintf(opts, sizeof opts,
                "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.04 -grid_nx %d -grid_ny %d -grid_nz %d "
                "-gas_inflow_velocity 1.5e-3 -gas_wall_bc no_slip -gas_flow_step %g "
                "-pressure_ksp_reuse_preconditioner",
                N, N, NZ, dt);
  EXPECT_EQ(c.make(opts), 0);
  auto &g = c.gas;
  const double nu = g.viscosity() / g.density();
  EXPECT_NEAR(U * W / nu, 1.0, 0.02);
  for (int s = 0; s < steps; ++s) EXPECT_EQ(g.step(dt), 0);

  // Gather w on the sample plane (each rank its owned faces, summed into a full array).
  std::vector<double> w(N * N, 0.0), all(N * N, 0.0);
  const PetscScalar ****a;
  PetscInt xs, ys, zs, xm, ym, zm;
  DMDAGetCorners(g.face_dm(), &xs, &ys, &zs, &xm, &ym, &zm);
  DMDAVecGetArrayDOFRead(g.face_dm(), g.velocity(), &a);
  if (k_sample >= zs && k_sample < zs + zm)
    for (PetscInt j = ys; j < std::min<PetscInt>(ys + ym, N); ++j)
      for (PetscInt i = xs; i < std::min<PetscInt>(xs + xm, N); ++i) w[j * N + i] = a[k_sample][j][i][2];
  DMDAVecRestoreArrayDOFRead(g.face_dm(), g.velocity(), &a);
  MPI_Allreduce(w.data(), all.data(), N * N, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  double mean = 0;
  for (double v : all) mean += v;
  mean /= N * N;
  EXPECT_NEAR(mean, U, 1e-9 * U); // continuity, exactly (eps = 1)
  const double half = W / 2, h = W / N, ref_mean = series_mean();
  double num = 0, den = 0;
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i) {
      double ref = U * series((i + 0.5) * h - half, (j + 0.5) * h - half, half) / ref_mean;
      num += std::pow(all[j * N + i] - ref, 2), den += ref * ref;
    }
  DuctResult r{all[(N / 2) * N + N / 2] / mean, std::sqrt(num / den)};
  PetscPrintf(PETSC_COMM_WORLD, "duct %2d x %2d x %2d: w_max/w_mean = %.5f (analytic 2.09626), L2 profile error %.3e\n",
              N, N, NZ, r.ratio, r.l2);
  return r;
}
} // namespace

// Two grids, both developed (t = 2.5 s = 7.4 e-foldings of the slowest mode), diffusion number 0.5 of the limit.
TEST(GasDuct, DevelopedProfileMatchesFourierSeries) {
  DuctResult coarse = run_duct(9, 16, 8, 420, 6e-3);
  DuctResult fine = run_duct(15, 24, 12, 1000, 2.5e-3);
  const double exact = 2.0963;
  EXPECT_NEAR(fine.ratio, exact, 0.02 * exact);
  EXPECT_LT(fine.l2, 0.02);
  // The scheme is second order: the error ratio between h = W/9 and W/15 is (15/9)^2 = 2.78 for order 2;
  // accept an observed order in [1.6, 2.4], and the Richardson extrapolation must land within 0.5 %.
  double order = std::log((exact - coarse.ratio) / (exact - fine.ratio)) / std::log(15.0 / 9.0);
  double r = std::pow(15.0 / 9.0, 2.0);
  double extrapolated = fine.ratio + (fine.ratio - coarse.ratio) / (r - 1.0);
  PetscPrintf(PETSC_COMM_WORLD, "duct: observed order %.3f, Richardson-extrapolated w_max/w_mean %.5f\n", order,
              extrapolated);
  EXPECT_GT(order, 1.6);
  EXPECT_LT(order, 2.4);
  EXPECT_NEAR(extrapolated, exact, 0.005 * exact);
}
