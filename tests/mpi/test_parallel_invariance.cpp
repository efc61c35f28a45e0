// fluidbed-test: ranks=1,2,4 timeout=300 labels=dem;mpi
// The same DEM scene on this run's ranks and on one rank (computed on every rank alongside) gives bitwise the
// same trajectories: the tolerance is zero. That holds by construction: every pair force is computed from the
// same inputs by the same expression, and every particle's forces are summed in the global (bin, id) order
// whatever the decomposition (neighbor_list.hpp). Particles migrate and carry their contact history; the
// global count and id set are checked along the way.
#include <cmath>
#include <cstring>

#include "dem_scene.hpp"
#include "fluidbed/core/rng.hpp"

using namespace fb;
using fb::testing::DemScene;

namespace {
// 1500 particles falling and colliding in a 10 x 10 x 10 mm box with random velocities of 0.3 m/s: contacts,
// friction, walls, many list rebuilds and migrations in the steps run.
const std::string kScene = fb::testing::kCollidingBed;

bool identical(const std::vector<fb::testing::ParticleState> &a, const std::vector<fb::testing::ParticleState> &b,
               std::string *where) {
  if (a.size() != b.size()) return *where = "particle counts differ", false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].id != b[i].id) return *where = "ids differ at " + std::to_string(i), false;
    if (std::memcmp(a[i].x, b[i].x, sizeof a[i].x) || std::memcmp(a[i].v, b[i].v, sizeof a[i].v) ||
        std::memcmp(a[i].w, b[i].w, sizeof a[i].w)) {
      char m[200];
      std::snprintf(m, sizeof m, "particle %lld: x %.17g vs %.17g", (long long)a[i].id, a[i].x[2], b[i].x[2]);
      return *where = m, false;
    }
  }
  return true;
}

// model: options of both runs (the serial reference's too), layout: of the parallel run only
void run_and_compare(const std::string &layout, long steps, const std::string &model = "") {
  DemScene serial(kScene + model, PETSC_COMM_SELF);
  PetscCallAbort(PETSC_COMM_WORLD, serial.create_from_case());
  DemScene parallel(kScene + model + layout, PETSC_COMM_WORLD);
  PetscCallAbort(PETSC_COMM_WORLD, parallel.create_from_case());
  long contact_steps = 0; // pair contacts summed over the steps: the scene must really collide
  for (long s = 0; s < steps; ++s) {
    PetscCallAbort(PETSC_COMM_WORLD, serial.dem.step());
    PetscCallAbort(PETSC_COMM_WORLD, parallel.dem.step());
    contact_steps += serial.dem.tally().pair_contacts;
    if (s % 500 == 499) {
      PetscCallAbort(PETSC_COMM_WORLD, parallel.dem.check_ids("in the invariance test"));
      std::string where;
      ASSERT_TRUE(fb::testing::all_ranks(identical(serial.gather(), parallel.gather(), &where)))
          << "step " << s + 1 << ": " << where;
    }
  }
  fb::dem::DemStats st;
  PetscCallAbort(PETSC_COMM_WORLD, parallel.dem.stats(&st));
  if (fb::testing::comm_rank() == 0)
    printf("  %d ranks %s: %ld steps bitwise identical to 1 rank; %ld rebuilds, %ld contact-steps, %ld ghosts\n",
           fb::testing::comm_size(), layout.c_str(), steps, st.rebuilds, contact_steps, st.ghosts);
  EXPECT_GT(contact_steps, 20000); // about a thousand collisions of 20 steps each
  if (fb::testing::comm_size() > 1) {
    EXPECT_GT(st.ghosts, 0);
  }
}
} // namespace

TEST(ParallelInvariance, DefaultHorizontalLayoutIsBitwiseSerial) { run_and_compare("", 3000); }

TEST(ParallelInvariance, VerticalLayoutIsBitwiseSerial) {
  // ranks stacked in z: particles fall through the cuts
  run_and_compare("-da_processors_x 1 -da_processors_y 1 -da_processors_z " +
                      std::to_string(fb::testing::comm_size()),
                  3000);
}

