#include "fluidbed/core/grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace fb {

Grid::~Grid() {
  if (dm_) DMDestroy(&dm_);
}

std::array<int, 3> horizontal_first_procs(int P, std::array<int, 3> n) { return procs_with(P, n, {0, 0, 0}); }

std::array<int, 3> procs_with(int P, std::array<int, 3> n, std::array<int, 3> given) {
  std::array<int, 3> best{0, 0, 0}; // none found: create() reports it
  double best_score = 1e300;
  for (int p = 1; p <= P; ++p) {
    if (P % p) continue;
    for (int m = 1; m <= P / p; ++m) {
      if ((P / p) % m) continue;
      int q = P / p / m;
      if ((given[0] && m != given[0]) || (given[1] && q != given[1]) || (given[2] && p != given[2])) continue;
      // a split direction needs at least two cells per rank (the DMDA's stencil width is 2)
      if ((m > 1 && n[0] < 2 * m) || (q > 1 && n[1] < 2 * q) || (p > 1 && n[2] < 2 * p)) continue;
      // cut surface in cell faces, normalised; z splits weigh heavily (particle imbalance in a bed)
      double surf = (m - 1) * double(n[1]) * n[2] + (q - 1) * double(n[0]) * n[2] + (p - 1) * double(n[0]) * n[1];
      double score = (p - 1) * 1e12 + surf;
      if (score < best_score) best_score = score, best = {m, q, p};
    }
  }
  return best;
}

