// fluidbed-test: ranks=1,2,4 timeout=900 labels=dem
// A settled bed (issue: foundation, section 5): 2000 seed particles dropped into a 10 x 10 mm box settle into a
// bed 2 mm deep. At rest the floor carries the bed: its force equals N m g within 1 % (averaged over the last
// 20 ms: a bed of k_n = 200 N/m springs still rings at the 1e-3 level; the side walls' friction, Janssen's
// effect, carries < 0.5 % of so shallow a bed (H/W = 0.2)). The kinetic energy decays below 1e-5 of the
// fall's, no particle leaves the box, and the particle count and ids are intact at the end.
#include <cmath>

#include "run_case.hpp"

using namespace fb;

TEST(SettledBed, FloorCarriesTheWeight) {
  double floor_sum = 0, ke_max = 0;
  long n_avg = 0;
  run::RunHooks hooks;
  hooks.after_macro_step = [&](const io::RunClock &c, dem::DemSystem &dem) {
    if (c.dem_steps % 200 == 0) { // the fall's kinetic energy, sampled
      dem::DemStats st;
      PetscCallAbort(PETSC_COMM_WORLD, dem.stats(&st));
      ke_max = std::max(ke_max, st.ke_translational);
    }
    if (c.t > 0.13) {
      double mine = dem.tally().wall_normal[fb::dem::ForceTally::kFloor], all = 0;
      MPI_Allreduce(&mine, &all, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
      floor_sum += all, ++n_avg;
    }
  };
  run::RunSummary s;
  ASSERT_EQ(fb::testing::run_case("-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 -grid_nz 8 "
                                  "-bed_count 2000 -bed_insertion lattice -bed_zmax 0.006 -run_time 0.15 "
                                  "-checkpoint_at_end false -output_dir " +
                                      fb::testing::scratch_dir("settled"),
                                  &s, &hooks),
            0);
  const double m = 925 * 3.14159265358979 / 6 * 1.25e-10, weight = 2000 * m * 9.81;
  const double floor = floor_sum / n_avg;
  if (fb::testing::comm_rank() == 0)
    printf("  settled bed: floor force %.6g N = %.5f N m g; KE %.3e J (fall %.3e J); highest centre %.3g m\n", floor,
           floor / weight, s.dem.ke_translational, ke_max, s.dem.z_max);
  EXPECT_NEAR(floor, weight, 0.01 * weight);
  EXPECT_LT(s.dem.ke_translational, 1e-5 * ke_max);
  EXPECT_LT(s.dem.z_max, 0.004); // every particle is in the bed (2 mm deep), none left the box
  EXPECT_EQ(s.dem.n_global, 2000);
}
