// fluidbed-test: ranks=1,2 timeout=60 labels=gas
// Convection: steady flow accelerating through a porosity ramp (free slip, negligible viscosity).
//
// eps falls linearly from 1 to 0.5 over cells 10..29 of a 40-cell column; eps w = U, so w doubles. The
// continuum steady balance of eq. 1, d(eps rho w w)/dz = -eps dp/dz - eps rho g with eps w = U, is Bernoulli:
//     p_a - p_b = rho (w_b^2 - w_a^2)/2 + rho g (z_b - z_a).
// The discrete one (upwind, face k between cells k-1 and k, w_k = U/eps_f,k) is, exactly,
//     p_{k-1} - p_k = rho w_k (w_k - w_{k-1}) + rho g dz,
// which differs from Bernoulli by rho/2 sum (w_k - w_{k-1})^2: first order in dz. The test checks the discrete
// identity to solver tolerance, and Bernoulli within that first-order bound (and that the bound is small).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "test_gas_case.hpp"

using fb::testing::GasCase;

TEST(GasConvection, RampFollowsBernoulliAndTheDiscreteBalance) {
  GasCase c;
  ASSERT_EQ(c.make("-domain_lx 0.005 -domain_ly 0.005 -domain_lz 0.05 -grid_nx 4 -grid_ny 4 -grid_nz 40 "
                   "-gas_inflow_velocity 1.0 -gas_wall_bc free_slip -gas_viscosity 1e-12 "
                   "-pressure_ksp_rtol 1e-12 -pressure_ksp_atol 1e-14"),
            0);
  auto &g = c.gas;
  const int nz = 40;
  const double U = 1.0, dz = 0.05 / nz, rho = g.density();
  std::vector<double> eps(nz);
  for (int k = 0; k < nz; ++k) eps[k] = k < 10 ? 1.0 : (k < 30 ? 1.0 - 0.5 * (k - 9) / 20.0 : 0.5);
  ASSERT_EQ(fb::testing::set_cells(c.grid.dm(), g.porosity(), [&](int, int, int k) { return eps[k]; }), 0);
  ASSERT_EQ(g.set_uniform_flow(), 0);
  for (int s = 0; s < 5; ++s) ASSERT_EQ(g.step(1e-4), 0);

  // Section-averaged pressure per cell layer.
  std::vector<double> pl(nz, 0.0), p(nz, 0.0);
  const PetscScalar ***a;
  PetscInt xs, ys, zs, xm, ym, zm;
  DMDAGetCorners(c.grid.dm(), &xs, &ys, &zs, &xm, &ym, &zm);
  DMDAVecGetArrayRead(c.grid.dm(), g.pressure(), &a);
  for (PetscInt k = zs; k < zs + zm; ++k)
    for (PetscInt j = ys; j < ys + ym; ++j)
      for (PetscInt i = xs; i < xs + xm; ++i) pl[k] += a[k][j][i] / 16.0;
  DMDAVecRestoreArrayRead(c.grid.dm(), g.pressure(), &a);
  MPI_Allreduce(pl.data(), p.data(), nz, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);

  const int ka = 5, kb = 35;
  auto w_face = [&](int k) { return U / (0.5 * (eps[k - 1] + eps[k])); };
  double discrete = 0, first_order = 0;
  for (int k = ka + 1; k <= kb; ++k) {
    double dw = w_face(k) - w_face(k - 1);
    discrete += rho * w_face(k) * dw + rho * 9.81 * dz;
    first_order += 0.5 * rho * dw * dw;
  }
  const double wa = U / eps[ka], wb = U / eps[kb];
  const double bernoulli = 0.5 * rho * (wb * wb - wa * wa) + rho * 9.81 * (kb - ka) * dz;
  const double dp = p[ka] - p[kb];
  PetscPrintf(PETSC_COMM_WORLD,
              "convection ramp: dp = %.9f Pa, discrete balance %.9f Pa, Bernoulli %.6f Pa (first-order term %.4f Pa "
              "= %.2f %%)\n",
              dp, discrete, bernoulli, first_order, 100 * first_order / bernoulli);
  EXPECT_NEAR(dp, discrete, 1e-9 * bernoulli);
  EXPECT_NEAR(dp - bernoulli, first_order, 1e-9 * bernoulli); // the whole difference is the upwind term
  EXPECT_LT(first_order, 0.03 * bernoulli);
  EXPECT_NEAR(dp, bernoulli, 0.03 * bernoulli);
}
