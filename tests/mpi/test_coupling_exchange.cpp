// fluidbed-test: ranks=1,2,4 timeout=300 labels=coupling;mpi
// The coupling layer: the momentum the gas loses to drag equals the momentum the particles receive (to
// round-off: the same kernel weights spread and gather), and a coupled scene gives the same fields on any
// number of ranks to the tolerance of the pressure solve.
#include <cmath>

#include "dem_scene.hpp"
#include "fluidbed/coupling/coupling.hpp"
#include "fluidbed/gas/gas_solver.hpp"
#include "checkpoint_read.hpp"
#include "run_case.hpp"

using namespace fb;

TEST(Coupling, DragMomentumBalancesToRoundOff) {
  // 3000 particles with random velocities in a 10 x 10 x 20 mm box (also against the walls), a random gas
  // velocity field: sum over particles of V beta/(1-eps) (u_p - v_p) against sum over faces of V_cell (B u - Bv).
  fb::testing::DemScene S("-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 "
                          "-bed_count 3000 -bed_seed 11 -bed_velocity_rms 0.2 -gas_enabled");
  gas::GasParams::declare(S.P);
  coupling::CouplingParams::declare(S.P);
  ASSERT_EQ(S.create_from_case(), 0);
  gas::GasSolver gas;
  coupling::GasParticleCoupling coupling;
  gas::GasParams gp;
  coupling::CouplingParams cp;
  ASSERT_EQ(gas::GasParams::parse(S.comm, S.P, &gp), 0);
  ASSERT_EQ(coupling::CouplingParams::parse(S.comm, S.P, &cp), 0);
  ASSERT_EQ(gas.setup(S.grid, gp, S.domain.gravity, S.dem.model().d), 0);
  ASSERT_EQ(coupling.setup(cp, S.domain.gravity, S.grid, gas, S.dem), 0);
  PetscRandom rnd;
  PetscRandomCreate(PETSC_COMM_WORLD, &rnd);
  PetscRandomSetInterval(rnd, -0.5, 0.5);
  VecSetRandom(gas.velocity(), rnd);
  PetscRandomDestroy(&rnd);
  ASSERT_EQ(coupling.deposit(), 0);     // the particles' porosity field
  ASSERT_EQ(coupling.interpolate(), 0); // particles take the random field (interstitial at their porosity)
  ASSERT_EQ(coupling.deposit(), 0);     // B, Bv from the same state
  double to_particles[3], from_gas[3];
  ASSERT_EQ(coupling.momentum_balance(to_particles, from_gas), 0);
  for (int c = 0; c < 3; ++c) {
    const double scale = std::fabs(to_particles[c]) + 1e-30;
    if (fb::testing::comm_rank() == 0)
      printf("  component %d: particles receive %.15e N, gas loses %.15e N\n", c, to_particles[c], from_gas[c]);
    EXPECT_NEAR(to_particles[c], from_gas[c], 1e-12 * scale); // round-off of ~10^4 summed terms
  }
  EXPECT_GT(std::fabs(to_particles[2]), 1e-6); // a real exchange, not zero against zero
}


TEST(Coupling, SameFieldsOnAnyRankCount) {
  // 30 flow steps of a bubbling bed on this run's ranks and on one rank (each rank its own copy)
  const std::string scene = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 "
                            "-bed_count 3000 -bed_seed 11 -bed_zmax 0.012 -gas_enabled -run_time 0.003 "
                            "-pressure_ksp_rtol 1e-12 ";
  const std::string par = fb::testing::scratch_dir("coupled_par");
  const std::string ser = fb::testing::scratch_dir("coupled_ser_" + std::to_string(fb::testing::comm_rank()));
  ASSERT_EQ(fb::testing::run_case(scene + "-output_dir " + par), 0);
  ASSERT_EQ(fb::testing::run_case(scene + "-output_dir " + ser, nullptr, nullptr, PETSC_COMM_SELF), 0);
  const std::string file = "/checkpoint_000000030.h5";
  auto pa = fb::testing::read_whole_dataset(par + file, "/gas/pressure", 1), pb = fb::testing::read_whole_dataset(ser + file, "/gas/pressure", 1);
  auto xa = fb::testing::read_particle_state(par + file), xb = fb::testing::read_particle_state(ser + file);
  ASSERT_EQ(pa.size(), pb.size());
  double pmax = 0, dp = 0, dx = 0;
  for (size_t i = 0; i < pa.size(); ++i) pmax = std::max(pmax, std::fabs(pa[i])), dp = std::max(dp, std::fabs(pa[i] - pb[i]));
  for (size_t i = 0; i < xa.size() / 35; ++i)
    for (int c = 0; c < 3; ++c) dx = std::max(dx, std::fabs(xa[35 * i + c] - xb[35 * i + c]));
  if (fb::testing::comm_rank() == 0)
    printf("  %d ranks vs 1: pressure differs by %.2e of its range, positions by %.2e m\n", fb::testing::comm_size(),
           dp / pmax, dx);
  // The pressure solve stops at rtol 1e-12 on every rank count: differences of that order remain, and the
  // deposits sum in a rank-dependent order (1e-16). 1e-9 of the range leaves three orders for the steps' growth.
  EXPECT_LT(dp / pmax, 1e-9);
  EXPECT_LT(dx, 1e-12); // a particle moves ~1 mm in 3 ms: 1e-12 m is 1e-9 of it
}
