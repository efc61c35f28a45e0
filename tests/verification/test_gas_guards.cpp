// fluidbed-test: ranks=1,2 timeout=60 labels=gas
// The face layout the coupling relies on, the pressure-solver options, and the guards that stop a run with a
// message naming the key to change (docs/design.md §4, rung 6).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_gas_case.hpp"

using fb::testing::GasCase;

namespace {
const char *kOpts = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 6 -grid_nz 16 "
                    "-gas_inflow_velocity 0.2 ";
bool has(const std::string &m, const char *s) { return m.find(s) != std::string::npos; }
} // namespace

// Face DM: (nx+1)(ny+1)(nz+1) points, dof 3, each rank owning its cells' lower faces and the last rank per
// direction the closing layer; the cell-centred velocity of the uniform flow U/eps is (0, 0, U/eps).
TEST(GasLayout, FaceDmAlignedWithCells) {
  GasCase c;
  ASSERT_EQ(c.make(kOpts), 0);
  PetscInt M, N, P, dof, s;
  DMDAGetInfo(c.gas.face_dm(), nullptr, &M, &N, &P, nullptr, nullptr, nullptr, &dof, &s, nullptr, nullptr, nullptr,
              nullptr);
  EXPECT_EQ(M, 9);
  EXPECT_EQ(N, 7);
  EXPECT_EQ(P, 17);
  EXPECT_EQ(dof, 3);
  PetscInt xs, ys, zs, xm, ym, zm;
  DMDAGetCorners(c.gas.face_dm(), &xs, &ys, &zs, &xm, &ym, &zm);
  const auto &g = c.grid;
  EXPECT_TRUE(fb::testing::all_ranks(xs == g.lo[0] && ys == g.lo[1] && zs == g.lo[2]));
  EXPECT_TRUE(fb::testing::all_ranks(xs + xm == g.hi[0] + (g.hi[0] == 8) && ys + ym == g.hi[1] + (g.hi[1] == 6) &&
                                     zs + zm == g.hi[2] + (g.hi[2] == 16)));
  ASSERT_EQ(VecSet(c.gas.porosity(), 0.5), 0);
  ASSERT_EQ(c.gas.set_uniform_flow(), 0);
  Vec uc;
  ASSERT_EQ(c.gas.create_cell_velocity(&uc), 0);
  ASSERT_EQ(c.gas.cell_centred_velocity(uc), 0);
  PetscInt bs;
  VecGetBlockSize(uc, &bs);
  EXPECT_EQ(bs, 3);
  PetscReal mx[3], mn[3];
  VecStrideMaxAll(uc, nullptr, mx);
  VecStrideMinAll(uc, nullptr, mn);
  EXPECT_EQ(mx[0], 0.0);
  EXPECT_EQ(mn[1], 0.0);
  EXPECT_NEAR(mx[2], 0.4, 1e-15);
  EXPECT_NEAR(mn[2], 0.4, 1e-15);
  VecDestroy(&uc);
  // Ideal gas: rho = p M / (R T) = 1e5 * 0.02897 / (8.314462618 * 293.15) = 1.18857 kg/m^3.
  EXPECT_NEAR(c.gas.density(), 1e5 * 0.02897 / (8.314462618 * 293.15), 1e-12);
  EXPECT_NEAR(c.gas.density(), 1.18857, 1e-5);
}

// -pressure_* options reach the KSP (every one of them goes through KSPSetFromOptions with the prefix).
TEST(GasLayout, PressureSolverOptions) {
  for (const char *o : {"-pressure_ksp_type gmres -pressure_pc_type jacobi", "-pressure_pc_type hypre",
                        "-pressure_pc_type bjacobi -pressure_sub_pc_type icc"}) {
    GasCase c;
    ASSERT_EQ(c.make(std::string(kOpts) + o), 0);
    KSPType kt;
    PCType pt;
    PC pc;
    KSPGetType(c.gas.pressure_ksp(), &kt);
    KSPGetPC(c.gas.pressure_ksp(), &pc);
    PCGetType(pc, &pt);
    std::string opt(o);
    if (has(opt, "gmres")) EXPECT_STREQ(kt, KSPGMRES);
    else EXPECT_STREQ(kt, KSPCG);
    if (has(opt, "jacobi") && !has(opt, "bjacobi")) {
      EXPECT_STREQ(pt, PCJACOBI);
    }
    if (has(opt, "hypre")) {
      EXPECT_STREQ(pt, PCHYPRE);
    }
    if (has(opt, "bjacobi")) {
      EXPECT_STREQ(pt, PCBJACOBI);
    }
    for (int s = 0; s < 3; ++s) ASSERT_EQ(c.gas.step(1e-4), 0) << o;
    EXPECT_LT(c.gas.last_stats().mass_residual, 1e-6) << o;
  }
}

