#pragma once
// The main() of fluidbed's executables: one error path for every rank count.
//
// A user error (bad input, a file that cannot be read or written, a full disk, a case larger than the memory) ends
// every rank with one message on stderr, "PROGRAM: error: ...", and exit status 1: no PETSc traceback, no
// MPI_ABORT banner (out of memory on some ranks only ends the job as below, with the message). Any other error
// (a bug, a library failure) keeps PETSc's traceback. An error found on some ranks only cannot leave the others
// hanging: the ranks agree on the outcome at the end over their own communicator, and a rank that errs waits at
// most FLUIDBED_ERROR_WAIT seconds (default 30) for the others before it aborts the job.
#include <petscsys.h>

#include <functional>
#include <string>

#include "fluidbed/core/petsc_compat.hpp"

namespace fb {

// Errors a user causes and can fix: the classes main() reports without a traceback.
bool is_user_error(PetscErrorCode code);

// PetscInitialize(help), body(PETSC_COMM_WORLD), PetscFinalize; returns main()'s exit status.
int run_main(int argc, char **argv, const char *program, const char *help,
             const std::function<PetscErrorCode(MPI_Comm)> &body);

// The message of the first user error on this rank since the last run_main() or clear (tests use it).
const std::string &first_user_error();

} // namespace fb
