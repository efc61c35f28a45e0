#include "fluidbed/gas/gas_solver.hpp"

#include "fluidbed/core/collective.hpp"

#include <petsctime.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace fb::gas {

namespace {
constexpr double kGasConstant = 8.314462618; // J mol^-1 K^-1
using I3 = std::array<int, 3>;
inline I3 shift(I3 x, int d, int s) {
  x[d] += s;
  return x;
}
inline bool finite(double v) { return std::isfinite(v); }

// What a rank that found a non-finite value says (fb::collective_check raises it on every rank).
std::string diverged(long step, const std::string &what) {
  return "gas step " + std::to_string(step) + ": the gas flow diverged (non-finite " + what +
         "). The run stops here so that no non-finite field is written. Reduce gas_flow_step, use gas_drag_scheme: "
         "implicit, or check the drag fields of the coupling";
}

// The pressure solver's options, checked before any solver object is made. PETSc's KSPSetFromOptions stops on an
// unknown -pressure_ksp_type or -pressure_pc_type with "Unable to find requested KSP type bogus" and a traceback
// that names neither the option nor what it takes, and it takes a negative -pressure_ksp_rtol, _atol or _max_it as
// "PETSc's default" without a word. Every -pressure_*ksp_type and -pressure_*pc_type is looked up (the inner
// solvers' too: -pressure_sub_pc_type, -pressure_mg_levels_ksp_type), read from the whole list so that none is
// marked used: one that nothing reads is still reported as unused after the first step.
PetscErrorCode check_pressure_options(MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscCall(KSPInitializePackage()); // the lists of KSP and PC types
  PetscCall(PCInitializePackage());
  char *all = nullptr;
  PetscCall(PetscOptionsGetAll(nullptr, &all));
  std::vector<std::string> tok;
  for (char *t = std::strtok(all, " "); t; t = std::strtok(nullptr, " ")) tok.push_back(t);
  PetscCall(PetscFree(all));
  auto ends_with = [](const std::string &a, const std::string &b) {
    return a.size() >= b.size() && a.compare(a.size() - b.size(), b.size(), b) == 0;
  };
  for (size_t i = 0; i < tok.size(); ++i) {
    const std::string &name = tok[i];
    const bool is_ksp = ends_with(name, "_ksp_type"), is_pc = ends_with(name, "_pc_type");
    if (name.rfind("-pressure_", 0) != 0 || !(is_ksp || is_pc)) continue;
    const std::string value = i + 1 < tok.size() && tok[i + 1][0] != '-' ? tok[i + 1] : "";
    PetscFunctionList list = is_ksp ? KSPList : PCList;
    void (*found)(void) = nullptr;
    if (!value.empty()) PetscCall(PetscFunctionListFind(list, value.c_str(), &found));
    if (found) continue;
    // a few common types that this PETSc has (hypre and ml only where PETSc was built with them)
    const std::vector<const char *> common =
        is_ksp ? std::vector<const char *>{KSPCG, KSPGMRES, KSPFGMRES, KSPBCGS, KSPMINRES, KSPRICHARDSON, KSPCHEBYSHEV,
                                           KSPPREONLY}
               : std::vector<const char *>{PCGAMG, PCHYPRE, PCML, PCJACOBI, PCBJACOBI, PCSOR, PCICC, PCILU, PCASM, PCNONE};
    std::string some;
    for (const char *t : common) {
      void (*f)(void) = nullptr;
      PetscCall(PetscFunctionListFind(list, t, &f));
      if (f) some += (some.empty() ? "" : ", ") + std::string(t);
    }
    const std::string what = value.empty() ? "no type given"
                                           : std::string("PETSc has no ") +
                                                 (is_ksp ? "Krylov method (KSP)" : "preconditioner (PC)") +
                                                 " of that name";
    // (fluidbed -help stops before any solver exists, so it cannot list them; PETSc's manual pages do)
    SETERRQ(comm, PETSC_ERR_USER_INPUT,
            "option %s %s: %s; it takes one of this PETSc's %s types, for example %s (default %s; PETSc's "
            "manual page %s lists them all)",
            name.c_str(), value.empty() ? "(no value)" : value.c_str(), what.c_str(), is_ksp ? "KSP" : "PC",
            some.c_str(), is_ksp ? KSPCG : PCGAMG, is_ksp ? "KSPType" : "PCType");
  }
  // The tolerances: PETSc reads a negative value as PETSC_DEFAULT (its own default, not this solver's).
  PetscInt it = 0;
  PetscBool set = PETSC_FALSE;
  char text[64] = ""; // the value as given (PETSc's own %g would print -1 as "-1.")
  // 0 is a tolerance PETSc takes (rtol 0: a purely absolute test, atol 0: purely relative), but not both at once:
  // then no solve could converge before the iteration limit
  PetscBool rset = PETSC_FALSE, aset = PETSC_FALSE;
  PetscReal rtol = 1, atol = 1;
  char rtext[64] = "", atext[64] = "";
  PetscCall(PetscOptionsGetString(nullptr, "pressure_", "-ksp_rtol", rtext, sizeof rtext, &set));
  PetscCall(PetscOptionsGetReal(nullptr, "pressure_", "-ksp_rtol", &rtol, &rset));
  PetscCheck(!rset || (rtol >= 0 && rtol < 1), comm, PETSC_ERR_USER_INPUT,
             "option -pressure_ksp_rtol %s (or 'pressure: ksp_rtol:' in the case file): the pressure solve's "
             "relative tolerance must lie in [0, 1) (default 1e-8; 0 leaves the absolute test alone)",
             rtext);
  PetscCall(PetscOptionsGetString(nullptr, "pressure_", "-ksp_atol", atext, sizeof atext, &set));
  PetscCall(PetscOptionsGetReal(nullptr, "pressure_", "-ksp_atol", &atol, &aset));
  PetscCheck(!aset || atol >= 0, comm, PETSC_ERR_USER_INPUT,
             "option -pressure_ksp_atol %s (or 'pressure: ksp_atol:' in the case file): the pressure solve's "
             "absolute tolerance must not be negative, in units of one cell's inflow flux (default 1e-10; 0 leaves "
             "the relative test alone)",
             atext);
  PetscCheck(!(rset && aset && rtol == 0 && atol == 0), comm, PETSC_ERR_USER_INPUT,
             "options -pressure_ksp_rtol %s and -pressure_ksp_atol %s: with both tolerances 0 no pressure solve "
             "converges before -pressure_ksp_max_it; give one of them above 0",
             rtext, atext);
  PetscCall(PetscOptionsGetString(nullptr, "pressure_", "-ksp_max_it", text, sizeof text, &set));
  PetscCall(PetscOptionsGetInt(nullptr, "pressure_", "-ksp_max_it", &it, &set));
  PetscCheck(!set || it >= 1, comm, PETSC_ERR_USER_INPUT,
             "option -pressure_ksp_max_it %s (or 'pressure: ksp_max_it:' in the case file): the pressure solve's "
             "iteration limit must be a whole number of at least 1 (default 1000)",
             text);
  PetscFunctionReturn(PETSC_SUCCESS);
}

enum class Ghost { Sym, Anti, ZeroGrad };

// Events for -log_view: where a flow step spends its time besides the KSP.
PetscLogEvent ev_load = -1, ev_predict, ev_assemble, ev_correct, ev_diag;
PetscErrorCode register_events() {
  PetscFunctionBeginUser;
  if (ev_load >= 0) PetscFunctionReturn(PETSC_SUCCESS);
  PetscClassId cid;
  PetscCall(PetscClassIdRegister("fluidbed gas", &cid));
  PetscCall(PetscLogEventRegister("GasLoadGhosts", cid, &ev_load));
  PetscCall(PetscLogEventRegister("GasPredictor", cid, &ev_predict));
  PetscCall(PetscLogEventRegister("GasAssembleP", cid, &ev_assemble));
  PetscCall(PetscLogEventRegister("GasCorrect", cid, &ev_correct));
  PetscCall(PetscLogEventRegister("GasDiagnostics", cid, &ev_diag));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Fills the points of f outside the physical index range [0, last] along direction d. `staggered` means the
// field sits on the boundary planes along d (a face-normal component, physical 0..n), otherwise it is
// cell-centred along d (physical 0..n-1) and the boundary lies half a cell outside the first/last point.
void ghost_pass(PaddedField &f, int d, int n, bool staggered, Ghost lower, Ghost upper) {
  const int last = staggered ? n : n - 1;
  const int e1 = (d + 1) % 3, e2 = (d + 2) % 3;
  I3 x;
  for (x[e2] = f.begin(e2); x[e2] < f.end(e2); ++x[e2])
    for (x[e1] = f.begin(e1); x[e1] < f.end(e1); ++x[e1]) {
      for (int idx = f.begin(d); idx < 0; ++idx) {
        I3 y = x;
        x[d] = idx;
        if (lower == Ghost::ZeroGrad) y[d] = 0;
        else y[d] = std::clamp(staggered ? -idx : -1 - idx, 0, last);
        f(x) = (lower == Ghost::Anti ? -1.0 : 1.0) * f(y);
      }
      for (int idx = last + 1; idx < f.end(d); ++idx) {
        I3 y = x;
        x[d] = idx;
        if (upper == Ghost::ZeroGrad) y[d] = last;
        else y[d] = std::clamp(staggered ? 2 * n - idx : 2 * n - 1 - idx, 0, last);
        f(x) = (upper == Ghost::Anti ? -1.0 : 1.0) * f(y);
      }
    }
}
} // namespace

GasSolver::~GasSolver() {
  Vec *vs[] = {&eps_, &eps_old_, &p_, &dp_, &rhs_, &u_, &ustar_, &B_, &Bv_, &cell_loc_, &face_loc_};
  for (Vec *v : vs)
    if (*v) VecDestroy(v);
  if (A_) MatDestroy(&A_);
  if (ksp_) KSPDestroy(&ksp_);
  if (face_) DMDestroy(&face_);
  if (pdm_) DMDestroy(&pdm_);
  if (cell3_) DMDestroy(&cell3_);
}

PetscErrorCode GasSolver::check_cell_size(const Grid &grid, double d, bool allow, double min_ratio) {
  PetscFunctionBeginUser;
  double hmin = std::min({grid.h[0], grid.h[1], grid.h[2]});
  if (d > 0 && hmin < min_ratio * d) {
    if (!allow)
      SETERRQ(grid.comm(), PETSC_ERR_USER_INPUT,
              "gas cells are too small for the particles: the smallest cell edge is %g m = %.3g particle diameters "
              "(dem_diameter = %g m), below the %.3g diameters the volume-averaged gas equations need (a cell must "
              "hold several particles, or porosity and drag become noise). Use fewer cells (grid_nx, grid_ny, "
              "grid_nz) or set gas_allow_small_cells: true to run anyway",
              hmin, hmin / d, d, min_ratio);
    PetscCall(PetscPrintf(grid.comm(),
                          "WARNING: gas cells of %g m are only %.3g particle diameters (gas_allow_small_cells is "
                          "set); porosity and drag fields will be noisy\n",
                          hmin, hmin / d));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasSolver::setup(const Grid &grid, const GasParams &p, double gravity, double particle_diameter) {
  PetscFunctionBeginUser;
  PetscCall(register_events());
  PetscCheck(!face_, grid.comm(), PETSC_ERR_ORDER, "GasSolver::setup() called twice; make a new GasSolver instead");
  PetscCall(check_pressure_options(grid.comm()));
  grid_ = &grid;
  comm_ = grid.comm();
  cell_ = grid.dm();
  n_ = grid.n, h_ = grid.h, lo_ = grid.lo, hi_ = grid.hi;
  for (int d = 0; d < 3; ++d) fhi_[d] = hi_[d] + (hi_[d] == n_[d] ? 1 : 0);

  p_op_ = p.pressure;
  rho_ = p_op_ * p.molar_mass / (kGasConstant * p.temperature);
  mu_ = p.viscosity;
  U_target_ = p.inflow_velocity;
  ramp_ = p.inflow_ramp;
  U_in_ = ramp_ > 0 ? 0.0 : U_target_; // the flow at step 0 (the ramp sets it in every step)
  dt_default_ = p.flow_step;
  g_ = gravity; // one gravity for gas and particles (domain_gravity)
  implicit_ = p.implicit_drag;
  allow_unstable_ = p.allow_unstable;
  no_slip_ = p.wall_bc == WallBc::NoSlip;
  upwind_ = p.convection == Convection::Upwind;
  dp_warn_ = p.dp_warn;
  amg_rebuild_ = p.amg_rebuild_interval;
  amg_reuse_pc_ = p.amg_reuse == AmgReuse::Preconditioner;
  if (particle_diameter > 0)
    PetscCall(check_cell_size(grid, particle_diameter, p.allow_small_cells, p.min_cell_diameters));
  // The pressure system is scaled to units of one cell's inflow flux, so KSP tolerances and the reported mass
  // residual read the same whatever the grid and velocity (1 mm/s floor for a closed box).
  flux_scale_ = 1.0 / (std::max(U_target_, 1e-3) * h_[0] * h_[1]);

  PetscCall(create_dms());
  PetscCall(DMCreateGlobalVector(cell_, &eps_));
  PetscCall(VecDuplicate(eps_, &eps_old_));
  PetscCall(VecDuplicate(eps_, &p_));
  PetscCall(VecDuplicate(eps_, &dp_));
  PetscCall(VecDuplicate(eps_, &rhs_));
  PetscCall(VecSet(eps_, 1.0));
  PetscCall(VecSet(eps_old_, 1.0));
  PetscCall(VecSet(p_, 0.0));
  PetscCall(PetscObjectSetName((PetscObject)eps_, "porosity"));
  PetscCall(PetscObjectSetName((PetscObject)p_, "pressure"));
  PetscCall(DMCreateGlobalVector(face_, &u_));
  PetscCall(VecDuplicate(u_, &ustar_));
  PetscCall(VecDuplicate(u_, &B_));
  PetscCall(VecDuplicate(u_, &Bv_));
  PetscCall(VecSet(u_, 0.0));
  PetscCall(VecSet(ustar_, 0.0));
  PetscCall(VecSet(B_, 0.0));
  PetscCall(VecSet(Bv_, 0.0));
  PetscCall(PetscObjectSetName((PetscObject)u_, "gas_velocity"));
  PetscCall(DMCreateLocalVector(cell_, &cell_loc_));
  PetscCall(DMCreateLocalVector(face_, &face_loc_));

  PetscCall(DMSetMatrixPreallocateSkip(pdm_, PETSC_TRUE)); // sizes and the local-to-global map; set_matrix_pattern
  PetscCall(DMCreateMatrix(pdm_, &A_));                     // gives the nonzeros
  PetscCall(set_matrix_pattern());
  PetscCall(MatSetOption(A_, MAT_SYMMETRIC, PETSC_TRUE));
  PetscCall(MatSetOption(A_, MAT_SYMMETRY_ETERNAL, PETSC_TRUE));
  PetscCall(MatSetOption(A_, MAT_SPD, PETSC_TRUE));

  // Default solver chosen by measurement (docs/gas.md): CG + GAMG. -pressure_ksp_*/-pressure_pc_* override it.
  PetscCall(KSPCreate(comm_, &ksp_));
  PetscCall(KSPSetOptionsPrefix(ksp_, "pressure_"));
  PetscCall(KSPSetType(ksp_, KSPCG));
  PC pc;
  PetscCall(KSPGetPC(ksp_, &pc));
  PetscCall(PCSetType(pc, PCGAMG));
  // Coarsen to at most 500 unknowns, then solve there directly, instead of GAMG's 50: one level fewer of smoothing
  // per cycle, 11.0 -> 10.5 CG iterations a solve on the 4,000-cell bench bed and a 6 % (1 rank) to 12 % (2 ranks)
  // shorter gas stage (docs/gas.md §7). -pressure_pc_gamg_coarse_eq_limit overrides it.
  PetscCall(PCGAMGSetCoarseEqLim(pc, 500));
  PetscCall(KSPSetTolerances(ksp_, 1e-8, 1e-10, PETSC_DEFAULT, 1000));
  // No KSPSetDM: PETSc 3.18's DMDA injection is vertex-centred only, so geometric -pressure_pc_type mg on these
  // cell-centred unknowns fails; the algebraic multigrids (gamg, hypre, ml) need no DM.
  PetscCall(KSPSetFromOptions(ksp_));
  // CG's unpreconditioned norm makes -pressure_ksp_atol a bound on the true mass residual (units: one cell's
  // inflow flux). Only where the user left the norm alone and the method supports it.
  PetscBool cg, norm_set;
  PetscCall(PetscObjectTypeCompare((PetscObject)ksp_, KSPCG, &cg));
  PetscCall(PetscOptionsHasName(nullptr, "pressure_", "-ksp_norm_type", &norm_set));
  if (cg && !norm_set) PetscCall(KSPSetNormType(ksp_, KSP_NORM_UNPRECONDITIONED));
  PetscBool reuse_set;
  PetscCall(PetscObjectTypeCompare((PetscObject)pc, PCGAMG, &gamg_));
  PetscCall(PetscOptionsHasName(nullptr, "pressure_", "-pc_gamg_reuse_interpolation", &reuse_set));
  if (reuse_set) gamg_ = PETSC_FALSE; // the user decides
  PetscCall(PetscOptionsHasName(nullptr, "pressure_", "-ksp_reuse_preconditioner", &reuse_set));
  if (reuse_set || !gamg_) amg_reuse_pc_ = false; // the user's -pressure_ksp_reuse_preconditioner, or no schedule

  // Padded (ghost-framed) local copies: owned points plus kGhost layers, including outside the domain.
  I3 a, b;
  for (int d = 0; d < 3; ++d) a[d] = lo_[d] - kGhost, b[d] = fhi_[d] + kGhost;
  for (PaddedField *f : {&eps_p_, &p_p_, &dp_p_, &div_p_}) f->resize(a, b);
  for (int c = 0; c < 3; ++c)
    for (auto *arr : {&u_p_, &us_p_, &ef_p_, &b_p_, &a_p_, &cf_p_}) (*arr)[c].resize(a, b);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasSolver::create_dms() {
  PetscFunctionBeginUser;
  PetscInt m, nn, p;
  PetscCall(DMDAGetInfo(cell_, nullptr, nullptr, nullptr, nullptr, &m, &nn, &p, nullptr, nullptr, nullptr, nullptr,
                        nullptr, nullptr));
  const PetscInt *lx, *ly, *lz;
  PetscCall(DMDAGetOwnershipRanges(cell_, &lx, &ly, &lz));
  std::vector<PetscInt> fx(lx, lx + m), fy(ly, ly + nn), fz(lz, lz + p);
  fx.back() += 1, fy.back() += 1, fz.back() += 1; // the last process column owns the closing face layer
  PetscCall(DMDACreate3d(comm_, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DMDA_STENCIL_BOX, n_[0] + 1,
                         n_[1] + 1, n_[2] + 1, m, nn, p, 3, 2, fx.data(), fy.data(), fz.data(), &face_));
  PetscCall(DMSetUp(face_));
  PetscCall(DMDASetFieldName(face_, 0, "u"));
  PetscCall(DMDASetFieldName(face_, 1, "v"));
  PetscCall(DMDASetFieldName(face_, 2, "w"));
  PetscInt xs, ys, zs, xm, ym, zm;
  PetscCall(DMDAGetCorners(face_, &xs, &ys, &zs, &xm, &ym, &zm));
  PetscCheck(xs == lo_[0] && ys == lo_[1] && zs == lo_[2] && xs + xm == fhi_[0] && ys + ym == fhi_[1] &&
                 zs + zm == fhi_[2],
             PETSC_COMM_SELF, PETSC_ERR_PLIB, "face DMDA ownership does not follow the cell DMDA");

  PetscCall(DMDACreate3d(comm_, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DMDA_STENCIL_STAR, n_[0], n_[1],
                         n_[2], m, nn, p, 1, 1, lx, ly, lz, &pdm_));
  PetscCall(DMSetUp(pdm_));
  const Box &bx = grid_->box();
  PetscCall(DMDASetUniformCoordinates(pdm_, bx.lo[0] + 0.5 * h_[0], bx.hi[0] - 0.5 * h_[0], bx.lo[1] + 0.5 * h_[1],
                                      bx.hi[1] - 0.5 * h_[1], bx.lo[2] + 0.5 * h_[2], bx.hi[2] - 0.5 * h_[2]));
  PetscCall(DMDACreate3d(comm_, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DMDA_STENCIL_BOX, n_[0], n_[1],
                         n_[2], m, nn, p, 3, 1, lx, ly, lz, &cell3_));
  PetscCall(DMSetUp(cell3_));
  PetscCall(DMDASetFieldName(cell3_, 0, "ux"));
  PetscCall(DMDASetFieldName(cell3_, 1, "uy"));
  PetscCall(DMDASetFieldName(cell3_, 2, "uz"));
  PetscCall(DMDASetUniformCoordinates(cell3_, bx.lo[0] + 0.5 * h_[0], bx.hi[0] - 0.5 * h_[0], bx.lo[1] + 0.5 * h_[1],
                                      bx.hi[1] - 0.5 * h_[1], bx.lo[2] + 0.5 * h_[2], bx.hi[2] - 0.5 * h_[2]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// The 7-point pattern in COO form, 7 entries per owned cell in asm_rows_' order: the cell, then its lower and upper
// neighbour in x, y, z; a neighbour outside the domain gets column -1, which PETSc drops (its value, 0, with it).
// Assembling by MatSetValuesCOO writes each step's values straight into the matrix's arrays; MatSetValuesStencil
// translated and searched 7 columns per row (with the coefficients formed once per face, the assembly of the
// 4,000-cell bench bed went from 0.100 to 0.017 s per 200 steps, docs/gas.md §7).
PetscErrorCode GasSolver::set_matrix_pattern() {
  PetscFunctionBeginUser;
  PetscInt gs[3], gm[3];
  PetscCall(DMDAGetGhostCorners(pdm_, &gs[0], &gs[1], &gs[2], &gm[0], &gm[1], &gm[2]));
  auto local = [&](const I3 &x) { return (PetscInt)(((x[2] - gs[2]) * gm[1] + (x[1] - gs[1])) * gm[0] + (x[0] - gs[0])); };
  const size_t ncells = (size_t)(hi_[0] - lo_[0]) * (hi_[1] - lo_[1]) * (hi_[2] - lo_[2]);
  std::vector<PetscInt> ri(7 * ncells), cj(7 * ncells);
  size_t e = 0;
  I3 q;
  for (q[2] = lo_[2]; q[2] < hi_[2]; ++q[2])
    for (q[1] = lo_[1]; q[1] < hi_[1]; ++q[1])
      for (q[0] = lo_[0]; q[0] < hi_[0]; ++q[0]) {
        const PetscInt row = local(q);
        for (int k = 0; k < 7; ++k) ri[e + k] = row;
        cj[e] = row;
        for (int d = 0; d < 3; ++d) {
          cj[e + 1 + 2 * d] = q[d] > 0 ? local(shift(q, d, -1)) : -1;
          cj[e + 2 + 2 * d] = q[d] + 1 < n_[d] ? local(shift(q, d, 1)) : -1;
        }
        e += 7;
      }
  PetscCall(MatSetPreallocationCOOLocal(A_, (PetscCount)ri.size(), ri.data(), cj.data()));
  asm_rows_.assign(7 * ncells, 0.0);
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---- ghost-framed copies ---------------------------------------------------------------------------------

PetscErrorCode GasSolver::copy_cell_local(Vec local, PaddedField &out) const {
  PetscFunctionBeginUser;
  PetscInt gs[3], gm[3];
  PetscCall(DMDAGetGhostCorners(cell_, &gs[0], &gs[1], &gs[2], &gm[0], &gm[1], &gm[2]));
  const PetscScalar ***a;
  PetscCall(DMDAVecGetArrayRead(cell_, local, &a));
  I3 b, e;
  for (int d = 0; d < 3; ++d) b[d] = std::max<int>(out.begin(d), gs[d]), e[d] = std::min<int>(out.end(d), gs[d] + gm[d]);
  for (int k = b[2]; k < e[2]; ++k)
    for (int j = b[1]; j < e[1]; ++j)
      for (int i = b[0]; i < e[0]; ++i) out(i, j, k) = a[k][j][i];
  PetscCall(DMDAVecRestoreArrayRead(cell_, local, &a));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasSolver::copy_face_local(Vec local, std::array<PaddedField, 3> &out) const {
  PetscFunctionBeginUser;
  PetscInt gs[3], gm[3];
  PetscCall(DMDAGetGhostCorners(face_, &gs[0], &gs[1], &gs[2], &gm[0], &gm[1], &gm[2]));
  const PetscScalar ****a;
  PetscCall(DMDAVecGetArrayDOFRead(face_, local, &a));
  for (int c = 0; c < 3; ++c) {
    PaddedField &f = out[c];
    I3 b, e;
    for (int d = 0; d < 3; ++d) {
      int phys_end = n_[d] + (d == c ? 1 : 0); // padding entries of the face DM are not copied
      b[d] = std::max<int>(f.begin(d), gs[d]);
      e[d] = std::min<int>({f.end(d), (int)(gs[d] + gm[d]), phys_end});
    }
    for (int k = b[2]; k < e[2]; ++k)
      for (int j = b[1]; j < e[1]; ++j)
        for (int i = b[0]; i < e[0]; ++i) f(i, j, k) = a[k][j][i][c];
  }
  PetscCall(DMDAVecRestoreArrayDOFRead(face_, local, &a));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Cell scalars: zero gradient through walls and inflow; at the top either zero gradient (eps) or the Dirichlet
// value 0 on the boundary face (p, p'), i.e. the ghost is minus the last cell.
void GasSolver::fill_cell_ghosts(PaddedField &f, bool top_dirichlet) const {
  ghost_pass(f, 0, n_[0], false, Ghost::Sym, Ghost::Sym);
  ghost_pass(f, 1, n_[1], false, Ghost::Sym, Ghost::Sym);
  ghost_pass(f, 2, n_[2], false, Ghost::Sym, top_dirichlet ? Ghost::Anti : Ghost::Sym);
}

// Velocity component c. Side walls: no penetration (normal component odd about the wall face) and no-slip
// (tangential odd about the wall) or free-slip (even). Bottom: prescribed inflow, zero tangential velocity.
// Top: zero-gradient outflow for every component.
void GasSolver::fill_face_ghosts(int c, PaddedField &f) const {
  for (int d = 0; d < 2; ++d) {
    Ghost g = (d == c || no_slip_) ? Ghost::Anti : Ghost::Sym;
    ghost_pass(f, d, n_[d], d == c, g, g);
  }
  if (c == 2) ghost_pass(f, 2, n_[2], true, Ghost::ZeroGrad, Ghost::ZeroGrad);
  else ghost_pass(f, 2, n_[2], false, Ghost::Anti, Ghost::ZeroGrad);
}

PetscErrorCode GasSolver::load_ghosted() {
  PetscFunctionBeginUser;
  PetscCall(DMGlobalToLocal(cell_, eps_, INSERT_VALUES, cell_loc_));
  PetscCall(copy_cell_local(cell_loc_, eps_p_));
  fill_cell_ghosts(eps_p_, false);
  PetscCall(DMGlobalToLocal(cell_, p_, INSERT_VALUES, cell_loc_));
  PetscCall(copy_cell_local(cell_loc_, p_p_));
  fill_cell_ghosts(p_p_, true);
  PetscCall(DMGlobalToLocal(face_, u_, INSERT_VALUES, face_loc_));
  PetscCall(copy_face_local(face_loc_, u_p_));
  for (int c = 0; c < 3; ++c) fill_face_ghosts(c, u_p_[c]);
  PetscCall(DMGlobalToLocal(face_, B_, INSERT_VALUES, face_loc_));
  PetscCall(copy_face_local(face_loc_, b_p_));
  // Face porosity: mean of the two cells sharing the face (the ghost cells make it the adjacent cell's value on
  // the boundary). On the distributor face (set_distributor_face) it is the bed cell's above: the plenum below
  // holds no particles, and the mean would halve the pressure gradient the particles on the distributor feel.
  // One linear index over the frame (all padded fields share its shape); the first layer along c has no cell
  // below it and is left as it is.
  const PaddedField &shape = eps_p_;
  const std::ptrdiff_t st[3] = {1, shape.s[0], (std::ptrdiff_t)shape.s[0] * shape.s[1]};
  const double *E = eps_p_.a.data();
  for (int c = 0; c < 3; ++c) {
    double *EF = ef_p_[c].a.data();
    const std::ptrdiff_t sc = st[c];
    std::ptrdiff_t p = 0;
    for (int k = shape.begin(2); k < shape.end(2); ++k)
      for (int j = shape.begin(1); j < shape.end(1); ++j) {
        const bool first_layer = (c == 2 && k == shape.begin(2)) || (c == 1 && j == shape.begin(1));
        const bool on_distributor = c == 2 && distributor_ > 0 && k == distributor_;
        for (int i = shape.begin(0); i < shape.end(0); ++i, ++p) {
          if (first_layer || (c == 0 && i == shape.begin(0))) continue;
          EF[p] = on_distributor ? E[p] : 0.5 * (E[p - sc] + E[p]);
        }
      }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---- the flow step ------------------------------------------------------------------------------------------

PetscErrorCode GasSolver::check_inputs(double dt) {
  PetscFunctionBeginUser;
  bool bad = false;
  std::string msg;
  {
    const PetscScalar ***e;
    PetscCall(DMDAVecGetArrayRead(cell_, eps_, &e));
    for (int k = lo_[2]; k < hi_[2] && !bad; ++k)
      for (int j = lo_[1]; j < hi_[1] && !bad; ++j)
        for (int i = lo_[0]; i < hi_[0] && !bad; ++i)
          if (!(e[k][j][i] > 0.0 && e[k][j][i] <= 1.0)) {
            bad = true;
            msg = format_message("gas step %ld: porosity %g in cell (%d,%d,%d) is outside (0, 1]; the particle-to-grid "
                      "deposit is broken (check dem_diameter and the porosity clipping of the coupling)",
                      nsteps_, (double)e[k][j][i], i, j, k);
          }
    PetscCall(DMDAVecRestoreArrayRead(cell_, eps_, &e));
  }
  double max_ratio = 0;
  {
    const PetscScalar ****bb, ****bv;
    PetscCall(DMDAVecGetArrayDOFRead(face_, B_, &bb));
    PetscCall(DMDAVecGetArrayDOFRead(face_, Bv_, &bv));
    for (int k = lo_[2]; k < fhi_[2] && !bad; ++k)
      for (int j = lo_[1]; j < fhi_[1] && !bad; ++j)
        for (int i = lo_[0]; i < fhi_[0] && !bad; ++i)
          for (int c = 0; c < 3; ++c) {
            double B = bb[k][j][i][c], S = bv[k][j][i][c];
            if (!(B >= 0.0 && finite(B) && finite(S))) {
              bad = true;
              msg = format_message("gas step %ld: drag coefficient B = %g or drag source Bv = %g at face (%d,%d,%d) dof %d is "
                        "negative or not finite; the drag deposit of the coupling is broken",
                        nsteps_, B, S, i, j, k, c);
              break;
            }
            I3 x{i, j, k};
            if (!implicit_ && x[(c + 1) % 3] < n_[(c + 1) % 3] && x[(c + 2) % 3] < n_[(c + 2) % 3])
              max_ratio = std::max(max_ratio, B * dt / (ef_p_[c](x) * rho_));
          }
    PetscCall(DMDAVecRestoreArrayDOFRead(face_, B_, &bb));
    PetscCall(DMDAVecRestoreArrayDOFRead(face_, Bv_, &bv));
  }
  PetscCall(collective_check(comm_, !bad, msg, PETSC_ERR_USER_INPUT));
  // the explicit drag's stability bound (the implicit update has none: no ratio, no reduction)
  double gmax = 0;
  if (!implicit_) PetscCallMPI(MPI_Allreduce(&max_ratio, &gmax, 1, MPI_DOUBLE, MPI_MAX, comm_));
  if (!implicit_ && gmax > kExplicitDragLimit) {
    PetscCheck(allow_unstable_, comm_, PETSC_ERR_USER_INPUT,
               "gas_drag_scheme: explicit is unstable for this flow step: max B dt/(eps rho_g) = %.3g exceeds %g "
               "(the explicit drag update multiplies the velocity by 1 - B dt/(eps rho_g) each step). Use "
               "gas_drag_scheme: implicit (the default), or reduce gas_flow_step below %.3g s; "
               "gas_allow_unstable: true runs it anyway",
               gmax, kExplicitDragLimit, dt * kExplicitDragLimit / gmax);
    if (!warned_unstable_)
      PetscCall(PetscPrintf(comm_,
                            "WARNING: gas_drag_scheme explicit with B dt/(eps rho_g) = %.3g > %g: expect the gas "
                            "velocity to diverge (gas_allow_unstable is set)\n",
                            gmax, kExplicitDragLimit));
    warned_unstable_ = true;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Momentum predictor on every owned velocity face that is not prescribed (walls, inflow):
//   u* = [eps rho u^n/dt - conv + visc - eps grad p^n + Bv + eps rho g] / (eps rho/dt + B)     (implicit drag)
//   u* = [eps rho u^n/dt - conv + visc - eps grad p^n + Bv - B u^n + eps rho g] / (eps rho/dt)  (explicit)
// conv: first-order upwind of the mass fluxes through the faces of the staggered control volume, in the
// non-conservative flux form sum_in m_in (u_P - u_nb) / V (bounded, and consistent with continuity).
// visc: div(eps sigma), sigma = mu (grad u + grad u^T) - 2/3 mu div(u) I, explicit.
PetscErrorCode GasSolver::predictor(double dt) {
  PetscFunctionBeginUser;
  // All padded fields share one shape, so one linear index and the strides st[d] address every field.
  const PaddedField &shape = eps_p_;
  const std::ptrdiff_t st[3] = {1, shape.s[0], (std::ptrdiff_t)shape.s[0] * shape.s[1]};
  const double *E = eps_p_.a.data(), *Pp = p_p_.a.data();
  const double *U[3] = {u_p_[0].a.data(), u_p_[1].a.data(), u_p_[2].a.data()};
  const double *EF[3] = {ef_p_[0].a.data(), ef_p_[1].a.data(), ef_p_[2].a.data()};
  const double *Bf[3] = {b_p_[0].a.data(), b_p_[1].a.data(), b_p_[2].a.data()};
  const double mu = mu_, rho = rho_, inv_h[3] = {1.0 / h_[0], 1.0 / h_[1], 1.0 / h_[2]};
  // div(u) at every cell of the frame but the outermost layer (the normal stresses need it).
  double *DIV = div_p_.a.data();
  for (int k = shape.begin(2); k < shape.end(2) - 1; ++k)
    for (int j = shape.begin(1); j < shape.end(1) - 1; ++j) {
      std::ptrdiff_t q = shape.index(shape.begin(0), j, k);
      for (int i = shape.begin(0); i < shape.end(0) - 1; ++i, ++q)
        DIV[q] = (U[0][q + st[0]] - U[0][q]) * inv_h[0] + (U[1][q + st[1]] - U[1][q]) * inv_h[1] +
                 (U[2][q + st[2]] - U[2][q]) * inv_h[2];
    }

  bool bad = false;
  std::string msg;
  // u* and Bv as raw arrays: the owned faces [lo, fhi), 3 values per point (the layout create_dms checks)
  PetscScalar *us;
  const PetscScalar *bv;
  PetscCall(VecGetArray(ustar_, &us));
  PetscCall(VecGetArrayRead(Bv_, &bv));
  const std::ptrdiff_t fm[2] = {fhi_[0] - lo_[0], fhi_[1] - lo_[1]};
  for (int c = 0; c < 3; ++c) {
    const double *Uc = U[c], *EFc = EF[c];
    const std::ptrdiff_t sc = st[c];
    const int d1 = (c + 1) % 3, d2 = (c + 2) % 3;
    const double gz = c == 2 ? -g_ : 0.0;
    // Normal viscous stress eps sigma_cc at cell q, and shear eps sigma_cd on the edge of face y (lower in d).
    auto sig_nn = [&](std::ptrdiff_t q) {
      return E[q] * mu * (2.0 * (Uc[q + sc] - Uc[q]) * inv_h[c] - (2.0 / 3.0) * DIV[q]);
    };
    auto sig_cd = [&](int d, std::ptrdiff_t y) {
      const std::ptrdiff_t sd = st[d];
      double e = 0.25 * (E[y] + E[y - sc] + E[y - sd] + E[y - sc - sd]);
      return e * mu * ((Uc[y] - Uc[y - sd]) * inv_h[d] + (U[d][y] - U[d][y - sc]) * inv_h[c]);
    };
    I3 end;
    for (int d = 0; d < 3; ++d) end[d] = d == c ? fhi_[d] : std::min(fhi_[d], n_[d]);
    I3 x;
    for (x[2] = lo_[2]; x[2] < end[2]; ++x[2])
      for (x[1] = lo_[1]; x[1] < end[1]; ++x[1]) {
        std::ptrdiff_t p = shape.index(lo_[0], x[1], x[2]);
        std::ptrdiff_t o = 3 * (((std::ptrdiff_t)(x[2] - lo_[2]) * fm[1] + (x[1] - lo_[1])) * fm[0]) + c;
        for (x[0] = lo_[0]; x[0] < end[0]; ++x[0], ++p, o += 3) {
          double &out = us[o];
          const double ef = EFc[p];
          if (c < 2 && (x[c] == 0 || x[c] == n_[c])) { // side wall
            out = 0.0;
            continue;
          }
          if (c == 2 && x[2] == 0) { // inflow: eps u = U
            out = U_in_ / ef;
            continue;
          }
          const double uP = Uc[p];
          double conv = 0.0;
          if (upwind_) {
            const double Fp = 0.5 * (EFc[p] * Uc[p] + EFc[p + sc] * Uc[p + sc]) * inv_h[c]; // cell above, along c
            const double Fm = 0.5 * (EFc[p - sc] * Uc[p - sc] + EFc[p] * Uc[p]) * inv_h[c]; // cell below
            if (Fp < 0) conv -= Fp * (uP - Uc[p + sc]);
            if (Fm > 0) conv += Fm * (uP - Uc[p - sc]);
            for (int d : {d1, d2}) {
              const std::ptrdiff_t sd = st[d];
              const double *EFd = EF[d], *Ud = U[d];
              const double Fu = 0.5 * (EFd[p - sc + sd] * Ud[p - sc + sd] + EFd[p + sd] * Ud[p + sd]) * inv_h[d];
              const double Fl = 0.5 * (EFd[p - sc] * Ud[p - sc] + EFd[p] * Ud[p]) * inv_h[d];
              // On a boundary edge the neighbour value is the boundary value (mean of point and ghost).
              double nu = Uc[p + sd], nl = Uc[p - sd];
              if (x[d] + 1 >= n_[d]) nu = 0.5 * (uP + nu);
              if (x[d] - 1 < 0) nl = 0.5 * (uP + nl);
              if (Fu < 0) conv -= Fu * (uP - nu);
              if (Fl > 0) conv += Fl * (uP - nl);
            }
            conv *= rho;
          }
          double visc = (sig_nn(p) - sig_nn(p - sc)) * inv_h[c];
          visc += (sig_cd(d1, p + st[d1]) - sig_cd(d1, p)) * inv_h[d1];
          visc += (sig_cd(d2, p + st[d2]) - sig_cd(d2, p)) * inv_h[d2];
          const double gradp = (Pp[p] - Pp[p - sc]) * inv_h[c];
          const double B = Bf[c][p];
          const double m = ef * rho / dt;
          const double rhs = m * uP - conv + visc - ef * gradp + bv[o] + ef * rho * gz;
          out = implicit_ ? rhs / (m + B) : (rhs - B * uP) / m;
          if (!finite(out) && !bad)
            bad = true, msg = format_message("predicted velocity component %d = %g at face (%d,%d,%d)", c, out, x[0], x[1], x[2]);
        }
      }
  }
  PetscCall(VecRestoreArray(ustar_, &us));
  PetscCall(VecRestoreArrayRead(Bv_, &bv));
  PetscCall(collective_check(comm_, !bad, bad ? diverged(nsteps_, msg) : std::string(), PETSC_ERR_FP));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// div(eps a grad p') = div(eps u*) + d eps/dt as a flux balance per cell (times V, times flux_scale_):
//   sum_faces c_f (p'_P - p'_N) = -(sum_out eps_f u*_f A_f + V (eps^{n+1} - eps^n)/dt),  c_f = eps_f a_f A_f / h.
// Walls and the inflow carry no correction (their velocity is prescribed: Neumann for p'); the top face has
// p' = 0 half a cell above the last centre, coefficient 2 c_f on the diagonal. SPD.
PetscErrorCode GasSolver::assemble_pressure(double dt) {
  PetscFunctionBeginUser;
  PetscCall(DMGlobalToLocal(face_, ustar_, INSERT_VALUES, face_loc_));
  PetscCall(copy_face_local(face_loc_, us_p_));
  // All padded fields share one shape: one linear index and the strides st[d] address every field.
  const PaddedField &shape = eps_p_;
  const std::ptrdiff_t st[3] = {1, shape.s[0], (std::ptrdiff_t)shape.s[0] * shape.s[1]};
  const double V = h_[0] * h_[1] * h_[2];
  // Each face's coefficients once (a cell's row and its neighbour's share them): a = eps dt/(eps rho + B dt),
  // which correct() applies to the same face, and c_f = eps_f a_f A_f / h (scaled). The faces of component d
  // that the owned cells touch: [lo, hi] along d, [lo, hi) across.
  double *CF[3];
  for (int d = 0; d < 3; ++d) {
    const double *EF = ef_p_[d].a.data(), *Bd = b_p_[d].a.data();
    double *Ad = a_p_[d].a.data(), *Cd = cf_p_[d].a.data();
    CF[d] = Cd;
    I3 end = hi_;
    end[d] += 1;
    I3 x;
    for (x[2] = lo_[2]; x[2] < end[2]; ++x[2])
      for (x[1] = lo_[1]; x[1] < end[1]; ++x[1]) {
        x[0] = lo_[0];
        std::ptrdiff_t p = shape.index(x[0], x[1], x[2]);
        for (; x[0] < end[0]; ++x[0], ++p) {
          const double ef = EF[p];
          const double a = ef * dt / (ef * rho_ + (implicit_ ? Bd[p] * dt : 0.0));
          Ad[p] = a;
          Cd[p] = flux_scale_ * ef * a * (h_[0] * h_[1] * h_[2] / h_[d]) / h_[d];
        }
      }
  }
  const double *E = eps_p_.a.data();
  const double *EF[3] = {ef_p_[0].a.data(), ef_p_[1].a.data(), ef_p_[2].a.data()};
  const double *US[3] = {us_p_[0].a.data(), us_p_[1].a.data(), us_p_[2].a.data()};
  PetscScalar ***b;
  const PetscScalar ***eo;
  PetscCall(DMDAVecGetArray(cell_, rhs_, &b));
  PetscCall(DMDAVecGetArrayRead(cell_, eps_old_, &eo));
  double *r = asm_rows_.data();
  I3 q;
  for (q[2] = lo_[2]; q[2] < hi_[2]; ++q[2])
    for (q[1] = lo_[1]; q[1] < hi_[1]; ++q[1]) {
      q[0] = lo_[0];
      std::ptrdiff_t p = shape.index(q[0], q[1], q[2]);
      for (; q[0] < hi_[0]; ++q[0], ++p, r += 7) {
        // the sums in the order of the former per-row assembly
        double diag = 0.0, flux = 0.0;
        for (int d = 0; d < 3; ++d) {
          const std::ptrdiff_t up = p + st[d];
          const double A = V / h_[d];
          flux += (EF[d][up] * US[d][up] - EF[d][p] * US[d][p]) * A;
          double lower = 0.0, upper = 0.0;
          if (q[d] > 0) {
            const double cf = CF[d][p];
            diag += cf;
            lower = -cf;
          }
          if (q[d] + 1 < n_[d]) {
            const double cf = CF[d][up];
            diag += cf;
            upper = -cf;
          } else if (d == 2) {
            diag += 2.0 * CF[d][up]; // top: p' = 0 on the boundary face
          }
          r[1 + 2 * d] = lower, r[2 + 2 * d] = upper;
        }
        r[0] = diag;
        const double storage = V * (E[p] - eo[q[2]][q[1]][q[0]]) / storage_dt_;
        b[q[2]][q[1]][q[0]] = -flux_scale_ * (flux + storage);
      }
    }
  PetscCall(DMDAVecRestoreArray(cell_, rhs_, &b));
  PetscCall(DMDAVecRestoreArrayRead(cell_, eps_old_, &eo));
  PetscCall(MatSetValuesCOO(A_, asm_rows_.data(), INSERT_VALUES)); // assembles
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasSolver::correct() {
  PetscFunctionBeginUser;
  PetscCall(DMGlobalToLocal(cell_, dp_, INSERT_VALUES, cell_loc_));
  PetscCall(copy_cell_local(cell_loc_, dp_p_));
  fill_cell_ghosts(dp_p_, true);
  // Raw arrays: the owned faces [lo, fhi) with 3 values per point (create_dms checks this layout); the padded
  // fields by one linear index, as in the predictor.
  PetscScalar *u;
  const PetscScalar *us;
  PetscCall(VecGetArray(u_, &u));
  PetscCall(VecGetArrayRead(ustar_, &us));
  const PaddedField &shape = dp_p_;
  const std::ptrdiff_t st[3] = {1, shape.s[0], (std::ptrdiff_t)shape.s[0] * shape.s[1]};
  const std::ptrdiff_t fm[2] = {fhi_[0] - lo_[0], fhi_[1] - lo_[1]};
  const double *DP = dp_p_.a.data();
  for (int c = 0; c < 3; ++c) {
    const double *A = a_p_[c].a.data();
    const std::ptrdiff_t sc = st[c];
    I3 end;
    for (int d = 0; d < 3; ++d) end[d] = d == c ? fhi_[d] : std::min(fhi_[d], n_[d]);
    I3 x;
    for (x[2] = lo_[2]; x[2] < end[2]; ++x[2])
      for (x[1] = lo_[1]; x[1] < end[1]; ++x[1]) {
        std::ptrdiff_t p = shape.index(lo_[0], x[1], x[2]);
        std::ptrdiff_t o = 3 * (((std::ptrdiff_t)(x[2] - lo_[2]) * fm[1] + (x[1] - lo_[1])) * fm[0]) + c;
        for (x[0] = lo_[0]; x[0] < end[0]; ++x[0], ++p, o += 3) {
          if ((c < 2 && (x[c] == 0 || x[c] == n_[c])) || (c == 2 && x[2] == 0)) {
            u[o] = us[o]; // prescribed
            continue;
          }
          // a: assemble_pressure's, for this step's B
          u[o] = us[o] - A[p] * (DP[p] - DP[p - sc]) / h_[c];
        }
      }
  }
  PetscCall(VecRestoreArray(u_, &u));
  PetscCall(VecRestoreArrayRead(ustar_, &us));
  PetscCall(VecAXPY(p_, 1.0, dp_));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Mass residual, volume balance, velocity and pressure ranges, the non-finite guard and the run-time warnings.
PetscErrorCode GasSolver::diagnostics(double dt) {
  PetscFunctionBeginUser;
  PetscCall(DMGlobalToLocal(face_, u_, INSERT_VALUES, face_loc_));
  PetscCall(copy_face_local(face_loc_, u_p_));
  const double V = h_[0] * h_[1] * h_[2];
  double loc[6] = {0, 0, 0, 0, -1e300, 1e300}; // residual, inflow, outflow, storage, pmax, pmin
  double umax[3] = {0, 0, 0};
  bool bad = false;
  std::string msg;
  const PetscScalar ***eo, ***pp;
  PetscCall(DMDAVecGetArrayRead(cell_, eps_old_, &eo));
  PetscCall(DMDAVecGetArrayRead(cell_, p_, &pp));
  I3 q;
  for (q[2] = lo_[2]; q[2] < hi_[2]; ++q[2])
    for (q[1] = lo_[1]; q[1] < hi_[1]; ++q[1])
      for (q[0] = lo_[0]; q[0] < hi_[0]; ++q[0]) {
        double flux = 0;
        for (int d = 0; d < 3; ++d) {
          const I3 up = shift(q, d, 1);
          flux += (ef_p_[d](up) * u_p_[d](up) - ef_p_[d](q) * u_p_[d](q)) * V / h_[d];
        }
        const double storage = V * (eps_p_(q) - eo[q[2]][q[1]][q[0]]) / storage_dt_;
        loc[0] = std::max(loc[0], std::fabs(flux + storage) * flux_scale_);
        loc[3] += storage;
        const double p = pp[q[2]][q[1]][q[0]];
        loc[4] = std::max(loc[4], p), loc[5] = std::min(loc[5], p);
        if (!finite(p) && !bad) bad = true, msg = format_message("pressure %g in cell (%d,%d,%d)", p, q[0], q[1], q[2]);
      }
  PetscCall(DMDAVecRestoreArrayRead(cell_, eps_old_, &eo));
  PetscCall(DMDAVecRestoreArrayRead(cell_, p_, &pp));
  for (int c = 0; c < 3; ++c) {
    I3 end;
    for (int d = 0; d < 3; ++d) end[d] = d == c ? fhi_[d] : std::min(fhi_[d], n_[d]);
    I3 x;
    for (x[2] = lo_[2]; x[2] < end[2]; ++x[2])
      for (x[1] = lo_[1]; x[1] < end[1]; ++x[1])
        for (x[0] = lo_[0]; x[0] < end[0]; ++x[0]) {
          const double u = u_p_[c](x);
          if (!finite(u) && !bad)
            bad = true, msg = format_message("velocity component %d = %g at face (%d,%d,%d)", c, u, x[0], x[1], x[2]);
          umax[c] = std::max(umax[c], std::fabs(u));
          if (c == 2 && x[2] == 0) loc[1] += ef_p_[2](x) * u * h_[0] * h_[1];
          if (c == 2 && x[2] == n_[2]) loc[2] += ef_p_[2](x) * u * h_[0] * h_[1];
        }
  }
  PetscCall(collective_check(comm_, !bad, bad ? diverged(nsteps_, msg) : std::string(), PETSC_ERR_FP));
  double mx[3], sums[3], pr[2], ploc[2] = {loc[4], -loc[5]};
  PetscCallMPI(MPI_Allreduce(umax, mx, 3, MPI_DOUBLE, MPI_MAX, comm_));
  PetscCallMPI(MPI_Allreduce(&loc[1], sums, 3, MPI_DOUBLE, MPI_SUM, comm_));
  PetscCallMPI(MPI_Allreduce(ploc, pr, 2, MPI_DOUBLE, MPI_MAX, comm_));
  double res;
  PetscCallMPI(MPI_Allreduce(&loc[0], &res, 1, MPI_DOUBLE, MPI_MAX, comm_));
  stats_.mass_residual = res;
  stats_.max_velocity = std::max({mx[0], mx[1], mx[2]});
  stats_.dp_over_p = (pr[0] + pr[1]) / p_op_;
  balance_.inflow = sums[0], balance_.outflow = sums[1], balance_.storage = sums[2];

  if (stats_.dp_over_p > dp_warn_ && nsteps_ - last_dp_warn_ >= 1000) {
    last_dp_warn_ = nsteps_;
    PetscCall(PetscPrintf(comm_,
                          "WARNING: gas step %ld: the pressure varies by %.3g %% of gas_pressure over the domain "
                          "(> gas_dp_warn = %g %%): the constant gas density (ideal gas at gas_pressure) no longer "
                          "holds; results carry an error of that order (repeated at most every 1000 steps)\n",
                          nsteps_, 100 * stats_.dp_over_p, 100 * dp_warn_));
  }
  // Explicit convection and diffusion: positivity of the upwind update needs dt (sum |u_d|/h_d) +
  // dt 2 (4/3) nu sum 1/h_d^2 <= 1 (the 4/3 from the normal viscous stress).
  double cfl = 0, dif = 0;
  for (int d = 0; d < 3; ++d) cfl += dt * mx[d] / h_[d], dif += dt * 2.0 * (4.0 / 3.0) * (mu_ / rho_) / (h_[d] * h_[d]);
  if ((upwind_ ? cfl : 0.0) + dif > 1.0 && nsteps_ - last_cfl_warn_ >= 1000) {
    last_cfl_warn_ = nsteps_;
    PetscCall(PetscPrintf(comm_,
                          "WARNING: gas step %ld: gas_flow_step = %g s exceeds the explicit convection/diffusion limit "
                          "(Courant %.3g + diffusion number %.3g > 1); reduce gas_flow_step below %.3g s "
                          "(repeated at most every 1000 steps)\n",
                          nsteps_, dt, upwind_ ? cfl : 0.0, dif, dt / ((upwind_ ? cfl : 0.0) + dif)));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

namespace {
// The first message PETSc raises while the handler is pushed (set_up_pressure_solver).
PetscErrorCode capture_message(MPI_Comm, int, const char *, const char *, PetscErrorCode n, PetscErrorType p,
                               const char *mess, void *ctx) {
  auto *m = static_cast<std::string *>(ctx);
  if (p == PETSC_ERROR_INITIAL && m->empty()) *m = mess ? mess : "(no message)";
  return n;
}
} // namespace

// The pressure solver's first set-up, on its own: a KSP/PC combination that PETSc accepts as options but cannot
// build for this matrix (an LU solver package that does not take a parallel matrix, a factorisation that needs a
// package not built in) fails only here, deep in PCSetUp, where PETSc's traceback names neither the option nor a
// way on. The message now names the solver in use and the options that choose it. Called once, before the first
// KSPSolve, which would set it up the same way (the same operators): the solve's bits are unchanged.
PetscErrorCode GasSolver::set_up_pressure_solver() {
  PetscFunctionBeginUser;
  std::string mess;
  PetscCall(PetscPushErrorHandler(capture_message, &mess));
  const PetscErrorCode ierr = KSPSetUp(ksp_);
  PetscCall(PetscPopErrorHandler());
  if (ierr == PETSC_SUCCESS) PetscFunctionReturn(PETSC_SUCCESS);
  KSPType kt;
  PCType pt;
  PC pc;
  PetscCall(KSPGetType(ksp_, &kt));
  PetscCall(KSPGetPC(ksp_, &pc));
  PetscCall(PCGetType(pc, &pt));
  std::string chosen = std::string("-pressure_ksp_type ") + (kt ? kt : "?") + " -pressure_pc_type " + (pt ? pt : "?");
  MatSolverType st = nullptr;
  PetscBool factor = PETSC_FALSE;
  PetscCall(PetscObjectTypeCompareAny((PetscObject)pc, &factor, PCLU, PCCHOLESKY, PCILU, PCICC, ""));
  if (factor && PCFactorGetMatSolverType(pc, &st) == PETSC_SUCCESS && st)
    chosen += std::string(" -pressure_pc_factor_mat_solver_type ") + st;
  // On this rank: the others fail here too (the same options on the same kind of matrix) or, where the failure is
  // this rank's alone, run_main ends the job after its wait with this message.
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm_, &size));
  SETERRQ(PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
          "the pressure solver cannot be set up with %s on %d rank(s): PETSc says: %s. Choose another "
          "combination (the default, -pressure_ksp_type cg -pressure_pc_type gamg, works on any rank count; a direct "
          "solve in parallel needs -pressure_pc_factor_mat_solver_type mumps), or remove the -pressure_* options",
          chosen.c_str(), (int)size, mess.c_str());
}

PetscErrorCode GasSolver::step(double dt) {
  PetscFunctionBeginUser;
  PetscCheck(dt > 0 && finite(dt), comm_, PETSC_ERR_ARG_OUTOFRANGE, "gas step: flow step %g s must be positive (gas_flow_step)", dt);
  if (first_step_) PetscCall(VecCopy(eps_, eps_old_)); // no history yet: d eps/dt = 0 in the first step
  // eps_old is the porosity one step back, so the bed's rate of change is over the step taken then: the last
  // step's length, which differs from dt in the first step after a change of gas_flow_step (dividing by dt there
  // doubled the storage term when the step was halved: a pressure spike at the restart)
  storage_dt_ = last_dt_ > 0 ? last_dt_ : dt;
  if (dt != last_dt_ && last_dt_ > 0) ramp_t0_ = elapsed_time(), ramp_n0_ = nsteps_; // a new step: go on from here
  last_dt_ = dt;
  if (ramp_ > 0) // the inflow at the end of this step, on the gas clock (elapsed_time())
    U_in_ = U_target_ * std::min(1.0, (ramp_t0_ + (double)(nsteps_ + 1 - ramp_n0_) * dt) / ramp_);
  first_step_ = false;
  PetscCall(PetscLogEventBegin(ev_load, 0, 0, 0, 0));
  PetscCall(load_ghosted());
  PetscCall(check_inputs(dt));
  PetscCall(PetscLogEventEnd(ev_load, 0, 0, 0, 0));
  PetscCall(PetscLogEventBegin(ev_predict, 0, 0, 0, 0));
  PetscCall(predictor(dt));
  PetscCall(PetscLogEventEnd(ev_predict, 0, 0, 0, 0));
  PetscCall(PetscLogEventBegin(ev_assemble, 0, 0, 0, 0));
  PetscCall(assemble_pressure(dt));
  PetscCall(PetscLogEventEnd(ev_assemble, 0, 0, 0, 0));
  PetscCall(KSPSetOperators(ksp_, A_, A_));
  if (gamg_) {
    // A GAMG hierarchy carries the aggregates of the matrix it was built on. Rebuilding on a fixed step schedule
    // (and after setup/resume) keeps it fitted to the changing bed and makes a restart on a schedule step exact.
    // Between rebuilds either the whole preconditioner is kept (gas_amg_reuse: preconditioner; PCSetUp is then
    // skipped: no Galerkin products, docs/gas.md §7 has the counts) or only the aggregates.
    PC pc;
    PetscCall(KSPGetPC(ksp_, &pc));
    const bool rebuild = solves_ == 0 || nsteps_ % amg_rebuild_ == 0;
    PetscCall(PCGAMGSetReuseInterpolation(pc, rebuild ? PETSC_FALSE : PETSC_TRUE));
    if (amg_reuse_pc_) PetscCall(KSPSetReusePreconditioner(ksp_, rebuild ? PETSC_FALSE : PETSC_TRUE));
    if (rebuild) amg_rows_ = asm_rows_, amg_step_ = nsteps_;
  }
  if (solves_ == 0) PetscCall(set_up_pressure_solver());
  ++solves_;
  PetscCall(VecSet(dp_, 0.0));
  PetscLogDouble t0, t1;
  PetscCall(PetscTime(&t0));
  PetscCall(KSPSolve(ksp_, rhs_, dp_));
  PetscCall(PetscTime(&t1));
  stats_.solve_seconds = t1 - t0;
  KSPConvergedReason reason;
  PetscInt its;
  PetscCall(KSPGetConvergedReason(ksp_, &reason));
  PetscCall(KSPGetIterationNumber(ksp_, &its));
  PetscCheck(reason > 0, comm_, PETSC_ERR_NOT_CONVERGED,
             "gas step %ld: the pressure Poisson solve did not converge (%s after %d iterations). If the flow is "
             "diverging (non-finite residual), reduce gas_flow_step; otherwise pick another solver with "
             "-pressure_ksp_type / -pressure_pc_type or raise -pressure_ksp_max_it",
             nsteps_, KSPConvergedReasons[reason], (int)its);
  stats_.ksp_iterations = (int)its;
  PetscCall(PetscLogEventBegin(ev_correct, 0, 0, 0, 0));
  PetscCall(correct());
  PetscCall(PetscLogEventEnd(ev_correct, 0, 0, 0, 0));
  PetscCall(PetscLogEventBegin(ev_diag, 0, 0, 0, 0));
  PetscCall(diagnostics(dt));
  PetscCall(PetscLogEventEnd(ev_diag, 0, 0, 0, 0));
  PetscCall(VecCopy(eps_, eps_old_));
  ++nsteps_;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasSolver::resume_amg(long rebuild_step, const std::vector<double> &m) {
  PetscFunctionBeginUser;
  if (!gamg_) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCheck(m.size() == 7 * (size_t)(hi_[0] - lo_[0]) * (hi_[1] - lo_[1]) * (hi_[2] - lo_[2]), comm_, PETSC_ERR_ARG_SIZ,
             "resume_amg: %zu coefficients for this rank's cells", m.size());
  asm_rows_ = m; // rows of 7 in the pattern's order (set_matrix_pattern), as assemble_pressure writes them
  PetscCall(MatSetValuesCOO(A_, asm_rows_.data(), INSERT_VALUES));
  // build the hierarchy on that matrix and apply it once (the smoothers' lazy set-up), as the rebuild step did
  PetscCall(KSPSetOperators(ksp_, A_, A_));
  PC pc;
  PetscCall(KSPGetPC(ksp_, &pc));
  PetscCall(PCGAMGSetReuseInterpolation(pc, PETSC_FALSE));
  if (amg_reuse_pc_) PetscCall(KSPSetReusePreconditioner(ksp_, PETSC_FALSE));
  PetscCall(KSPSetUp(ksp_));
  Vec b, x;
  PetscCall(VecDuplicate(rhs_, &b));
  PetscCall(VecDuplicate(rhs_, &x));
  PetscCall(VecSet(b, 1.0));
  PetscCall(VecSet(x, 0.0));
  PetscCall(KSPSolve(ksp_, b, x));
  PetscCall(VecDestroy(&b));
  PetscCall(VecDestroy(&x));
  solves_ = 1, amg_rows_ = m, amg_step_ = rebuild_step;
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---- output and initial conditions --------------------------------------------------------------------------

PetscErrorCode GasSolver::create_cell_velocity(Vec *out) const {
  PetscFunctionBeginUser;
  PetscCall(DMCreateGlobalVector(cell3_, out));
  PetscCall(PetscObjectSetName((PetscObject)*out, "gas_velocity_cell"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasSolver::cell_centred_velocity(Vec out) {
  PetscFunctionBeginUser;
  PetscCall(DMGlobalToLocal(face_, u_, INSERT_VALUES, face_loc_));
  const PetscScalar ****u;
  PetscScalar ****o;
  PetscCall(DMDAVecGetArrayDOFRead(face_, face_loc_, &u));
  PetscCall(DMDAVecGetArrayDOF(cell3_, out, &o));
  for (int k = lo_[2]; k < hi_[2]; ++k)
    for (int j = lo_[1]; j < hi_[1]; ++j)
      for (int i = lo_[0]; i < hi_[0]; ++i) {
        o[k][j][i][0] = 0.5 * (u[k][j][i][0] + u[k][j][i + 1][0]);
        o[k][j][i][1] = 0.5 * (u[k][j][i][1] + u[k][j + 1][i][1]);
        o[k][j][i][2] = 0.5 * (u[k][j][i][2] + u[k + 1][j][i][2]);
      }
  PetscCall(DMDAVecRestoreArrayDOFRead(face_, face_loc_, &u));
  PetscCall(DMDAVecRestoreArrayDOF(cell3_, out, &o));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasSolver::set_uniform_flow() {
  PetscFunctionBeginUser;
  PetscCall(DMGlobalToLocal(cell_, eps_, INSERT_VALUES, cell_loc_));
  PetscCall(copy_cell_local(cell_loc_, eps_p_));
  fill_cell_ghosts(eps_p_, false);
  PetscCall(VecSet(u_, 0.0));
  PetscScalar ****u;
  PetscCall(DMDAVecGetArrayDOF(face_, u_, &u));
  for (int k = lo_[2]; k < fhi_[2]; ++k)
    for (int j = lo_[1]; j < std::min(fhi_[1], n_[1]); ++j)
      for (int i = lo_[0]; i < std::min(fhi_[0], n_[0]); ++i)
        u[k][j][i][2] = U_in_ / (0.5 * (eps_p_(i, j, k - 1) + eps_p_(i, j, k)));
  PetscCall(DMDAVecRestoreArrayDOF(face_, u_, &u));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::gas