// A solver type PETSc does not have, or a tolerance PETSc would quietly read as "its default" (a negative
// -pressure_ksp_rtol is PETSC_DEFAULT to KSPSetTolerances), stops the set-up naming the option, the value and
// what it takes; PETSc's own "Unable to find requested KSP type bogus" came with a traceback and no option name.
TEST(GasGuards, UnknownSolverTypesAndBadTolerancesRefused) {
  auto error_of = [](const std::string &o) {
    GasCase c;
    const PetscErrorCode ierr = fb::testing::expect_petsc_error([&] { return c.make(std::string(kOpts) + o); });
    EXPECT_TRUE(fb::testing::all_ranks(ierr != 0)) << o << ": accepted";
    return fb::testing::last_error_message();
  };
  std::string m = error_of("-pressure_ksp_type bogus");
  EXPECT_TRUE(has(m, "option -pressure_ksp_type bogus: PETSc has no Krylov method (KSP) of that name")) << m;
  EXPECT_TRUE(has(m, "for example cg, gmres, fgmres") && has(m, "manual page KSPType")) << m;
  m = error_of("-pressure_pc_type bogus");
  EXPECT_TRUE(has(m, "option -pressure_pc_type bogus: PETSc has no preconditioner (PC) of that name")) << m;
  EXPECT_TRUE(has(m, "gamg") && has(m, "jacobi")) << m;
  // the inner solvers' types too (PETSc would stop only at the first solve)
  m = error_of("-pressure_pc_type bjacobi -pressure_sub_pc_type icx");
  EXPECT_TRUE(has(m, "option -pressure_sub_pc_type icx")) << m;
  m = error_of("-pressure_mg_levels_ksp_type chebychev");
  EXPECT_TRUE(has(m, "option -pressure_mg_levels_ksp_type chebychev")) << m;
  for (const char *o : {"-pressure_ksp_rtol -1", "-pressure_ksp_rtol 1", "-pressure_ksp_rtol 1.5"}) {
    m = error_of(o);
    EXPECT_TRUE(has(m, ("option " + std::string(o) + " (or 'pressure: ksp_rtol:' in the case file)").c_str()) &&
                has(m, "must lie in [0, 1)"))
        << o << ": " << m;
  }
  m = error_of("-pressure_ksp_atol -1e-10");
  EXPECT_TRUE(has(m, "option -pressure_ksp_atol -1e-10") && has(m, "must not be negative")) << m;
  // one tolerance 0 is PETSc's purely relative or absolute test; both 0 could never converge
  m = error_of("-pressure_ksp_rtol 0 -pressure_ksp_atol 0");
  EXPECT_TRUE(has(m, "-pressure_ksp_rtol 0 and -pressure_ksp_atol 0") && has(m, "give one of them above 0")) << m;
  for (const char *o : {"-pressure_ksp_atol 0", "-pressure_ksp_rtol 0"}) {
    GasCase one;
    EXPECT_EQ(one.make(std::string(kOpts) + o), 0) << o;
  }
  for (const char *o : {"-pressure_ksp_max_it 0", "-pressure_ksp_max_it -5"}) {
    m = error_of(o);
    EXPECT_TRUE(has(m, ("option " + std::string(o) + " (or").c_str()) && has(m, "at least 1")) << o << ": " << m;
  }
  // good values pass and reach the KSP
  GasCase c;
  ASSERT_EQ(c.make(std::string(kOpts) + "-pressure_ksp_rtol 1e-6 -pressure_ksp_atol 1e-9 -pressure_ksp_max_it 50 "
                                        "-pressure_ksp_type gmres -pressure_mg_levels_ksp_type richardson"),
            0);
  PetscReal rtol, atol;
  PetscInt max_it;
  KSPGetTolerances(c.gas.pressure_ksp(), &rtol, &atol, nullptr, &max_it);
  EXPECT_EQ(rtol, 1e-6);
  EXPECT_EQ(atol, 1e-9);
  EXPECT_EQ(max_it, 50);
}

