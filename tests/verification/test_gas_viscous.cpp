// fluidbed-test: ranks=1,2 timeout=60 labels=gas
// Viscous stress with varying porosity: div(eps sigma) with sigma = mu (grad u + grad u^T) - 2/3 mu div(u) I.
//
// Steady 1D flow (free slip, no convection, no gravity) through a smooth porosity dip
//   eps(z) = 0.75 + 0.25 cos(2 pi (z - z0) / L)  on z0 <= z <= z0 + L, 1 outside   (C1: eps' = 0 at both ends)
// has eps w = U (so div u = w' != 0: the volume-averaged gas is not solenoidal) and the balance
//   0 = -eps dp/dz + d/dz(eps sigma_zz),  sigma_zz = 2 mu w' - 2/3 mu w' = 4/3 mu w'
//   =>  p_b - p_a = int_a^b (4/3) mu (eps' w' / eps + w'') dz,   w = U/eps,
// evaluated here by Simpson's rule on 20000 intervals. The factor 4/3 holds only with the -2/3 div u term (2 without
// it), so the test pins the full stress. The scheme is second order: the error on 40 and 80 cells must
// fall by ~4 from 80 to 160 cells (observed order in [1.7, 2.3]) and be below 0.5 % on 160 (measured 1 % on 80).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "test_gas_case.hpp"

using fb::testing::GasCase;

namespace {
constexpr double kH = 0.05, kZ0 = 0.0125, kL = 0.025, kU = 0.1, kMu = 0.01;

double eps_of(double z) {
  if (z < kZ0 || z > kZ0 + kL) return 1.0;
  return 0.75 + 0.25 * std::cos(2 * M_PI * (z - kZ0) / kL);
}

// p(z_a) - p(z_b) of the continuum problem.
double analytic_dp(double za, double zb) {
  auto f = [](double z) {
    if (z < kZ0 || z > kZ0 + kL) return 0.0;
    const double k = 2 * M_PI / kL, t = k * (z - kZ0);
    const double e = 0.75 + 0.25 * std::cos(t), e1 = -0.25 * k * std::sin(t), e2 = -0.25 * k * k * std::cos(t);
    const double w1 = -kU * e1 / (e * e), w2 = -kU * (e2 / (e * e) - 2 * e1 * e1 / (e * e * e));
    return (4.0 / 3.0) * kMu * (e1 * w1 / e + w2);
  };
  const int n = 20000;
  const double h = (zb - za) / n;
  double s = f(za) + f(zb);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4 : 2) * f(za + i * h);
  return -s * h / 3; // p_a - p_b = -(p_b - p_a)
}

double run(int nz) {
  GasCase c;
  char opts[512];
  // nu = 8.4e-3 m^2/s: the explicit diffusion limit 1/(2 (4/3) nu sum 1/h^2) is 5.8e-6 s on 160 cells (h = 0.3125 mm
  // along z, 1.25 mm across); dt = 2e-6 s.
  std::snprintf(opts, sizeof opts,
                "-domain_lx 0.005 -domain_ly 0.005 -domain_lz 0.05 -grid_nx 4 -grid_ny 4 -grid_nz %d "
                "-gas_inflow_velocity 0.1 -gas_wall_bc free_slip -gas_viscosity 0.01 -gas_convection none "
                "-domain_gravity 0 -pressure_ksp_rtol 1e-12 -pressure_ksp_atol 1e-14",
                nz);
  EXPECT_EQ(c.make(opts), 0);
  auto &g = c.gas;
  const double dz = kH / nz;
  EXPECT_EQ(fb::testing::set_cells(c.grid.dm(), g.porosity(), [&](int, int, int k) { return eps_of((k + 0.5) * dz); }),
            0);
  EXPECT_EQ(g.set_uniform_flow(), 0);
  for (int s = 0; s < 4; ++s) EXPECT_EQ(g.step(2e-6), 0);
  // p at the cell centres of the layers nz/8 and 7 nz/8 (outside the dip), from rank-local sums.
  const int ka = nz / 8, kb = 7 * nz / 8;
  const PetscScalar ***a;
  PetscInt xs, ys, zs, xm, ym, zm;
  DMDAGetCorners(c.grid.dm(), &xs, &ys, &zs, &xm, &ym, &zm);
  DMDAVecGetArrayRead(c.grid.dm(), g.pressure(), &a);
  double loc = 0, dp = 0;
  for (PetscInt j = ys; j < ys + ym; ++j)
    for (PetscInt i = xs; i < xs + xm; ++i) {
      if (ka >= zs && ka < zs + zm) loc += a[ka][j][i] / 16;
      if (kb >= zs && kb < zs + zm) loc -= a[kb][j][i] / 16;
    }
  DMDAVecRestoreArrayRead(c.grid.dm(), g.pressure(), &a);
  MPI_Allreduce(&loc, &dp, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  return dp;
}
} // namespace

TEST(GasViscous, VariablePorosityNormalStress) {
  // za, zb are the same cell centres on both grids: (nz/8 + 1/2) dz differs, so evaluate per grid.
  double dp80 = run(80), dp160 = run(160);
  double ex80 = analytic_dp((10 + 0.5) * kH / 80, (70 + 0.5) * kH / 80);
  double ex160 = analytic_dp((20 + 0.5) * kH / 160, (140 + 0.5) * kH / 160);
  double e80 = std::fabs(dp80 / ex80 - 1), e160 = std::fabs(dp160 / ex160 - 1);
  double order = std::log(e80 / e160) / std::log(2.0);
  PetscPrintf(PETSC_COMM_WORLD,
              "viscous dip: dp = %.6e Pa (80 cells, analytic %.6e, err %.2e), %.6e Pa (160 cells, analytic %.6e, "
              "err %.2e), order %.2f\n",
              dp80, ex80, e80, dp160, ex160, e160, order);
  // With 2 mu w' instead of 4/3 mu w' the result would be 50 % off; a missing eps inside the divergence, more.
  EXPECT_LT(e160, 0.005);
  EXPECT_GT(order, 1.7);
  EXPECT_LT(order, 2.3);
}
