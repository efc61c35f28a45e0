// fluidbed-test: ranks=1 timeout=60 labels=coupling
// point_kernels() (the coupling's one-pass kernels: the cell kernel and the three face kernels of a point
// together) gives the very numbers cell_kernel() and face_kernel() give one by one, bit for bit: the lower
// node and the upper node's weight in every direction, and the 8 weights of weights8() equal KernelWeights::w.
// Points everywhere in the box, on the cell centres and faces, just inside the walls and past them (a particle
// half a skin outside its block, or overlapping a wall), with and without a plenum layer (kfloor > 0).
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "fluidbed/coupling/particle_kernel.hpp"

namespace {

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same(const fb::coupling::KernelWeights &a, const fb::coupling::KernelWeights &b, const double x[3], const char *what) {
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(a.i0[d], b.i0[d]) << what << " d " << d << " at " << x[0] << " " << x[1] << " " << x[2];
    EXPECT_TRUE(same(a.f[d], b.f[d])) << what << " d " << d << ": " << a.f[d] << " vs " << b.f[d];
  }
  double w[8];
  fb::coupling::weights8(a, w);
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 2; ++y)
      for (int xx = 0; xx < 2; ++xx) EXPECT_TRUE(same(w[xx + 2 * y + 4 * z], b.w(xx, y, z))) << what;
}

} // namespace

TEST(ParticleKernel, PointKernelsAreTheSingleKernelsBitForBit) {
  fb::Grid grid;
  fb::Box box;
  box.hi = {0.0125, 0.0125, 0.05};
  ASSERT_EQ(grid.create(PETSC_COMM_WORLD, box, {10, 10, 40}), 0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.05, 1.05); // a little outside the box too
  std::vector<std::array<double, 3>> points;
  for (int n = 0; n < 20000; ++n) points.push_back({u(rng) * 0.0125, u(rng) * 0.0125, u(rng) * 0.05});
  // exactly on centres and faces, and on the walls
  for (int i = 0; i <= 20; ++i)
    for (int k = 0; k <= 80; ++k) points.push_back({i * 0.0125 / 20, (20 - i) * 0.0125 / 20, k * 0.05 / 80});
  for (int kfloor : {0, 1, 3}) {
    for (const auto &p : points) {
      const double x[3] = {p[0], p[1], p[2]};
      fb::coupling::PointKernels pk;
      fb::coupling::point_kernels(grid, x, kfloor, &pk);
      expect_same(pk.cell, fb::coupling::cell_kernel(grid, x, kfloor), x, "cell");
      for (int c = 0; c < 3; ++c) expect_same(pk.face[c], fb::coupling::face_kernel(grid, x, c, kfloor), x, "face");
      if (HasFailure()) return;
    }
  }
}