// The matrix PETSc holds (MatSetValuesCOO into the pattern given once, set_matrix_pattern) against the face
// coefficients derived by hand: with porosity 0.5 everywhere and a drag coefficient B different on every face,
// row (i,j,k) holds -c_f for each face it shares with a neighbour, and the diagonal their sum plus 2 c_f for the
// top face of the top layer (p' = 0 half a cell above), where c_f = s eps a_f A_f / h_d, a_f = eps dt /
// (eps rho + B_f dt), s = 1/(U hx hy). Nothing else is in a row. On 2 ranks the rows beside the rank boundary
// read their neighbour's face from the ghosts, so the coefficient must come out the same from both sides.
TEST(GasPressureMatrix, EntriesAreTheFaceCoefficients) {
  GasCase c;
  ASSERT_EQ(c.make(kOpts), 0);
  ASSERT_EQ(VecSet(c.gas.porosity(), 0.5), 0);
  auto Bf = [](int comp, int i, int j, int k) { return 40.0 * (1.0 + 0.01 * (i + 3 * j + 7 * k) + 0.1 * comp); };
  ASSERT_EQ(fb::testing::set_faces(c.gas.face_dm(), c.gas.drag_coefficient(), Bf), 0);
  ASSERT_EQ(c.gas.set_uniform_flow(), 0);
  const double dt = 1e-4;
  ASSERT_EQ(c.gas.step(dt), 0);

  const auto &g = c.grid;
  const double rho = c.gas.density(), eps = 0.5, s = 1.0 / (0.2 * g.h[0] * g.h[1]);
  const double V = g.h[0] * g.h[1] * g.h[2];
  auto cf = [&](int d, int i, int j, int k) {
    const double a = eps * dt / (eps * rho + Bf(d, i, j, k) * dt);
    return s * eps * a * (V / g.h[d]) / g.h[d];
  };
  AO ao;
  ASSERT_EQ(DMDAGetAO(g.dm(), &ao), 0); // the pressure unknowns share the cell DM's layout
  auto petsc_index = [&](int i, int j, int k) {
    PetscInt n = i + g.n[0] * (j + g.n[1] * k);
    AOApplicationToPetsc(ao, 1, &n);
    return n;
  };
  Mat A = c.gas.pressure_matrix();
  PetscInt xs, ys, zs, xm, ym, zm;
  DMDAGetCorners(g.dm(), &xs, &ys, &zs, &xm, &ym, &zm);
  double worst = 0;
  int bad_rows = 0, rows = 0;
  for (int k = zs; k < zs + zm; ++k)
    for (int j = ys; j < ys + ym; ++j)
      for (int i = xs; i < xs + xm; ++i, ++rows) {
        const int q[3] = {i, j, k};
        PetscInt cols[7];
        double want[7];
        int nc = 1;
        double diag = 0;
        cols[0] = petsc_index(i, j, k);
        for (int d = 0; d < 3; ++d) {
          int lo[3] = {i, j, k}, up[3] = {i, j, k};
          --lo[d], ++up[d];
          if (q[d] > 0) {
            const double v = cf(d, i, j, k);
            diag += v, cols[nc] = petsc_index(lo[0], lo[1], lo[2]), want[nc++] = -v;
          }
          if (q[d] + 1 < g.n[d]) {
            const double v = cf(d, up[0], up[1], up[2]);
            diag += v, cols[nc] = petsc_index(up[0], up[1], up[2]), want[nc++] = -v;
          } else if (d == 2) {
            diag += 2.0 * cf(d, up[0], up[1], up[2]);
          }
        }
        want[0] = diag;
        double got[7];
        PetscInt row = cols[0], ncols;
        MatGetValues(A, 1, &row, nc, cols, got);
        MatGetRow(A, row, &ncols, nullptr, nullptr);
        if (ncols != nc) ++bad_rows;
        MatRestoreRow(A, row, &ncols, nullptr, nullptr); // (which zeroes ncols)
        for (int e = 0; e < nc; ++e) worst = std::max(worst, std::fabs(got[e] - want[e]) / std::fabs(want[e]));
      }
  EXPECT_TRUE(fb::testing::all_ranks(bad_rows == 0)) << bad_rows << " rows with entries beyond the 7-point stencil";
  EXPECT_TRUE(fb::testing::all_ranks(rows == xm * ym * zm && rows > 0));
  // the same formula evaluated twice: only the contraction of its multiply-adds can differ (a few ulp)
  EXPECT_TRUE(fb::testing::all_ranks(worst < 1e-14)) << "largest relative deviation " << worst;
  PetscBool sym;
  ASSERT_EQ(MatIsSymmetric(A, 0.0, &sym), 0);
  EXPECT_TRUE(sym);
}

