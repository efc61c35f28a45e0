// fluidbed-test: ranks=1,2 timeout=600 labels=stability
// Stability where methods fail (issue: seed study, section 6): past its limit each method either stays stable
// by design or stops with a message naming the option to change, and nothing non-finite reaches the output.
#include <cmath>
#include <filesystem>

#include "run_case.hpp"

using namespace fb;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;
using fb::testing::run_case;

namespace {
// a lattice of 3000 particles dropped into a 10 mm box: they land and pack within the run
const std::string kBed = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 "
                         "-bed_count 3000 -bed_insertion lattice -bed_zmax 0.012 -checkpoint_at_end false ";
bool root() { return fb::testing::comm_rank() == 0; }
size_t files_in(const std::string &dir, const std::string &suffix) {
  size_t n = 0;
  for (const auto &e : std::filesystem::directory_iterator(dir)) n += e.path().string().ends_with(suffix);
  return n;
}
} // namespace

TEST(Stability, DemStepBeyondTheLimitBlowsUpAndIsStopped) {
  // Forced to 1.2 steps per collision (the limit is 5.45; omega dt = 2.6 > 2 even for one contact) the contacts
  // blow up: the run must stop on its own guard with a message that names dem_steps_per_collision, before a
  // non-finite value is written.
  const std::string dir = fb::testing::scratch_dir("dem_unstable");
  PetscErrorCode ierr = expect_petsc_error([&] {
    return run_case(kBed + "-dem_steps_per_collision 1.2 -dem_allow_unstable_step -run_time 0.05 -output_interval 1e-4 "
                           "-output_dir " + dir);
  });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find("dem_steps_per_collision"), std::string::npos) << last_error_message();
  if (root()) printf("  N_c = 1.2: stopped with \"%.90s...\"\n", last_error_message().c_str());
}

TEST(Stability, DemStepInsideTheLimitStaysBounded) {
  // 6 steps per collision, just inside the limit: stable (kinetic energy falls as the bed packs), if inaccurate
  run::RunSummary s;
  ASSERT_EQ(run_case(kBed + "-dem_steps_per_collision 6 -run_time 0.05 -output_dir " +
                         fb::testing::scratch_dir("dem_stable"),
                     &s),
            0);
  const double m = 925 * 3.14159265 / 6 * 1.25e-10;
  // falling at most 12 mm: every particle's speed stays below sqrt(2 g h) = 0.49 m/s
  EXPECT_LT(s.dem.max_speed, 0.6);
  EXPECT_LT(s.dem.ke_translational, 3000 * 0.5 * m * 0.49 * 0.49);
}

TEST(Stability, NonFiniteStateNeverReachesTheOutput) {
  // a particle's velocity turned to NaN after step 20: the snapshot at step 30 must refuse, naming the particle
  const std::string dir = fb::testing::scratch_dir("nan_guard");
  run::RunHooks hooks;
  hooks.after_macro_step = [](const io::RunClock &c, dem::DemSystem &dem) {
    if (c.macro != 20) return;
    auto &P = dem.particles();
    for (size_t i = 0; i < P.n_local; ++i)
      if (P.owned[i] && P.id[i] == 17) P.v[0][i] = std::nan("");
  };
  PetscErrorCode ierr = expect_petsc_error([&] {
    return run_case(kBed + "-run_time 0.001 -output_interval 0.0000581 -output_dir " + dir, nullptr, &hooks);
  });
  EXPECT_NE(ierr, 0);
  const std::string m = last_error_message();
  EXPECT_TRUE(m.find("non-finite") != std::string::npos || m.find("not finite") != std::string::npos) << m;
  if (root()) {
    size_t snaps = files_in(dir, ".h5");
    printf("  NaN injected at step 20: stopped after %zu clean snapshots: \"%.80s...\"\n", snaps, m.c_str());
    EXPECT_LE(snaps, 2u); // t = 0 and the one before the NaN (every 30 steps), nothing after
  }
}

TEST(Stability, ImplicitDragStaysBoundedWhereExplicitIsRefused) {
  // The seed's emulsion at 1 bar: B dt/(eps rho) ~ 2.5 at dt = 1e-4 s; a packed bed makes it larger. The explicit
  // drag is refused (its limit is 2, gas_solver.hpp), the implicit one runs and stays bounded.
  const std::string bed = kBed + "-gas_enabled -run_time 0.01 -output_dir " + fb::testing::scratch_dir("drag");
  PetscErrorCode ierr = expect_petsc_error([&] { return run_case(bed + " -gas_drag_scheme explicit -gas_flow_step 3e-3"); });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find("gas_drag_scheme"), std::string::npos) << last_error_message();
  run::RunSummary s;
  ASSERT_EQ(run_case(bed + " -gas_flow_step 3e-3", &s), 0); // 30 times the seed's flow step, implicit
  EXPECT_LT(s.dem.max_speed, 1.0);
}

TEST(Stability, HighPressureHighVelocityStaysBounded) {
  // 16 bar (rho_g = 19 kg/m^3) at 0.6 m/s, 2.6 times the seed's 16-bar velocity: a vigorous bed, still finite
  run::RunSummary s;
  ASSERT_EQ(run_case(kBed + "-gas_enabled -gas_pressure 16e5 -gas_inflow_velocity 0.6 -run_time 0.05 -output_dir " +
                         fb::testing::scratch_dir("hp"),
                     &s),
            0);
  EXPECT_TRUE(std::isfinite(s.bed_pressure_drop));
  EXPECT_LT(s.dem.max_speed, 3.0);
}
