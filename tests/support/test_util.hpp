#pragma once
// Helpers shared by the GoogleTest suites. Every test binary runs under mpiexec (1..4 ranks); a test must
// reach the same collective calls on every rank, so assertions on rank-local values go through all_ranks().
#include <gtest/gtest.h>
#include <petscsys.h>

#include <cstdarg>
#include <cstdio>
#include <functional>
#include <string>

namespace fb::testing {

// The tests' colliding bed: 1500 particles inserted below 6 mm in a 10 mm box (16 list bins a side) with random
// velocities of 0.3 m/s, falling and colliding, with friction, walls, and many list rebuilds and migrations.
inline const std::string kCollidingBed = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 "
                                         "-grid_nz 8 -bed_count 1500 -bed_zmax 0.006 -bed_seed 3 -bed_velocity_rms 0.3 ";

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

// An executable run as a user runs it: "mpiexec -n np ARGS" through run_shell in dir, with `env` ("NAME=value
// ...") added to its environment; timeout_s > 0 ends it after that many seconds (status 124, as timeout(1)).
struct Outcome {
  int status = -1;
  std::string text; // stdout and stderr
};
Outcome run_mpiexec(const std::string &args, int np, const std::string &dir = "", int timeout_s = 0,
                    const std::string &env = "");
// The one input-error path (fb::run_main): exit status 1, a single "PROGRAM: error: " line that mentions `what`,
// no PETSc traceback, no MPI_ABORT banner, no uncaught exception.
void expect_clean_error(const Outcome &o, const std::string &program, const std::string &what);

// What PetscPrintf prints (rank 0's lines) while the object lives, in text(); echo: printed as well.
class Capture {
public:
  explicit Capture(bool echo = false);
  ~Capture();
  Capture(const Capture &) = delete;
  Capture &operator=(const Capture &) = delete;
  static std::string &text();

private:
  static PetscErrorCode print(FILE *fd, const char *fmt, va_list ap);
  PetscErrorCode (*old_)(FILE *, const char[], va_list);
  bool old_echo_;
};

} // namespace fb::testing