TEST(ParallelInvariance, StripOrderIsBitwiseSerial) {
  // the bins' order with strips (NeighborList::set_axis_order): z (10 bins of the bed) varies fastest, then x
  // (16). A plane of 40 bins cuts the 16 columns of x into strips of 4; the ranks are stacked in x, so the cuts
  // and the ghost layers cross the strips
  run_and_compare("-da_processors_x " + std::to_string(fb::testing::comm_size()) +
                      " -da_processors_y 1 -da_processors_z 1",
                  3000, "-dem_sort_plane_bins 40 ");
}

TEST(Migration, CountIdsAndHistoryConservedAcrossRanks) {
  // A gas of particles at 0.5 m/s without gravity crosses rank boundaries constantly: every rebuild migrates.
  DemScene S("-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 -grid_nz 8 -domain_gravity 0 "
             "-bed_count 1200 -bed_seed 5 -bed_velocity_rms 0.5 -da_processors_x 1 -da_processors_y 1 "
             "-da_processors_z " + std::to_string(fb::testing::comm_size()));
  PetscCallAbort(PETSC_COMM_WORLD, S.create_from_case());
  const long rebuilds0 = S.dem.rebuilds();
  for (int s = 0; s < 4000; ++s) {
    long r = S.dem.rebuilds();
    PetscCallAbort(PETSC_COMM_WORLD, S.dem.step());
    if (S.dem.rebuilds() != r) PetscCallAbort(PETSC_COMM_WORLD, S.dem.check_ids("after a rebuild"));
  }
  auto st = S.gather();
  ASSERT_EQ(st.size(), 1200u);
  for (size_t i = 0; i < st.size(); ++i) ASSERT_EQ(st[i].id, (int64_t)i);
  EXPECT_GT(S.dem.rebuilds() - rebuilds0, 20);
}

TEST(RebuildTest, GhostsDoNotTriggerRebuilds) {
  // A ghost is integrated under a partial force (no ghost-ghost pairs, no held gas force) and refreshed from its
  // owner afterwards, so its own displacement must not decide a rebuild: the rebuild steps would then depend on
  // the rank layout. A huge force on every ghost (a displacement of ~1e3 skins in one step) must leave the
  // rebuild count as it is; on one rank there are no ghosts and the step is checked as it is.
  DemScene S(kScene + "-da_processors_x 1 -da_processors_y 1 -da_processors_z " +
             std::to_string(fb::testing::comm_size()));
  PetscCallAbort(PETSC_COMM_WORLD, S.create_from_case());
  PetscCallAbort(PETSC_COMM_WORLD, S.dem.step()); // the first step after set-up
  auto &P = S.dem.particles();
  long ghosts = 0;
  for (size_t i = 0; i < P.n_local; ++i)
    if (!P.owned[i]) P.f[2][i] = 1e6, ++ghosts; // [N]: ~1e12 m/s^2 for a 0.5 mm sphere
  long all_ghosts = 0;
  MPI_Allreduce(&ghosts, &all_ghosts, 1, MPI_LONG, MPI_SUM, PETSC_COMM_WORLD);
  if (fb::testing::comm_size() > 1) {
    EXPECT_GT(all_ghosts, 100);
  }
  const long r0 = S.dem.rebuilds();
  S.dem.kick_drift();
  PetscCallAbort(PETSC_COMM_WORLD, S.dem.update_neighbours());
  EXPECT_EQ(S.dem.rebuilds(), r0) << all_ghosts << " ghosts pushed far: their displacement triggered a rebuild";
  // and the owners' refresh put the ghosts back where their owners are (the forward exchange)
  for (size_t i = 0; i < P.n_local; ++i)
    if (!P.owned[i]) {
      ASSERT_LT(std::fabs(P.x[2][i]), 1.0) << "ghost " << P.id[i] << " not refreshed";
    }
}