TEST(GasGuards, CellsSmallerThanParticlesRefused) {
  GasCase c;
  ASSERT_EQ(c.make(kOpts), 0); // cells 1.25 mm
  auto r = fb::testing::expect_petsc_error([&] { return fb::gas::GasSolver::check_cell_size(c.grid, 1e-3, false); });
  EXPECT_NE(r, 0);
  const std::string &m = fb::testing::last_error_message();
  EXPECT_TRUE(has(m, "grid_nx") && has(m, "grid_ny") && has(m, "grid_nz") && has(m, "gas_allow_small_cells")) << m;
  EXPECT_EQ(fb::gas::GasSolver::check_cell_size(c.grid, 1e-3, true), 0);  // override: warning only
  EXPECT_EQ(fb::gas::GasSolver::check_cell_size(c.grid, 5e-4, false), 0); // the seed: 2.5 diameters
}

TEST(GasGuards, BrokenPorosityStops) {
  GasCase c;
  ASSERT_EQ(c.make(kOpts), 0);
  ASSERT_EQ(VecSetValue(c.gas.porosity(), 5, 1.5, INSERT_VALUES), 0);
  VecAssemblyBegin(c.gas.porosity());
  VecAssemblyEnd(c.gas.porosity());
  auto r = fb::testing::expect_petsc_error([&] { return c.gas.step(1e-4); });
  EXPECT_NE(r, 0);
  EXPECT_TRUE(has(fb::testing::last_error_message(), "porosity")) << fb::testing::last_error_message();
}

TEST(GasGuards, NonFiniteVelocityStops) {
  GasCase c;
  ASSERT_EQ(c.make(kOpts), 0);
  ASSERT_EQ(c.gas.step(1e-4), 0);
  // A NaN in the old velocity of an interior face (as a diverging run would leave) must stop the next step.
  {
    PetscScalar ****u;
    PetscInt xs, ys, zs, xm, ym, zm;
    DMDAGetCorners(c.gas.face_dm(), &xs, &ys, &zs, &xm, &ym, &zm);
    DMDAVecGetArrayDOF(c.gas.face_dm(), c.gas.velocity(), &u);
    if (3 >= xs && 3 < xs + xm && 3 >= ys && 3 < ys + ym && 5 >= zs && 5 < zs + zm)
      u[5][3][3][2] = std::numeric_limits<double>::quiet_NaN(); // w on the interior z-face (3, 3, 5)
    DMDAVecRestoreArrayDOF(c.gas.face_dm(), c.gas.velocity(), &u);
  }
  auto r = fb::testing::expect_petsc_error([&] { return c.gas.step(1e-4); });
  EXPECT_NE(r, 0);
  const std::string &m = fb::testing::last_error_message();
  PetscPrintf(PETSC_COMM_WORLD, "guard message: %s\n", m.c_str());
  EXPECT_TRUE(has(m, "non-finite")) << m;
  EXPECT_TRUE(has(m, "gas_flow_step")) << m;
}

// Delta p / p: with the gas at rest-equivalent plug flow the only pressure variation is the hydrostatic head,
// rho g (H - dz/2) - rho g dz/2 over the cell centres, and the statistic reports exactly that over p.
TEST(GasGuards, PressureRangeStatistic) {
  GasCase c;
  ASSERT_EQ(c.make(std::string(kOpts) + "-gas_wall_bc free_slip -pressure_ksp_rtol 1e-12"), 0);
  for (int s = 0; s < 3; ++s) ASSERT_EQ(c.gas.step(1e-4), 0);
  const double rho = c.gas.density(), dz = 0.02 / 16;
  EXPECT_NEAR(c.gas.last_stats().dp_over_p, rho * 9.81 * (0.02 - dz) / 1e5, 1e-9 * rho * 9.81 * 0.02 / 1e5);
}

