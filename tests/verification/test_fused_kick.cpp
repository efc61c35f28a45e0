// fluidbed-test: ranks=1,2 timeout=300 labels=dem
// DemSystem::steps() joins each step's kick() and the next step's kick_drift() into one pass
// (kick_and_kick_drift); the coupled sub-steps do the same. The joined pass must give the trajectory of the
// separate calls bit for bit: checked on the colliding, rotating, frictional invariance scene with walls and
// rebuilds, stepped both ways side by side.
#include <cstring>

#include "dem_scene.hpp"

using namespace fb;
using fb::testing::DemScene;

namespace {
const std::string kScene = fb::testing::kCollidingBed;

long differing(const std::vector<fb::testing::ParticleState> &a, const std::vector<fb::testing::ParticleState> &b) {
  EXPECT_EQ(a.size(), b.size());
  long n = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    n += std::memcmp(a[i].x, b[i].x, sizeof a[i].x) || std::memcmp(a[i].v, b[i].v, sizeof a[i].v) ||
         std::memcmp(a[i].w, b[i].w, sizeof a[i].w);
  return n;
}
} // namespace

TEST(FusedKick, StepsInARowEqualSeparateSteps) {
  DemScene separate(kScene), joined(kScene);
  PetscCallAbort(PETSC_COMM_WORLD, separate.create_from_case());
  PetscCallAbort(PETSC_COMM_WORLD, joined.create_from_case());
  long contact_steps = 0, joined_contacts = 0;
  double w_max = 0;
  // blocks of different lengths (1 is a block without any joined pass)
  for (long block : {1L, 7L, 250L, 1L, 500L, 241L}) {
    for (long s = 0; s < block; ++s) {
      PetscCallAbort(PETSC_COMM_WORLD, separate.dem.step());
      contact_steps += separate.dem.tally().pair_contacts;
    }
    long c = 0;
    PetscCallAbort(PETSC_COMM_WORLD, joined.dem.steps(block, &c));
    joined_contacts += c;
    const auto a = separate.gather(), b = joined.gather();
    for (const auto &p : a)
      for (double w : p.w) w_max = std::max(w_max, std::fabs(w));
    ASSERT_EQ(differing(a, b), 0) << "after a block of " << block << " steps";
  }
  EXPECT_EQ(joined_contacts, contact_steps); // steps() sums the tally as the separate steps see it
  long all = 0;
  MPI_Allreduce(&contact_steps, &all, 1, MPI_LONG, MPI_SUM, PETSC_COMM_WORLD);
  EXPECT_GT(all, 5000);   // the scene collides
  EXPECT_GT(w_max, 1.0);  // and rotates [rad/s], so the joined pass's rotation half is checked too
  fb::dem::DemStats st;
  PetscCallAbort(PETSC_COMM_WORLD, joined.dem.stats(&st));
  EXPECT_GE(st.rebuilds, 3); // with rebuilds inside the blocks
}
