#pragma once
// Helpers shared by the GoogleTest suites. Every test binary runs under mpiexec (1..4 ranks); a test must
// reach the same collective calls on every rank, so assertions on rank-local values go through all_ranks().
#include <gtest/gtest.h>
#include <petscsys.h>

#include <functional>
#include <string>

namespace fb::testing {

// A fresh PETSc options database for the lifetime of the object, filled from a string such as
// "-dem_diameter 5e-4 -bed_count 100"; the previous database is restored on destruction.
class ScopedOptions {
public:
  explicit ScopedOptions(const std::string &opts = "");
  ~ScopedOptions();
  ScopedOptions(const ScopedOptions &) = delete;
  ScopedOptions &operator=(const ScopedOptions &) = delete;

private:
  PetscOptions opts_ = nullptr;
};

// True on every rank iff cond is true on every rank (a collective).
bool all_ranks(bool cond, MPI_Comm comm = PETSC_COMM_WORLD);
int comm_size(MPI_Comm comm = PETSC_COMM_WORLD);
int comm_rank(MPI_Comm comm = PETSC_COMM_WORLD);

// Path of a file in the source tree (cases/, tests/data/...), independent of the working directory.
std::string source_path(const std::string &relative);

// Runs fn() and returns the PETSc error code it produced with PETSc's error printing silenced; used by the
// bad-input tests, which expect an error and check its message with last_error_message().
PetscErrorCode expect_petsc_error(const std::function<PetscErrorCode()> &fn);
const std::string &last_error_message();

// Runs a shell command with a clean environment (no MPI variables of this test's own launch: PATH, HOME and
// Open MPI's root and shared-memory settings only), in directory dir when given; returns the exit status (-1
// when it did not exit) and puts stdout and stderr in *out.
int run_shell(const std::string &cmd, std::string *out, const std::string &dir = "");

} // namespace fb::testing
