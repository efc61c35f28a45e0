// fluidbed: CFD-DEM of dense gas-fluidized beds.   mpiexec -n 2 fluidbed -case cases/demo.yaml [-key value ...]
// The run itself is fb::run_simulation (src/run/simulation.cpp); this file only starts PETSc and reports errors.
#include <petscsys.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "fluidbed/run/simulation.hpp"

static const char kHelp[] =
    "fluidbed: soft-sphere CFD-DEM of dense gas-fluidized beds.\n"
    "usage: mpiexec -n N fluidbed -case CASE.yaml [-key value ...]   (or: fluidbed CASE.yaml ...)\n"
    "Every case key is also an option (-dem_e_n 0.9 overrides dem: e_n: in the file). -help lists them all.\n";

namespace {

// User-input errors (a bad key, a value out of range) are collective and final: one clean line on rank 0
// instead of PETSc's traceback. Everything else keeps PETSc's full report.
PetscErrorCode input_error_handler(MPI_Comm comm, int line, const char *fun, const char *file, PetscErrorCode n,
                                   PetscErrorType p, const char *mess, void *ctx) {
  if (n == PETSC_ERR_USER_INPUT || n == PETSC_ERR_FILE_OPEN || n == PETSC_ERR_FILE_UNEXPECTED) {
    if (p == PETSC_ERROR_INITIAL) {
      int rank = 0;
      MPI_Comm_rank(comm, &rank);
      if (rank == 0) std::fprintf(stderr, "fluidbed: error: %s\n", mess ? mess : "(no message)");
    }
    return n;
  }
  return PetscTraceBackErrorHandler(comm, line, fun, file, n, p, mess, ctx);
}

std::string case_file_from_args(int argc, char **argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "-case") == 0 && i + 1 < argc) return argv[i + 1];
  if (argc > 1 && argv[1][0] != '-') return argv[1]; // positional
  return "";
}

} // namespace

int main(int argc, char **argv) {
  PetscCall(PetscInitialize(&argc, &argv, nullptr, kHelp));
  PetscCall(PetscPushErrorHandler(input_error_handler, nullptr));
  PetscErrorCode ierr = fb::run_simulation(PETSC_COMM_WORLD, case_file_from_args(argc, argv));
  if (ierr == PETSC_ERR_USER_INPUT || ierr == PETSC_ERR_FILE_OPEN || ierr == PETSC_ERR_FILE_UNEXPECTED) {
    PetscFinalize(); // input errors are found on every rank alike: a clean collective exit
    return 1;
  }
  if (ierr) PETSCABORT(PETSC_COMM_WORLD, ierr); // anything else may have hit some ranks only
  PetscCall(PetscFinalize());
  return 0;
}
