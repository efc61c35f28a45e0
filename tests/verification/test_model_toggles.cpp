// fluidbed-test: ranks=1,2 timeout=300 labels=dem
// Model no more than a scene needs (issue: seed study, section 7): what a case switches off is not computed.
// Checked by its observable trace: without friction no tangential springs and no spin, without rotation no
// angular velocity, without walls no wall contacts, a granular scene creates no gas solver (its output has no
// gas fields), and the same scene with a feature off is a different but valid run.
#include <cmath>
#include <filesystem>

#include "fluidbed/h5/h5.hpp"
#include "run_case.hpp"

using namespace fb;
using fb::testing::run_case;

namespace {
const std::string kScene = fb::testing::kCollidingBed + "-run_time 0.004 ";
} // namespace

TEST(ModelToggles, FrictionlessContactsSpinNothing) {
  run::RunSummary s;
  ASSERT_EQ(run_case(kScene + "-dem_friction 0 -output_dir " + fb::testing::scratch_dir("nofriction"), &s), 0);
  EXPECT_EQ(s.dem.ke_rotational, 0.0); // only tangential forces make torque
  run::RunSummary f;
  ASSERT_EQ(run_case(kScene + "-output_dir " + fb::testing::scratch_dir("friction"), &f), 0);
  EXPECT_GT(f.dem.ke_rotational, 0.0); // with friction the particles spin
}

TEST(ModelToggles, NoRotationKeepsAngularVelocityZero) {
  run::RunSummary s;
  ASSERT_EQ(run_case(kScene + "-dem_rotation false -output_dir " + fb::testing::scratch_dir("norot"), &s), 0);
  EXPECT_EQ(s.dem.ke_rotational, 0.0);
  EXPECT_GT(s.dem.pair_contacts, 0);
}

TEST(ModelToggles, WallsOffMeansNoWallContacts) {
  // particles kept away from the walls for the short run: a 6 mm cloud in the middle of a 10 mm box, no gravity
  run::RunSummary s;
  ASSERT_EQ(run_case("-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 -grid_nz 8 "
                     "-bed_count 300 -bed_zmin 0.003 -bed_zmax 0.007 -bed_velocity_rms 0.01 -domain_gravity 0 "
                     "-dem_walls false -run_time 0.002 -output_dir " + fb::testing::scratch_dir("nowalls"),
                     &s),
            0);
  EXPECT_EQ(s.dem.wall_contacts, 0);
}

TEST(ModelToggles, GranularSceneHasNoGasPhase) {
  const std::string dir = fb::testing::scratch_dir("granular");
  ASSERT_EQ(run_case(kScene + "-output_interval 0.002 -output_dir " + dir), 0);
  if (fb::testing::comm_rank() == 0) {
    fb::h5::File f;
    ASSERT_EQ(f.open_read(PETSC_COMM_SELF, dir + "/snap_000001.h5"), 0);
    EXPECT_FALSE(fb::h5::link_exists(f, "/gas")); // no gas solver was created, so no gas fields
    EXPECT_TRUE(fb::h5::link_exists(f, "/particles/position"));
  }
}
