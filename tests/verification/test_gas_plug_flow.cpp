// fluidbed-test: ranks=1,2 timeout=120 labels=gas
// Plug flow through an empty box with free-slip walls: the exact solution is w = U/eps, u = v = 0, and the
// discrete one must reproduce it to solver tolerance; every step conserves mass (inflow = outflow + storage).
#include <gtest/gtest.h>

#include <cmath>

#include "fluidbed/h5/h5.hpp"
#include "run_case.hpp"
#include "test_gas_case.hpp"

using fb::testing::GasCase;

namespace {
// Grid 8 x 8 x 32 in a 10 x 10 x 40 mm box, air at 1 bar, U = 0.2 m/s. The pressure solver runs to
// rtol 1e-10 / atol 1e-12 (in units of one cell's inflow flux), so deviations from the exact uniform field and
// mass residuals are bounded by ~1e-10 relative; 1e-8 leaves room for accumulation over the steps.
const char *kOpts = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.04 -grid_nx 8 -grid_ny 8 -grid_nz 32 "
                    "-gas_inflow_velocity 0.2 -gas_wall_bc free_slip -pressure_ksp_rtol 1e-10 "
                    "-pressure_ksp_atol 1e-12";
constexpr double kU = 0.2;
} // namespace

TEST(GasPlugFlow, EmptyBoxStaysUniformAndConservesMass) {
  GasCase c;
  ASSERT_EQ(c.make(kOpts), 0);
  auto &g = c.gas;
  const int nx = c.grid.n[0], ny = c.grid.n[1];
  const double Q = kU * 0.01 * 0.01;
  for (int s = 0; s < 40; ++s) { // from rest: the first projection already makes it uniform
    ASSERT_EQ(g.step(1e-4), 0);
    // Deviation from w = U on every z-face, and |u|, |v| on every real face.
    double dev = fb::testing::max_over_faces(g.face_dm(), g.velocity(), [&](int cc, int i, int j, int k, double v) {
      if (cc == 2 && i < nx && j < ny) return std::fabs(v - kU) / kU;
      return std::fabs(v) / kU;
    });
    EXPECT_LT(dev, 1e-8) << "step " << s;
    auto b = g.last_balance();
    EXPECT_NEAR(b.inflow, Q, 1e-12 * Q);
    EXPECT_LT(std::fabs(b.outflow - b.inflow) / Q, 1e-9) << "step " << s;
    EXPECT_LT(g.last_stats().mass_residual, 1e-8) << "step " << s;
    EXPECT_NEAR(g.last_stats().max_velocity, kU, 1e-8 * kU);
  }
  // Steady: the pressure is the hydrostatic gas head only, p(z) = rho g (H - z) at the cell centres.
  double rho = g.density(), H = 0.04, dz = H / 32;
  double pmax;
  VecMax(g.pressure(), nullptr, &pmax);
  EXPECT_NEAR(pmax, rho * 9.81 * (H - 0.5 * dz), 1e-6 * rho * 9.81 * H);
  PetscPrintf(PETSC_COMM_WORLD, "plug flow: rho = %.6f kg/m^3, ksp its last step %d, mass residual %.3e\n", rho,
              g.last_stats().ksp_iterations, g.last_stats().mass_residual);
}

// Porosity varying in z and in time (a layer loosening): superficial velocity eps w must then vary by exactly
// the storage, inflow = outflow + sum V d(eps)/dt, and stay uniform across the section.
TEST(GasPlugFlow, TimeVaryingPorosityMassBalance) {
  GasCase c;
  ASSERT_EQ(c.make(kOpts), 0);
  auto &g = c.gas;
  const int nx = c.grid.n[0], ny = c.grid.n[1];
  const double Q = kU * 0.01 * 0.01;
  auto eps_at = [](int k, int s) { return (k >= 10 && k < 20) ? 0.5 + 0.004 * s : 1.0; };
  for (int s = 0; s < 30; ++s) {
    ASSERT_EQ(fb::testing::set_cells(c.grid.dm(), g.porosity(), [&](int, int, int k) { return eps_at(k, s); }), 0);
    ASSERT_EQ(g.step(1e-4), 0);
    auto b = g.last_balance();
    // Layer of 10 cells, 8 x 8 cross-section; d eps/dt = 0.004 / 1e-4 = 40 1/s from the second step on.
    double storage = s == 0 ? 0.0 : 40.0 * 0.01 * 0.01 * 10 * (0.04 / 32);
    EXPECT_NEAR(b.storage, storage, 1e-10 * Q);
    EXPECT_LT(std::fabs(b.inflow - b.outflow - b.storage) / Q, 1e-9) << "step " << s;
    EXPECT_LT(g.last_stats().mass_residual, 1e-8);
    // Superficial velocity above the layer: U - storage / area, uniform over the section.
    double Wtop = (Q - storage) / (0.01 * 0.01);
    double dev = fb::testing::max_over_faces(g.face_dm(), g.velocity(), [&](int cc, int i, int j, int k, double v) {
      if (cc == 2 && i < nx && j < ny && k > 20) return std::fabs(v - Wtop) / kU;
      return 0.0;
    });
    EXPECT_LT(dev, 1e-8) << "step " << s;
  }
}

