// fluidbed-test: ranks=1,2 timeout=120 labels=gas
// Fields-only fixed bed: the coupling's deposit for particles at rest, prescribed by hand, must give the
// pressure drop of the drag law.
//
// A layer 10 mm <= z < 40 mm of a 10 x 10 x 60 mm box holds eps = 0.4 and, on every face inside it,
// B = sum V_p beta/(1-eps) / V_cell = phi * beta/phi = beta(eps, Re) with v = 0 (Bv = 0); Re = eps rho |u| d/mu
// with the interstitial u = U/eps, i.e. Re = rho U d / mu. In the layer the flow is uniform, so the z-momentum
// balance of eq. 1 at steady state is
//     0 = -eps dp/dz - beta u - eps rho g   =>   -dp/dz = beta U / eps^2 + rho g,
// and between two cell centres a distance L apart inside the layer  dp = (beta U / eps^2 + rho g) L.
// (The same relation is the Carman-Kozeny/Ergun form of the law, see test_drag.) Measured between the centres of
// cells 12 and 28 (L = 16 dz), away from the layer's ends.
//  * free-slip walls: the discrete flow is exactly 1D, so dp must match to solver tolerance (1e-9);
//  * no-slip walls: wall friction adds ~2 eps mu u/(h/2)/h per wall cell against beta u, a Brinkman layer of
//    sqrt(eps mu/beta) = 24 um << h: < 0.1 %; asserted within 1 %.
#include <gtest/gtest.h>

#include <cmath>

#include "fluidbed/coupling/drag.hpp"
#include "test_gas_case.hpp"

using fb::testing::GasCase;

namespace {
constexpr double kU = 0.1, kEps = 0.4, kD = 5e-4;
constexpr int kLo = 8, kHi = 32; // layer cells [kLo, kHi) of 48

struct BedResult {
  double dp_measured, dp_expected, beta;
};

BedResult run_bed(const char *wall, fb::coupling::drag::Law law) {
  GasCase c;
  std::string opts = std::string("-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.06 -grid_nx 8 -grid_ny 8 -grid_nz 48 "
                                 "-gas_inflow_velocity 0.1 -pressure_ksp_rtol 1e-12 -pressure_ksp_atol 1e-14 "
                                 "-gas_wall_bc ") +
                     wall;
  EXPECT_EQ(c.make(opts), 0);
  auto &g = c.gas;
  const double rho = g.density(), mu = g.viscosity();
  const double beta = fb::coupling::drag::beta(law, kEps, kU / kEps, kD, rho, mu);
  auto in_bed = [](int k) { return k >= kLo && k < kHi; };
  EXPECT_EQ(fb::testing::set_cells(c.grid.dm(), g.porosity(), [&](int, int, int k) { return in_bed(k) ? kEps : 1.0; }),
            0);
  // The deposit: full beta on faces whose two cells are in the bed, half on the z-faces closing it (what a
  // volume-weighting kernel gives there).
  EXPECT_EQ(fb::testing::set_faces(c.gas.face_dm(), g.drag_coefficient(),
                                   [&](int cc, int, int, int k) {
                                     if (cc < 2) return in_bed(k) ? beta : 0.0;
                                     return 0.5 * beta * ((in_bed(k - 1) ? 1 : 0) + (in_bed(k) ? 1 : 0));
                                   }),
            0);
  EXPECT_EQ(g.set_uniform_flow(), 0);
  double prev = 0, dp = 0; // dp of the previous and the current step
  for (int s = 0; s < 30; ++s) {
    EXPECT_EQ(g.step(1e-4), 0);
    // p at the centres of cells (i, j, 12) and (i, j, 28), averaged over the section.
    const PetscScalar ***p;
    PetscInt xs, ys, zs, xm, ym, zm;
    DMDAGetCorners(c.grid.dm(), &xs, &ys, &zs, &xm, &ym, &zm);
    DMDAVecGetArrayRead(c.grid.dm(), g.pressure(), &p);
    double loc = 0;
    for (PetscInt j = ys; j < ys + ym; ++j)
      for (PetscInt i = xs; i < xs + xm; ++i) {
        if (12 >= zs && 12 < zs + zm) loc += p[12][j][i];
        if (28 >= zs && 28 < zs + zm) loc -= p[28][j][i];
      }
    DMDAVecRestoreArrayRead(c.grid.dm(), g.pressure(), &p);
    prev = dp;
    MPI_Allreduce(&loc, &dp, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
    dp /= 64.0;
  }
  EXPECT_LT(std::fabs(dp - prev), 1e-9 * std::fabs(dp)) << "not steady";
  const double L = 16 * 0.06 / 48;
  return {dp, (beta * kU / (kEps * kEps) + rho * 9.81) * L, beta};
}
} // namespace

TEST(GasPackedBed, PressureDropFreeSlipExact) {
  for (auto law : {fb::coupling::drag::Law::KochHill, fb::coupling::drag::Law::Gidaspow, fb::coupling::drag::Law::Beetstra}) {
    BedResult r = run_bed("free_slip", law);
    PetscPrintf(PETSC_COMM_WORLD, "packed bed (%s, free slip): beta = %.2f, dp = %.6f Pa, expected %.6f Pa, rel %.2e\n",
                fb::coupling::drag::law_name(law), r.beta, r.dp_measured, r.dp_expected,
                std::fabs(r.dp_measured / r.dp_expected - 1));
    EXPECT_NEAR(r.dp_measured, r.dp_expected, 1e-9 * r.dp_expected);
  }
}

TEST(GasPackedBed, PressureDropNoSlipWithinOnePercent) {
  BedResult r = run_bed("no_slip", fb::coupling::drag::Law::KochHill);
  PetscPrintf(PETSC_COMM_WORLD, "packed bed (koch_hill, no slip): dp = %.6f Pa, expected %.6f Pa, rel %.2e\n",
              r.dp_measured, r.dp_expected, std::fabs(r.dp_measured / r.dp_expected - 1));
  EXPECT_NEAR(r.dp_measured, r.dp_expected, 0.01 * r.dp_expected);
}
