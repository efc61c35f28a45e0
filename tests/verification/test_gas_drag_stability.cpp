// fluidbed-test: ranks=1,2 timeout=120 labels=gas
// Explicit vs implicit drag at the seed's emulsion conditions (docs/design.md §2, docs/gas.md §5): 1 bar air, eps = 0.4,
// Koch-Hill beta at low slip, flow step 1e-4 s, seed cells of 1.25 mm. There r = B dt/(eps rho) = 2.56.
//
// A divergence-free velocity perturbation dv is untouched by the projection, so per step it is multiplied by
//   explicit:  1 - r            = -1.56   (|.| > 1: grows, alternating sign)
//   implicit:  1 / (1 + r)      =  0.281  (decays)
// up to the small viscous/convective corrections (diffusion number 0.008, Courant 0.02 here). The tests check
// the refusal, then these amplification factors within 10 %. Free-slip walls make the uniform flow U/eps the
// exact steady state, so the deviation from it is the perturbation alone.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "fluidbed/coupling/drag.hpp"
#include "test_gas_case.hpp"

using fb::testing::GasCase;

namespace {
constexpr double kU = 0.1, kEps = 0.4, kD = 5e-4, kDt = 1e-4, kAmp = 0.01;
const char *kBase = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 "
                    "-gas_pressure 1e5 -gas_inflow_velocity 0.1 -gas_flow_step 1e-4 -gas_wall_bc free_slip ";

// Deterministic noise in [-1, 1] from the global face index (the same on any number of ranks).
double noise(int c, int i, int j, int k) {
  uint64_t x = (uint64_t)(((c * 131 + i) * 257 + j) * 521 + k) * 0x9E3779B97F4A7C15ull;
  x ^= x >> 31, x *= 0xBF58476D1CE4E5B9ull, x ^= x >> 29;
  return (double)(x >> 11) / (double)(1ull << 52) - 1.0;
}

double ratio_r(double rho, double mu, double eps = kEps) {
  return fb::coupling::drag::beta(fb::coupling::drag::Law::KochHill, eps, kU / eps, kD, rho, mu) * kDt / (eps * rho);
}

PetscErrorCode prepare(GasCase &c, double eps = kEps) {
  PetscFunctionBeginUser;
  auto &g = c.gas;
  const double beta = fb::coupling::drag::beta(fb::coupling::drag::Law::KochHill, eps, kU / eps, kD, g.density(), g.viscosity());
  PetscCall(VecSet(g.porosity(), eps));
  PetscCall(VecSet(g.drag_coefficient(), beta));
  PetscCall(g.set_uniform_flow());
  const int n[3] = {c.grid.n[0], c.grid.n[1], c.grid.n[2]};
  // Perturb every interior face (walls and inflow stay prescribed).
  PetscScalar ****u;
  PetscInt xs, ys, zs, xm, ym, zm;
  PetscCall(DMDAGetCorners(g.face_dm(), &xs, &ys, &zs, &xm, &ym, &zm));
  PetscCall(DMDAVecGetArrayDOF(g.face_dm(), g.velocity(), &u));
  for (int k = zs; k < zs + zm; ++k)
    for (int j = ys; j < ys + ym; ++j)
      for (int i = xs; i < xs + xm; ++i)
        for (int cc = 0; cc < 3; ++cc) {
          int x[3] = {i, j, k};
          bool real = x[(cc + 1) % 3] < n[(cc + 1) % 3] && x[(cc + 2) % 3] < n[(cc + 2) % 3];
          if (real && x[cc] > 0 && x[cc] < n[cc]) u[k][j][i][cc] += kAmp * noise(cc, i, j, k);
        }
  PetscCall(DMDAVecRestoreArrayDOF(g.face_dm(), g.velocity(), &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// max |u - (0, 0, U/eps)| over the real faces.
double deviation(GasCase &c, double eps = kEps) {
  const int nx = c.grid.n[0], ny = c.grid.n[1], nz = c.grid.n[2];
  return fb::testing::max_over_faces(c.gas.face_dm(), c.gas.velocity(), [&](int cc, int i, int j, int k, double v) {
    if (cc == 0) return (j < ny && k < nz) ? std::fabs(v) : 0.0;
    if (cc == 1) return (i < nx && k < nz) ? std::fabs(v) : 0.0;
    return (i < nx && j < ny) ? std::fabs(v - kU / eps) : 0.0;
  });
}
} // namespace

TEST(GasDragStability, ExplicitIsRefusedWithoutOverride) {
  GasCase c;
  ASSERT_EQ(c.make(std::string(kBase) + "-gas_drag_scheme explicit"), 0);
  ASSERT_EQ(prepare(c), 0);
  double r = ratio_r(c.gas.density(), c.gas.viscosity());
  EXPECT_NEAR(r, 2.5, 0.1); // the seed emulsion's r (docs/gas.md §5: 2.55 at eps 0.4)
  PetscErrorCode ierr = fb::testing::expect_petsc_error([&] { return c.gas.step(kDt); });
  EXPECT_NE(ierr, 0);
  const std::string &m = fb::testing::last_error_message();
  EXPECT_NE(m.find("gas_drag_scheme"), std::string::npos) << m;
  EXPECT_NE(m.find("gas_flow_step"), std::string::npos) << m;
  EXPECT_NE(m.find("gas_allow_unstable"), std::string::npos) << m;
}

TEST(GasDragStability, ExplicitBlowsUpImplicitDecays) {
  std::vector<double> dev_e, dev_i;
  double r = 0;
  {
    GasCase c;
    ASSERT_EQ(c.make(std::string(kBase) + "-gas_drag_scheme explicit -gas_allow_unstable true"), 0);
    ASSERT_EQ(prepare(c), 0);
    r = ratio_r(c.gas.density(), c.gas.viscosity());
    bool stopped = false;
    for (int s = 0; s < 60 && !stopped; ++s) {
      PetscErrorCode ierr = fb::testing::expect_petsc_error([&] { return c.gas.step(kDt); });
      if (ierr) {
        stopped = true; // the non-finite guard (or the diverged Poisson solve) stopped it: also a blow-up
        const std::string &m = fb::testing::last_error_message();
        EXPECT_TRUE(m.find("diverged") != std::string::npos || m.find("did not converge") != std::string::npos) << m;
      } else {
        dev_e.push_back(deviation(c));
      }
    }
    ASSERT_GE(dev_e.size(), 12u);
    EXPECT_TRUE(stopped || dev_e.back() > 1e6 * kAmp) << "explicit drag did not blow up: " << dev_e.back();
  }
  {
    GasCase c;
    ASSERT_EQ(c.make(std::string(kBase) + "-gas_drag_scheme implicit"), 0);
    ASSERT_EQ(prepare(c), 0);
    for (int s = 0; s < 30; ++s) {
      ASSERT_EQ(c.gas.step(kDt), 0);
      dev_i.push_back(deviation(c));
    }
    EXPECT_LT(dev_i.back(), 1e-9 * kAmp); // bounded and back to the uniform flow
  }
  // Amplification per step, from steps 2..10 (after the first projection removed the gradient part).
  double ge = std::pow(dev_e[10] / dev_e[2], 1.0 / 8), gi = std::pow(dev_i[10] / dev_i[2], 1.0 / 8);
  PetscPrintf(PETSC_COMM_WORLD,
              "drag stability: r = B dt/(eps rho) = %.4f; explicit growth %.4f per step (|1-r| = %.4f), implicit "
              "%.4f (1/(1+r) = %.4f); explicit after %zu steps %.3e m/s\n",
              r, ge, std::fabs(1 - r), gi, 1 / (1 + r), dev_e.size(), dev_e.back());
  EXPECT_NEAR(ge, std::fabs(1 - r), 0.1 * std::fabs(1 - r));
  EXPECT_NEAR(gi, 1 / (1 + r), 0.1 / (1 + r));
}

// Very dense packing (issue: seed study, section 6): toward random close packing (eps 0.36) and past it (0.30,
// and 0.26, the densest packing of spheres) the drag grows as phi^2/eps^3, so r = B dt/(eps rho) grows to
// 3.6, 6.3 and 9.5 at the seed's flow step. The implicit drag is unconditionally stable: the perturbation
// decays by 1/(1+r) per step (within 10 %, as above) and the flow returns to U/eps; the explicit drag (|1-r| > 1)
// is refused. The DEM keeps eps above ~0.26 by its contacts; coupling_min_porosity (0.2) guards the kernel.
TEST(GasDragStability, DensePackingStaysStableWithImplicitDrag) {
  for (double eps : {0.36, 0.30, 0.26}) {
    GasCase c;
    ASSERT_EQ(c.make(std::string(kBase) + "-gas_drag_scheme implicit"), 0);
    ASSERT_EQ(prepare(c, eps), 0);
    const double r = ratio_r(c.gas.density(), c.gas.viscosity(), eps);
    std::vector<double> dev;
    for (int s = 0; s < 20; ++s) {
      ASSERT_EQ(c.gas.step(kDt), 0) << "eps " << eps;
      dev.push_back(deviation(c, eps));
    }
    const double g = std::pow(dev[6] / dev[2], 1.0 / 4); // 4 steps: 1e-4 at r = 9.5, above the solve tolerance
    PetscPrintf(PETSC_COMM_WORLD, "dense packing eps %.2f: r = %.3f, implicit decay %.4f per step (1/(1+r) = %.4f)\n",
                eps, r, g, 1 / (1 + r));
    EXPECT_GT(r, 3.0);
    EXPECT_NEAR(g, 1 / (1 + r), 0.1 / (1 + r)) << "eps " << eps;
    EXPECT_LT(dev.back(), 1e-6 * kAmp) << "eps " << eps;
    GasCase e;
    ASSERT_EQ(e.make(std::string(kBase) + "-gas_drag_scheme explicit"), 0);
    ASSERT_EQ(prepare(e, eps), 0);
    EXPECT_NE(fb::testing::expect_petsc_error([&] { return e.gas.step(kDt); }), 0) << "eps " << eps;
  }
}