// The same loosening layer, its porosity rising at 40 1/s in time, through a change of flow step (5 steps of 1e-4 s,
// then 5 of 5e-5 s; a restart with another gas_flow_step does this): the storage is the rate times the volume at
// every step, the one after the change included. eps_old is one step back, so the rate is over that step's length;
// divided by the new step it came out twice the rate (80 1/s) at the change: a pressure spike in the series.
TEST(GasPlugFlow, StorageRateHoldsAcrossAChangedFlowStep) {
  GasCase c;
  ASSERT_EQ(c.make(kOpts), 0);
  auto &g = c.gas;
  const double Q = kU * 0.01 * 0.01, layer = 0.01 * 0.01 * 10 * (0.04 / 32);
  double t = 0;
  for (int s = 0; s < 10; ++s) {
    const double dt = s < 5 ? 1e-4 : 5e-5;
    ASSERT_EQ(fb::testing::set_cells(c.grid.dm(), g.porosity(),
                                     [&](int, int, int k) { return (k >= 10 && k < 20) ? 0.5 + 40.0 * t : 1.0; }),
              0);
    ASSERT_EQ(g.step(dt), 0);
    const auto b = g.last_balance();
    EXPECT_NEAR(b.storage, s == 0 ? 0.0 : 40.0 * layer, 1e-10 * Q) << "step " << s << " (dt " << dt << ")";
    EXPECT_LT(std::fabs(b.inflow - b.outflow - b.storage) / Q, 1e-9) << "step " << s;
    EXPECT_LT(g.last_stats().mass_residual, 1e-8) << "step " << s;
    t += dt;
  }
}

// The start-up ramp (gas_inflow_ramp): the inflow rises linearly, U(t) = U min(1, t / ramp), with t the end of
// the step, and every step's field is the uniform plug flow of that step's inflow; after the ramp the full U.
TEST(GasPlugFlow, InflowRampRisesLinearly) {
  GasCase c;
  ASSERT_EQ(c.make(std::string(kOpts) + " -gas_inflow_ramp 2e-3"), 0); // 20 flow steps of 1e-4 s
  auto &g = c.gas;
  const int nx = c.grid.n[0], ny = c.grid.n[1];
  EXPECT_DOUBLE_EQ(g.inflow_velocity(), kU); // the case's velocity, as the run header prints it
  for (int s = 1; s <= 30; ++s) {
    ASSERT_EQ(g.step(1e-4), 0);
    const double U = kU * std::min(1.0, s * 1e-4 / 2e-3);
    EXPECT_NEAR(g.current_inflow_velocity(), U, 1e-15) << "step " << s;
    EXPECT_NEAR(g.last_balance().inflow, U * 0.01 * 0.01, 1e-12 * kU * 1e-4) << "step " << s;
    double dev = fb::testing::max_over_faces(g.face_dm(), g.velocity(), [&](int cc, int i, int j, int k, double v) {
      if (cc == 2 && i < nx && j < ny) return std::fabs(v - U) / kU;
      return std::fabs(v) / kU;
    });
    EXPECT_LT(dev, 1e-8) << "step " << s;
  }
}

// The ramp runs on the gas's own clock, not on its step count times the current step: a run that changes
// gas_flow_step in the middle of the ramp (a restart with another step) goes on from the time reached. Ten
// steps of 1e-4 s reach t = 1e-3 s, U/2; two steps of 5e-5 s then reach 1.05e-3 and 1.1e-3 s: 0.525 U and 0.55 U.
// (Counting steps, the first would have given 11 x 5e-5 / 2e-3 = 0.275 U: the inflow halved at the restart.)
// Once through the solver in one run, once through a checkpoint into a new solver.
TEST(GasPlugFlow, InflowRampGoesOnAcrossAChangedFlowStep) {
  const std::string opts = std::string(kOpts) + " -gas_inflow_ramp 2e-3";
  const std::string path = fb::testing::scratch_dir("gas_ramp") + "/gas.h5";
  {
    GasCase c;
    ASSERT_EQ(c.make(opts), 0);
    for (int s = 0; s < 10; ++s) ASSERT_EQ(c.gas.step(1e-4), 0);
    EXPECT_NEAR(c.gas.current_inflow_velocity(), 0.5 * kU, 1e-15);
    EXPECT_NEAR(c.gas.elapsed_time(), 1e-3, 1e-18);
    fb::h5::File f;
    ASSERT_EQ(f.create(PETSC_COMM_WORLD, path), 0);
    ASSERT_EQ(c.gas.save(f, "/gas"), 0);
    ASSERT_EQ(f.close(), 0);
    ASSERT_EQ(c.gas.step(5e-5), 0);
    EXPECT_NEAR(c.gas.current_inflow_velocity(), 0.525 * kU, 1e-15);
    ASSERT_EQ(c.gas.step(5e-5), 0);
    EXPECT_NEAR(c.gas.current_inflow_velocity(), 0.55 * kU, 1e-15);
    EXPECT_NEAR(c.gas.elapsed_time(), 1.1e-3, 1e-18);
  }
  GasCase r;
  ASSERT_EQ(r.make(opts), 0);
  fb::h5::File f;
  ASSERT_EQ(f.open_read(PETSC_COMM_WORLD, path), 0);
  fb::gas::GasSolver::Resumed res;
  ASSERT_EQ(r.gas.load(f, "/gas", &res), 0);
  ASSERT_EQ(f.close(), 0);
  EXPECT_EQ(res.steps_done, 10);
  EXPECT_NEAR(r.gas.elapsed_time(), 1e-3, 1e-18);
  ASSERT_EQ(r.gas.step(5e-5), 0);
  EXPECT_NEAR(r.gas.current_inflow_velocity(), 0.525 * kU, 1e-15);
  EXPECT_NEAR(r.gas.last_balance().inflow, 0.525 * kU * 0.01 * 0.01, 1e-12 * kU * 1e-4);
  for (int s = 0; s < 30; ++s) ASSERT_EQ(r.gas.step(5e-5), 0); // past the ramp's end: the full inflow
  EXPECT_DOUBLE_EQ(r.gas.current_inflow_velocity(), kU);
}