// Restart: k steps, copy the state into a fresh solver (as a checkpoint would), resume, 6 - k more steps, against
// 6 steps in one go. The scene changes eps every step so that eps^n matters. With gas_amg_rebuild_interval 3 a
// restart at step 3 is bitwise; at step 4 the resumed run builds its GAMG aggregates on step 4's matrix instead
// of reusing step 3's, so it agrees to solver tolerance (rtol 1e-8: 1e-6 relative asserted).
namespace {
// A bed whose porosity moves every flow step s (the pressure matrix changes with it), and a fixed drag field.
PetscErrorCode scene(GasCase &c, int s) {
  return fb::testing::set_cells(c.grid.dm(), c.gas.porosity(), [&](int i, int j, int k) {
    return 0.6 + 0.3 * std::sin(0.7 * i + 0.3 * j + 0.2 * k + 0.5 * s) * std::sin(0.1 * s + 0.05 * k);
  });
}
PetscErrorCode faces(GasCase &c) {
  return fb::testing::set_faces(c.gas.face_dm(), c.gas.drag_coefficient(),
                                [](int cc, int i, int j, int k) { return 2000.0 + 100.0 * ((i + 2 * j + 3 * k + cc) % 7); });
}

void restart_case(int k, double *du_rel, double *dp_rel) {
  GasCase ref, a, b;
  const std::string opts = std::string(kOpts) + "-gas_amg_rebuild_interval 3";
  ASSERT_EQ(ref.make(opts), 0);
  ASSERT_EQ(faces(ref), 0);
  for (int s = 0; s < 6; ++s) {
    ASSERT_EQ(scene(ref, s), 0);
    ASSERT_EQ(ref.gas.step(1e-4), 0);
  }
  ASSERT_EQ(a.make(opts), 0);
  ASSERT_EQ(faces(a), 0);
  for (int s = 0; s < k; ++s) {
    ASSERT_EQ(scene(a, s), 0);
    ASSERT_EQ(a.gas.step(1e-4), 0);
  }
  ASSERT_EQ(b.make(opts), 0);
  ASSERT_EQ(faces(b), 0);
  VecCopy(a.gas.velocity(), b.gas.velocity());
  VecCopy(a.gas.pressure(), b.gas.pressure());
  VecCopy(a.gas.porosity_old(), b.gas.porosity_old());
  b.gas.resume(a.gas.steps_done());
  for (int s = k; s < 6; ++s) {
    ASSERT_EQ(scene(b, s), 0);
    ASSERT_EQ(b.gas.step(1e-4), 0);
  }
  PetscReal du, dp;
  Vec t;
  VecDuplicate(ref.gas.velocity(), &t);
  VecWAXPY(t, -1.0, ref.gas.velocity(), b.gas.velocity());
  VecNorm(t, NORM_INFINITY, &du);
  VecDestroy(&t);
  VecDuplicate(ref.gas.pressure(), &t);
  VecWAXPY(t, -1.0, ref.gas.pressure(), b.gas.pressure());
  VecNorm(t, NORM_INFINITY, &dp);
  VecDestroy(&t);
  PetscReal umax, pmax;
  VecNorm(ref.gas.velocity(), NORM_INFINITY, &umax);
  VecNorm(ref.gas.pressure(), NORM_INFINITY, &pmax);
  *du_rel = du / umax, *dp_rel = dp / pmax;
  EXPECT_GT(umax, 0.2); // a flow that really moved
}
} // namespace

TEST(GasRestart, ResumeOnScheduleIsBitwise) {
  double du = -1, dp = -1;
  restart_case(3, &du, &dp);
  EXPECT_EQ(du, 0.0);
  EXPECT_EQ(dp, 0.0);
}

TEST(GasRestart, ResumeOffScheduleToSolverTolerance) {
  double du = -1, dp = -1;
  restart_case(4, &du, &dp);
  PetscPrintf(PETSC_COMM_WORLD, "restart off schedule: |du|/|u| = %.2e, |dp|/|p| = %.2e\n", du, dp);
  EXPECT_GE(du, 0.0);
  EXPECT_LT(du, 1e-6);
  EXPECT_LT(dp, 1e-6);
}

