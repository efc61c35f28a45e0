// fluidbed-test: ranks=1,2 timeout=300 labels=dem
// The two pair kernels (contact_forces.hpp: the batched one, vectorised, and the scalar one) evaluate the same
// contacts: the same scene stepped with each gives the same trajectory. Checked on a colliding, rotating,
// frictional scene with walls and rebuilds, and on one with a large skin, whose lists are longer than the
// kernel's 64-entry chunks.
#include <cmath>
#include <cstring>

#include "dem_scene.hpp"

using namespace fb;
using fb::testing::DemScene;

namespace {
// 1500 particles falling and colliding in a 10 mm box with random velocities of 0.3 m/s (the invariance scene)
const std::string kScene = fb::testing::kCollidingBed;

struct Compared {
  long differing = 0; // particles whose x, v or w bits differ
  double max_rel = 0; // largest |x_a - x_b| / d
};

Compared compare(const std::vector<fb::testing::ParticleState> &a, const std::vector<fb::testing::ParticleState> &b,
                 double d) {
  Compared c;
  EXPECT_EQ(a.size(), b.size());
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    EXPECT_EQ(a[i].id, b[i].id);
    if (std::memcmp(a[i].x, b[i].x, sizeof a[i].x) || std::memcmp(a[i].v, b[i].v, sizeof a[i].v) ||
        std::memcmp(a[i].w, b[i].w, sizeof a[i].w))
      ++c.differing;
    for (int k = 0; k < 3; ++k) c.max_rel = std::max(c.max_rel, std::fabs(a[i].x[k] - b[i].x[k]) / d);
  }
  return c;
}

// Steps the scene with each kernel, alternating, and compares the states every `every` steps; the scene must
// have more than min_contact_steps pair contacts summed over the steps (it collides, or is as dense as meant).
// Returns the longest half list seen (at the step checks).
int run_both(const std::string &options, long steps, long every, long min_contact_steps = 5000) {
  DemScene batched(options), scalar(options);
  PetscCallAbort(PETSC_COMM_WORLD, batched.create_from_case());
  PetscCallAbort(PETSC_COMM_WORLD, scalar.create_from_case());
  const double d = batched.dem.model().d;
  long contact_steps = 0;
  int longest = 0;
  for (long s = 0; s < steps; ++s) {
    dem::set_pair_kernel(dem::PairKernel::kBatched);
    PetscCallAbort(PETSC_COMM_WORLD, batched.dem.step());
    dem::set_pair_kernel(dem::PairKernel::kScalar);
    PetscCallAbort(PETSC_COMM_WORLD, scalar.dem.step());
    contact_steps += batched.dem.tally().pair_contacts;
    EXPECT_EQ(batched.dem.tally().pair_contacts, scalar.dem.tally().pair_contacts) << "step " << s + 1;
    if (s % every == every - 1) {
      const auto &nl = batched.dem.neighbor_list();
      for (size_t a = 0; a + 1 < nl.offset.size(); ++a) longest = std::max(longest, nl.offset[a + 1] - nl.offset[a]);
      const Compared c = compare(batched.gather(), scalar.gather(), d);
      EXPECT_EQ(c.differing, 0) << "step " << s + 1 << ": largest position difference " << c.max_rel << " d";
      if (c.differing) break;
    }
  }
  dem::set_pair_kernel(dem::PairKernel::kBatched);
  fb::dem::DemStats st;
  PetscCallAbort(PETSC_COMM_WORLD, batched.dem.stats(&st));
  long all_contact_steps = 0;
  int all_longest = 0;
  MPI_Allreduce(&contact_steps, &all_contact_steps, 1, MPI_LONG, MPI_SUM, PETSC_COMM_WORLD);
  MPI_Allreduce(&longest, &all_longest, 1, MPI_INT, MPI_MAX, PETSC_COMM_WORLD);
  if (fb::testing::comm_rank() == 0)
    printf("  %d ranks: %ld steps, batched and scalar kernels compared; %ld rebuilds, %ld contact-steps, longest "
           "half list %d\n",
           fb::testing::comm_size(), steps, st.rebuilds, all_contact_steps, all_longest);
  EXPECT_GT(all_contact_steps, min_contact_steps);
  return all_longest;
}
} // namespace

TEST(PairKernels, BatchedEqualsScalar) { run_both(kScene, 2000, 250); }

TEST(PairKernels, BatchedEqualsScalarWithListsLongerThanAChunk) {
  // skin 1.5 mm (3 d): a particle's half list is longer than the kernel's 64-entry chunk
  EXPECT_GT(run_both(kScene + "-dem_skin 1.5e-3 ", 400, 100), 64);
}

TEST(PairKernels, BatchedEqualsScalarInADenseBed) {
  // 2500 particles packed by 40 g into a bed with ~0.3 contacts per particle-step (2.5 M contact-steps in 3000
  // steps, 25 times the colliding bed's rate): the kernel walks the list in chunks of any owners, so nearly every
  // batch ends inside a particle's list, carries its partial sums into the next, and must use that carry once
  // (a stale carry made this test fail; the sparse scenes above did not show it)
  // (measured 2.52 M on 1 rank, 2.59 M on 2; below 1 M the bed would no longer be the dense one this is about)
  run_both(fb::testing::kCollidingBed + "-bed_count 2500 -bed_zmax 0.0085 -bed_velocity_rms 0.05 -domain_gravity 400 ",
           3000, 500, 1000000);
}
