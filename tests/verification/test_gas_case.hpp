#pragma once
// Shared set-up of the gas verification tests: a case built from an option string (as a case file would give
// it), with its own options database alive for the solver's lifetime (PETSc reads some -pressure_* options
// lazily at the first solve).
#include <petscdmda.h>

#include <cmath>
#include <functional>
#include <memory>
#include <string>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/core/params.hpp"
#include "fluidbed/gas/gas_solver.hpp"
#include "test_util.hpp"

namespace fb::testing {

struct GasCase {
  std::unique_ptr<ScopedOptions> opts;
  Params P;
  DomainParams domain;
  gas::GasParams params;
  Grid grid;
  gas::GasSolver gas;

  PetscErrorCode make(const std::string &options, MPI_Comm comm = PETSC_COMM_WORLD) {
    PetscFunctionBeginUser;
    opts = std::make_unique<ScopedOptions>(options);
    DomainParams::declare(P);
    gas::GasParams::declare(P);
    PetscCall(P.read(comm));
    PetscCall(DomainParams::parse(comm, P, &domain));
    PetscCall(gas::GasParams::parse(comm, P, &params));
    PetscCall(grid.create(comm, domain));
    PetscCall(gas.setup(grid, params, domain.gravity));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  ~GasCase() = default;
};

// Sets a cell field from f(i, j, k) on the owned cells.
inline PetscErrorCode set_cells(DM dm, Vec v, const std::function<double(int, int, int)> &f) {
  PetscFunctionBeginUser;
  PetscScalar ***a;
  PetscInt xs, ys, zs, xm, ym, zm;
  PetscCall(DMDAGetCorners(dm, &xs, &ys, &zs, &xm, &ym, &zm));
  PetscCall(DMDAVecGetArray(dm, v, &a));
  for (PetscInt k = zs; k < zs + zm; ++k)
    for (PetscInt j = ys; j < ys + ym; ++j)
      for (PetscInt i = xs; i < xs + xm; ++i) a[k][j][i] = f((int)i, (int)j, (int)k);
  PetscCall(DMDAVecRestoreArray(dm, v, &a));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Sets a face field (dof c) from f(c, i, j, k) on the owned face points (padding included: f decides).
inline PetscErrorCode set_faces(DM face, Vec v, const std::function<double(int, int, int, int)> &f) {
  PetscFunctionBeginUser;
  PetscScalar ****a;
  PetscInt xs, ys, zs, xm, ym, zm;
  PetscCall(DMDAGetCorners(face, &xs, &ys, &zs, &xm, &ym, &zm));
  PetscCall(DMDAVecGetArrayDOF(face, v, &a));
  for (PetscInt k = zs; k < zs + zm; ++k)
    for (PetscInt j = ys; j < ys + ym; ++j)
      for (PetscInt i = xs; i < xs + xm; ++i)
        for (int c = 0; c < 3; ++c) a[k][j][i][c] = f(c, (int)i, (int)j, (int)k);
  PetscCall(DMDAVecRestoreArrayDOF(face, v, &a));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Max over the owned face points of g(c, i, j, k, value), reduced over all ranks.
inline double max_over_faces(DM face, Vec v, const std::function<double(int, int, int, int, double)> &g) {
  const PetscScalar ****a;
  PetscInt xs, ys, zs, xm, ym, zm;
  DMDAGetCorners(face, &xs, &ys, &zs, &xm, &ym, &zm);
  DMDAVecGetArrayDOFRead(face, v, &a);
  double m = -1e300;
  for (PetscInt k = zs; k < zs + zm; ++k)
    for (PetscInt j = ys; j < ys + ym; ++j)
      for (PetscInt i = xs; i < xs + xm; ++i)
        for (int c = 0; c < 3; ++c) m = std::max(m, g(c, (int)i, (int)j, (int)k, a[k][j][i][c]));
  DMDAVecRestoreArrayDOFRead(face, v, &a);
  double all;
  MPI_Allreduce(&m, &all, 1, MPI_DOUBLE, MPI_MAX, PetscObjectComm((PetscObject)v));
  return all;
}

} // namespace fb::testing