// gas_amg_reuse (docs/gas.md §7). Between two rebuilds, preconditioner keeps the whole GAMG hierarchy: its coarse
// operators are the same objects with the same values (no Galerkin product), while interpolation recomputes them
// every step. Either way every solve meets the KSP tolerance in the true residual ||b - A x||, not only CG's
// recursive one: the reused hierarchy is fitted to an older matrix, and only the iteration count may show it.
// The two runs' fields agree to the solver tolerance: each solve converges to rtol 1e-8 (|b| in units of one
// cell's inflow flux) from another preconditioner, and 8 steps keep that below 1e-6 relative, the bound
// GasRestart.ResumeOffScheduleToSolverTolerance uses for a resumed run that built its aggregates elsewhere.
namespace {
struct ReuseRun {
  std::vector<int> its;
  std::vector<bool> coarse_recomputed; // the first coarse level's operator is another matrix or other values
  std::vector<double> true_res_over_tol;
  std::vector<double> fine_jacobi_error; // |D^-1 1 - 1/diag(A)|: the finest smoother's diagonal is the current one
};

// The operator of the level below the finest: what a Galerkin product recomputes.
Mat coarse_operator(KSP ksp) {
  PC pc;
  KSPGetPC(ksp, &pc);
  PetscInt nl = 0;
  PCMGGetLevels(pc, &nl);
  EXPECT_GE(nl, 2) << "GAMG built no coarse level on this grid";
  if (nl < 2) return nullptr;
  KSP smoother;
  PCMGGetSmoother(pc, nl - 2, &smoother);
  Mat Ac;
  KSPGetOperators(smoother, &Ac, nullptr);
  return Ac;
}

void reuse_run(GasCase &c, const std::string &opts, int steps, ReuseRun *r) {
  ASSERT_EQ(c.make(std::string(kOpts) + "-gas_amg_rebuild_interval 4 " + opts), 0);
  ASSERT_EQ(faces(c), 0);
  Mat prev = nullptr, prev_copy = nullptr; // the last step's coarse operator, and a copy of its values
  for (int s = 0; s < steps; ++s) {
    ASSERT_EQ(scene(c, s), 0);
    ASSERT_EQ(c.gas.step(1e-4), 0);
    KSP ksp = c.gas.pressure_ksp();
    r->its.push_back(c.gas.last_stats().ksp_iterations);
    Mat Ac = coarse_operator(ksp);
    ASSERT_NE(Ac, nullptr);
    PetscBool same = PETSC_FALSE;
    // MatEqual is collective: call it only when every rank holds the same object as before (a new operator may
    // come back at the old address on one rank only)
    int kept = Ac == prev, all_kept = 0;
    MPI_Allreduce(&kept, &all_kept, 1, MPI_INT, MPI_LAND, PetscObjectComm((PetscObject)Ac));
    if (all_kept) MatEqual(Ac, prev_copy, &same);
    r->coarse_recomputed.push_back(!same);
    if (prev_copy) MatDestroy(&prev_copy);
    MatDuplicate(Ac, MAT_COPY_VALUES, &prev_copy);
    prev = Ac;
    Mat A;
    Vec b, x, res;
    KSPGetOperators(ksp, &A, nullptr);
    KSPGetRhs(ksp, &b);
    KSPGetSolution(ksp, &x);
    VecDuplicate(b, &res);
    MatMult(A, x, res);
    VecAYPX(res, -1.0, b); // b - A x
    PetscReal rn, bn, rtol, atol;
    VecNorm(res, NORM_2, &rn);
    VecNorm(b, NORM_2, &bn);
    VecDestroy(&res);
    KSPGetTolerances(ksp, &rtol, &atol, nullptr, nullptr);
    r->true_res_over_tol.push_back(rn / std::max(rtol * bn, atol));
    // the finest level's smoother: Chebyshev with point Jacobi (GAMG's default), set up on this step's matrix
    PC pc, fpc;
    KSP fine;
    PetscInt nl;
    KSPGetPC(ksp, &pc);
    PCMGGetLevels(pc, &nl);
    PCMGGetSmoother(pc, nl - 1, &fine);
    KSPGetPC(fine, &fpc);
    PetscBool jac;
    PetscObjectTypeCompare((PetscObject)fpc, PCJACOBI, &jac);
    ASSERT_TRUE(jac);
    Vec one, dinv, d;
    VecDuplicate(b, &one);
    VecDuplicate(b, &dinv);
    VecDuplicate(b, &d);
    VecSet(one, 1.0);
    PCApply(fpc, one, dinv);
    MatGetDiagonal(A, d);
    VecReciprocal(d);
    VecAXPY(d, -1.0, dinv);
    PetscReal dd, dm;
    VecNorm(d, NORM_INFINITY, &dd);
    VecNorm(dinv, NORM_INFINITY, &dm);
    r->fine_jacobi_error.push_back(dd / dm);
    VecDestroy(&one);
    VecDestroy(&dinv);
    VecDestroy(&d);
  }
  MatDestroy(&prev_copy);
}

double rel_diff(Vec a, Vec b) {
  Vec t;
  VecDuplicate(a, &t);
  VecWAXPY(t, -1.0, a, b);
  PetscReal d, m;
  VecNorm(t, NORM_INFINITY, &d);
  VecNorm(a, NORM_INFINITY, &m);
  VecDestroy(&t);
  return d / m;
}
} // namespace