PetscErrorCode check_grid_indices(MPI_Comm comm, std::array<int, 3> n) {
  PetscFunctionBeginUser;
  // The largest index space the run builds from the grid is the gas velocity's: 3 components on each point of the
  // (nx+1)(ny+1)(nz+1) face grid. PETSc counts it in PetscInt; past its range DMDACreate3d stops with an
  // integer-overflow traceback that names none of the keys. (Memory runs out well before this on most machines;
  // that is not predicted here.)
  const double cells = double(n[0]) * n[1] * n[2], faces = 3.0 * (n[0] + 1.0) * (n[1] + 1.0) * (n[2] + 1.0);
  const double limit = (double)PETSC_MAX_INT;
  if (faces > limit) {
    char b[256]; // (PETSc's own %g would print whole numbers as "8000000.")
    std::snprintf(b, sizeof b, "%.4g cells (3 x (nx+1)(ny+1)(nz+1) = %.4g face unknowns; at most %.0f", cells, faces,
                  limit);
    SETERRQ(comm, PETSC_ERR_USER_INPUT,
            "the gas grid grid_nx %d x grid_ny %d x grid_nz %d = %s) is too large for PETSc's %d-bit indices: use "
            "fewer cells (grid_nx, grid_ny, grid_nz; about 7e8 cells at most), or a PETSc built with "
            "--with-64-bit-indices",
            n[0], n[1], n[2], b, (int)(8 * sizeof(PetscInt)));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

namespace {
// The process grid: -da_processors_x/y/z as given, the directions not given filled with the layout that
// horizontal_first_procs would choose among those that fit the given ones. PETSc's own DMSetFromOptions would
// instead override only the directions given on top of the layout passed to DMDACreate3d, and DMSetUp then stops
// with "m 2 * n 2 * p 1 != size 2" whenever the product no longer matches the ranks.
PetscErrorCode process_grid(MPI_Comm comm, int size, std::array<int, 3> n, std::array<int, 3> *pg) {
  PetscFunctionBeginUser;
  const char *opt[3] = {"-da_processors_x", "-da_processors_y", "-da_processors_z"};
  const char *key[3] = {"grid_nx", "grid_ny", "grid_nz"};
  std::array<int, 3> given{0, 0, 0};
  std::string stated; // "-da_processors_x 3 x -da_processors_y (not given) x ...", for the messages
  bool any = false;
  long product = 1;
  for (int d = 0; d < 3; ++d) {
    PetscInt v = 0;
    PetscBool set = PETSC_FALSE;
    PetscCall(PetscOptionsGetInt(nullptr, nullptr, opt[d], &v, &set));
    if (set) {
      PetscCheck(v >= 1, comm, PETSC_ERR_USER_INPUT,
                 "%s %d: a process count is a whole number of at least 1 (the ranks along that direction)", opt[d],
                 (int)v);
      PetscCheck(v == 1 || n[d] >= 2 * v, comm, PETSC_ERR_USER_INPUT,
                 "%s %d splits the %d cells of %s into columns of fewer than two cells: a rank needs at least two "
                 "cells in each direction that is split, so at most %d here (or raise %s)",
                 opt[d], (int)v, n[d], key[d], std::max(1, n[d] / 2), key[d]);
      given[d] = (int)v, any = true, product *= v;
    }
    stated += std::string(d ? " x " : "") + opt[d] + " " + (set ? std::to_string(v) : std::string("(not given)"));
  }
  if (!any) {
    *pg = horizontal_first_procs(size, n);
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  const bool all = given[0] && given[1] && given[2];
  if (all) stated += " = " + std::to_string(product);
  const std::string why = all ? "" : "; the directions not given take the ranks the given ones leave, and " +
                                         std::to_string(product) + " does not divide " + std::to_string(size);
  PetscCheck(all ? product == size : size % product == 0, comm, PETSC_ERR_USER_INPUT,
             "%s: the product must equal the %d ranks (mpiexec -n %d)%s", stated.c_str(), size, size, why.c_str());
  *pg = procs_with(size, n, given);
  PetscCheck((*pg)[0] > 0, comm, PETSC_ERR_USER_INPUT,
             "%s: the directions not given cannot take the remaining %d ranks on the %d x %d x %d gas grid (a rank "
             "needs at least two cells in each direction that is split): give all three counts, or use fewer ranks",
             stated.c_str(), size / (int)product, n[0], n[1], n[2]);
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

PetscErrorCode Grid::create(MPI_Comm comm, const DomainParams &D) {
  PetscFunctionBeginUser;
  Box b;
  b.hi = D.length;
  PetscCall(create(comm, b, D.cells));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Grid::create(MPI_Comm comm, const Box &box, std::array<int, 3> cells) {
  PetscFunctionBeginUser;
  comm_ = comm;
  box_ = box;
  n = cells;
  for (int d = 0; d < 3; ++d) h[d] = box.length(d) / n[d];
  PetscCall(check_grid_indices(comm, n));
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  std::array<int, 3> pg{0, 0, 0};
  PetscCall(process_grid(comm, size, n, &pg));
  const bool fits = pg[0] * pg[1] * pg[2] == size && (pg[0] == 1 || n[0] >= 2 * pg[0]) &&
                    (pg[1] == 1 || n[1] >= 2 * pg[1]) && (pg[2] == 1 || n[2] >= 2 * pg[2]);
  PetscCheck(fits, comm, PETSC_ERR_USER_INPUT,
             "%d ranks cannot be laid out on the %d x %d x %d gas grid (a rank needs at least two cells in each "
             "direction that is split): use fewer ranks or more cells (grid_nx, grid_ny, grid_nz)",
             size, n[0], n[1], n[2]);
  if (dm_) PetscCall(DMDestroy(&dm_));
  PetscCall(DMDACreate3d(comm, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DMDA_STENCIL_BOX, n[0], n[1],
                         n[2], pg[0], pg[1], pg[2], 1, 2, nullptr, nullptr, nullptr, &dm_));
  PetscCall(DMSetFromOptions(dm_)); // (-da_processors_x/y/z read again: the values process_grid kept)
  {
    // DMSetFromOptions also reads -da_grid_x/y/z, -da_refine and -da_overlap*, which would change this DMDA under
    // a grid (n, h, ranges, the gas's face DMDAs) that keeps grid_nx/ny/nz cells: the gas set-up then stopped with
    // "Ownership ranges sum to 21 but global dimension is 9"
    PetscInt M, N, Pz, ol[3];
    PetscCall(DMDAGetInfo(dm_, nullptr, &M, &N, &Pz, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr,
                          nullptr, nullptr));
    PetscCall(DMDAGetOverlap(dm_, &ol[0], &ol[1], &ol[2]));
    const bool overlap = ol[0] || ol[1] || ol[2];
    PetscCheck(M == n[0] && N == n[1] && Pz == n[2] && !overlap, comm, PETSC_ERR_USER_INPUT,
               "PETSc's -da_* options changed the gas grid's DMDA (to %d x %d x %d cells%s; grid_nx, grid_ny, grid_nz "
               "give %d x %d x %d): set the grid with grid_nx/ny/nz and remove -da_grid_x/y/z, -da_refine and "
               "-da_overlap* (of PETSc's -da_* options only -da_processors_x/y/z apply to it)",
               (int)M, (int)N, (int)Pz, overlap ? ", with an overlap" : "", n[0], n[1], n[2]);
  }
  PetscCall(DMSetUp(dm_));
  PetscCall(DMDASetUniformCoordinates(dm_, box.lo[0] + 0.5 * h[0], box.hi[0] - 0.5 * h[0], box.lo[1] + 0.5 * h[1],
                                      box.hi[1] - 0.5 * h[1], box.lo[2] + 0.5 * h[2], box.hi[2] - 0.5 * h[2]));
  PetscInt m, nn, p;
  PetscCall(DMDAGetInfo(dm_, nullptr, nullptr, nullptr, nullptr, &m, &nn, &p, nullptr, nullptr, nullptr, nullptr,
                        nullptr, nullptr));
  procs = {(int)m, (int)nn, (int)p};
  const PetscInt *lx, *ly, *lz;
  PetscCall(DMDAGetOwnershipRanges(dm_, &lx, &ly, &lz));
  const PetscInt *l[3] = {lx, ly, lz};
  for (int d = 0; d < 3; ++d) {
    ranges[d].assign(procs[d] + 1, 0);
    for (int q = 0; q < procs[d]; ++q) ranges[d][q + 1] = ranges[d][q] + (int)l[d][q];
  }
  PetscInt xs, ys, zs, xm, ym, zm;
  PetscCall(DMDAGetCorners(dm_, &xs, &ys, &zs, &xm, &ym, &zm));
  lo = {(int)xs, (int)ys, (int)zs};
  hi = {(int)(xs + xm), (int)(ys + ym), (int)(zs + zm)};
  PetscFunctionReturn(PETSC_SUCCESS);
}

int Grid::owner_of_cell(int i, int j, int k) const {
  auto col = [&](int d, int c) {
    const auto &r = ranges[d];
    return int(std::upper_bound(r.begin(), r.end(), c) - r.begin()) - 1;
  };
  return col(0, i) + procs[0] * (col(1, j) + procs[1] * col(2, k));
}

int Grid::cell_index(int d, double x) const {
  int c = (int)std::floor((x - box_.lo[d]) / h[d]);
  return std::clamp(c, 0, n[d] - 1);
}

} // namespace fb
