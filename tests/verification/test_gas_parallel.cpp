// fluidbed-test: ranks=1,2 timeout=120 labels=gas
// The same 3D scene on all ranks of the test (PETSC_COMM_WORLD) and, redundantly on every rank, serially
// (PETSC_COMM_SELF): the fields must agree to solver tolerance. The scene exercises every term: a Gaussian
// cluster of particles (eps down to 0.45) rising and drifting through the box, its Koch-Hill drag deposited
// on the faces with a particle velocity (Bv != 0), d eps/dt != 0, no-slip walls, upwind convection, gravity.
//
// Tolerance: the pressure solve runs to rtol 1e-12; GAMG builds different hierarchies on 1 and 2 ranks, so
// the iterates differ at that level, amplified over 10 steps by at most the condition of the step map.
// Asserted: relative max difference <= 1e-8 on 2 ranks, and bitwise equality on 1 rank (the same
// arithmetic in the same order: a run is reproducible).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <petsctime.h>

#include "fluidbed/coupling/drag.hpp"
#include "test_gas_case.hpp"

using fb::testing::GasCase;

namespace {
const char *kOpts = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 "
                    "-gas_inflow_velocity 0.15 -gas_wall_bc no_slip -pressure_ksp_rtol 1e-12 "
                    "-pressure_ksp_atol 1e-14";
constexpr double kD = 5e-4, kDt = 1e-4;
const double kVp[3] = {0.02, 0.0, 0.05}; // particle velocity of the cluster [m/s]

double cluster_eps(double x, double y, double z, int s) {
  const double cx = 0.004 + kVp[0] * s * kDt * 10, cy = 0.006, cz = 0.007 + kVp[2] * s * kDt * 10, sg = 0.0025;
  double r2 = (x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz);
  return 1.0 - 0.55 * std::exp(-r2 / (2 * sg * sg));
}

PetscErrorCode set_scene(GasCase &c, int s) {
  PetscFunctionBeginUser;
  auto &g = c.gas;
  const double h = 0.01 / 8;
  auto eps_cell = [&](int i, int j, int k) { return cluster_eps((i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h, s); };
  PetscCall(fb::testing::set_cells(c.grid.dm(), g.porosity(), eps_cell));
  // beta per cell at a nominal slip U/eps; on a face the mean of its two cells (clamped to the grid).
  auto beta_cell = [&](int i, int j, int k) {
    i = std::clamp(i, 0, 7), j = std::clamp(j, 0, 7), k = std::clamp(k, 0, 15);
    double e = eps_cell(i, j, k);
    return fb::coupling::drag::beta(fb::coupling::drag::Law::KochHill, e, 0.15 / e, kD, g.density(), g.viscosity());
  };
  auto B = [&](int cc, int i, int j, int k) {
    int m[3] = {i, j, k};
    m[cc] -= 1;
    return 0.5 * (beta_cell(i, j, k) + beta_cell(m[0], m[1], m[2]));
  };
  PetscCall(fb::testing::set_faces(g.face_dm(), g.drag_coefficient(), B));
  PetscCall(fb::testing::set_faces(g.face_dm(), g.drag_source(),
                                   [&](int cc, int i, int j, int k) { return B(cc, i, j, k) * kVp[cc]; }));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode run(GasCase &c, MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscCall(c.make(kOpts, comm));
  PetscCall(set_scene(c, 0));
  PetscCall(c.gas.set_uniform_flow());
  for (int s = 0; s < 10; ++s) {
    PetscCall(set_scene(c, s));
    PetscCall(c.gas.step(kDt));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

TEST(GasParallel, SameFieldsOnAnyRankCount) {
  GasCase par, ser;
  ASSERT_EQ(run(par, PETSC_COMM_WORLD), 0);
  ASSERT_EQ(run(ser, PETSC_COMM_SELF), 0);

  // The scene is physical: mass balance holds in both.
  for (GasCase *c : {&par, &ser}) {
    auto b = c->gas.last_balance();
    EXPECT_LT(std::fabs(b.inflow - b.outflow - b.storage) / b.inflow, 1e-9);
    EXPECT_GT(std::fabs(b.storage) / b.inflow, 1e-3); // d eps/dt really is non-zero
    EXPECT_LT(c->gas.last_stats().mass_residual, 1e-9);
  }

  // Compare this rank's owned points of the parallel run with the serial run (which holds everything).
  double du = 0, umax = 0, dpr = 0, pmax = 0;
  {
    const PetscScalar ****a, ****b;
    PetscInt xs, ys, zs, xm, ym, zm;
    DMDAGetCorners(par.gas.face_dm(), &xs, &ys, &zs, &xm, &ym, &zm);
    DMDAVecGetArrayDOFRead(par.gas.face_dm(), par.gas.velocity(), &a);
    DMDAVecGetArrayDOFRead(ser.gas.face_dm(), ser.gas.velocity(), &b);
    for (PetscInt k = zs; k < zs + zm; ++k)
      for (PetscInt j = ys; j < ys + ym; ++j)
        for (PetscInt i = xs; i < xs + xm; ++i)
          for (int cc = 0; cc < 3; ++cc) {
            du = std::max(du, std::fabs(a[k][j][i][cc] - b[k][j][i][cc]));
            umax = std::max(umax, std::fabs(b[k][j][i][cc]));
          }
    DMDAVecRestoreArrayDOFRead(par.gas.face_dm(), par.gas.velocity(), &a);
    DMDAVecRestoreArrayDOFRead(ser.gas.face_dm(), ser.gas.velocity(), &b);
  }
  {
    const PetscScalar ***a, ***b;
    PetscInt xs, ys, zs, xm, ym, zm;
    DMDAGetCorners(par.gas.cell_dm(), &xs, &ys, &zs, &xm, &ym, &zm);
    DMDAVecGetArrayRead(par.gas.cell_dm(), par.gas.pressure(), &a);
    DMDAVecGetArrayRead(ser.gas.cell_dm(), ser.gas.pressure(), &b);
    for (PetscInt k = zs; k < zs + zm; ++k)
      for (PetscInt j = ys; j < ys + ym; ++j)
        for (PetscInt i = xs; i < xs + xm; ++i) {
          dpr = std::max(dpr, std::fabs(a[k][j][i] - b[k][j][i]));
          pmax = std::max(pmax, std::fabs(b[k][j][i]));
        }
    DMDAVecRestoreArrayRead(par.gas.cell_dm(), par.gas.pressure(), &a);
    DMDAVecRestoreArrayRead(ser.gas.cell_dm(), ser.gas.pressure(), &b);
  }
  double loc[4] = {du, dpr, umax, pmax}, mx[4];
  MPI_Allreduce(loc, mx, 4, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  const double all[2] = {mx[0] / mx[2], mx[1] / mx[3]};
  umax = mx[2], pmax = mx[3];
  int np = fb::testing::comm_size();
  PetscPrintf(PETSC_COMM_WORLD,
              "parallel vs serial on %d ranks: max |du|/max|u| = %.3e, max |dp|/max|p| = %.3e (u_max %.4f m/s, "
              "p_max %.4f Pa, ksp its %d)\n",
              np, all[0], all[1], umax, pmax, par.gas.last_stats().ksp_iterations);
  if (np == 1) {
    EXPECT_EQ(all[0], 0.0);
    EXPECT_EQ(all[1], 0.0);
  } else {
    EXPECT_LT(all[0], 1e-8);
    EXPECT_LT(all[1], 1e-8);
  }
}

// Pressure-solver measurements for docs/gas.md (not part of the suite; run by hand):
//   FB_BENCH_GRID="20 20 80" FB_BENCH_OPTS="-pressure_pc_type hypre" mpiexec -n 1 build/tests/test_gas_parallel
//     --gtest_also_run_disabled_tests --gtest_filter='*Bench*'
// The seed's box at 1 bar: a bed of eps 0.4 in the lower 40 % with two bubbles (eps up to 0.95), Koch-Hill B on
// the faces, U = 0.265 m/s, 10 flow steps of 1e-4 s; reports KSP iterations and solve time per step.
TEST(GasBench, DISABLED_PressureSolvers) {
  int nx = 20, ny = 20, nz = 80;
  if (const char *g = std::getenv("FB_BENCH_GRID")) std::sscanf(g, "%d %d %d", &nx, &ny, &nz);
  const char *extra = std::getenv("FB_BENCH_OPTS");
  char opts[1024];
  std::snprintf(opts, sizeof opts,
                "-domain_lx 0.025 -domain_ly 0.025 -domain_lz 0.1 -grid_nx %d -grid_ny %d -grid_nz %d "
                "-gas_inflow_velocity 0.265 %s",
                nx, ny, nz, extra ? extra : "");
  GasCase c;
  ASSERT_EQ(c.make(opts), 0);
  auto &g = c.gas;
  const double hx = 0.025 / nx, hy = 0.025 / ny, hz = 0.1 / nz;
  auto eps_at = [&](int i, int j, int k) {
    double x = (i + 0.5) * hx, y = (j + 0.5) * hy, z = (k + 0.5) * hz;
    if (z > 0.04) return 1.0;
    double b1 = std::exp(-((x - 0.008) * (x - 0.008) + (y - 0.012) * (y - 0.012) + (z - 0.02) * (z - 0.02)) / 2e-5);
    double b2 = std::exp(-((x - 0.018) * (x - 0.018) + (y - 0.01) * (y - 0.01) + (z - 0.032) * (z - 0.032)) / 1e-5);
    return std::min(0.95, 0.4 + 0.55 * (b1 + b2));
  };
  ASSERT_EQ(fb::testing::set_cells(c.grid.dm(), g.porosity(), eps_at), 0);
  auto beta_cell = [&](int i, int j, int k) {
    i = std::clamp(i, 0, nx - 1), j = std::clamp(j, 0, ny - 1), k = std::clamp(k, 0, nz - 1);
    double e = eps_at(i, j, k);
    return fb::coupling::drag::beta(fb::coupling::drag::Law::KochHill, e, 0.265 / e, kD, g.density(), g.viscosity());
  };
  ASSERT_EQ(fb::testing::set_faces(g.face_dm(), g.drag_coefficient(),
                                   [&](int cc, int i, int j, int k) {
                                     int m[3] = {i, j, k};
                                     m[cc] -= 1;
                                     return 0.5 * (beta_cell(i, j, k) + beta_cell(m[0], m[1], m[2]));
                                   }),
            0);
  ASSERT_EQ(g.set_uniform_flow(), 0);
  int its = 0;
  double t_solve = 0, t_step = 0;
  const int steps = 10;
  for (int s = 0; s < steps; ++s) {
    PetscLogDouble t0, t1;
    PetscTime(&t0);
    ASSERT_EQ(g.step(1e-4), 0);
    PetscTime(&t1);
    if (s == 0) continue; // the first step is the start-up projection
    its += g.last_stats().ksp_iterations, t_solve += g.last_stats().solve_seconds, t_step += t1 - t0;
  }
  KSPType kt;
  PCType pt;
  PC pc;
  KSPGetType(g.pressure_ksp(), &kt);
  KSPGetPC(g.pressure_ksp(), &pc);
  PCGetType(pc, &pt);
  PetscPrintf(PETSC_COMM_WORLD,
              "bench %dx%dx%d on %d ranks, %s+%s %s: %.1f its/step, solve %.4f s/step, whole step %.4f s, mass "
              "residual %.2e\n",
              nx, ny, nz, fb::testing::comm_size(), kt, pt, extra ? extra : "", its / double(steps - 1),
              t_solve / (steps - 1), t_step / (steps - 1), g.last_stats().mass_residual);
}
