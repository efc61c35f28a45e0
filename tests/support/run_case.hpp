#pragma once
// Runs fluidbed in process (fb::run_simulation) with a fresh options database, for end-to-end tests.
#include <string>

#include "fluidbed/run/simulation.hpp"
#include "test_util.hpp"

namespace fb::testing {

// options: "-key value ..." (a case file may be given with -case PATH). Returns the run's error code.
inline PetscErrorCode run_case(const std::string &options, run::RunSummary *summary = nullptr,
                               const run::RunHooks *hooks = nullptr, MPI_Comm comm = PETSC_COMM_WORLD,
                               const std::string &case_file = "") {
  ScopedOptions opts(options + " -run_progress_interval 0");
  return run::run_simulation(comm, case_file, hooks, summary);
}

// A directory unique to this test binary and rank count under the build tree's test scratch space.
std::string scratch_dir(const std::string &name);

} // namespace fb::testing