TEST(GasAmgReuse, WholePreconditionerKeptBetweenRebuildsMeetsTheTolerance) {
  const int steps = 8; // rebuilds at steps 0 and 4
  GasCase pc_case, interp_case;
  ReuseRun pcr, ir;
  reuse_run(pc_case, "", steps, &pcr); // the default: gas_amg_reuse preconditioner
  reuse_run(interp_case, "-gas_amg_reuse interpolation ", steps, &ir);
  EXPECT_TRUE(pc_case.gas.amg_reuses_preconditioner());
  EXPECT_FALSE(interp_case.gas.amg_reuses_preconditioner());
  int its_pc = 0, its_i = 0;
  for (int s = 0; s < steps; ++s) {
    const bool rebuild = s % 4 == 0;
    EXPECT_EQ(pcr.coarse_recomputed[s], rebuild) << "step " << s;
    EXPECT_TRUE(ir.coarse_recomputed[s]) << "step " << s;
    EXPECT_LE(pcr.true_res_over_tol[s], 1.0 + 1e-6) << "step " << s;
    EXPECT_LE(ir.true_res_over_tol[s], 1.0 + 1e-6) << "step " << s;
    EXPECT_LT(pcr.fine_jacobi_error[s], 1e-14) << "step " << s;
    EXPECT_LT(ir.fine_jacobi_error[s], 1e-14) << "step " << s;
    its_pc += pcr.its[s], its_i += ir.its[s];
    PetscPrintf(PETSC_COMM_WORLD, "step %d: its %d (preconditioner) %d (interpolation), |b-Ax|/tol %.3f %.3f\n", s,
                pcr.its[s], ir.its[s], pcr.true_res_over_tol[s], ir.true_res_over_tol[s]);
  }
  // an older hierarchy may cost an iteration now and then, not a rise that eats the saved set-up
  EXPECT_LE(its_pc, its_i + steps / 2);
  const double du = rel_diff(interp_case.gas.velocity(), pc_case.gas.velocity());
  const double dp = rel_diff(interp_case.gas.pressure(), pc_case.gas.pressure());
  PetscPrintf(PETSC_COMM_WORLD, "preconditioner against interpolation reuse: |du|/|u| = %.2e, |dp|/|p| = %.2e\n", du,
              dp);
  EXPECT_LT(du, 1e-6);
  EXPECT_LT(dp, 1e-6);
}

// An explicit -pressure_ksp_reuse_preconditioner is the user's: false recomputes the coarse operators every step as
// interpolation does, true keeps the first hierarchy for good (PETSc's meaning), whatever gas_amg_reuse says.
TEST(GasAmgReuse, UsersReusePreconditionerOptionWins) {
  {
    GasCase c;
    ReuseRun r;
    reuse_run(c, "-pressure_ksp_reuse_preconditioner false ", 6, &r);
    EXPECT_FALSE(c.gas.amg_reuses_preconditioner());
    for (int s = 0; s < 6; ++s) EXPECT_TRUE(r.coarse_recomputed[s]) << "step " << s;
  }
  {
    GasCase c;
    ReuseRun r;
    reuse_run(c, "-pressure_ksp_reuse_preconditioner ", 6, &r);
    EXPECT_FALSE(c.gas.amg_reuses_preconditioner());
    for (int s = 0; s < 6; ++s) EXPECT_EQ(r.coarse_recomputed[s], s == 0) << "step " << s;
    for (int s = 0; s < 6; ++s) EXPECT_LE(r.true_res_over_tol[s], 1.0 + 1e-6) << "step " << s;
  }
}
