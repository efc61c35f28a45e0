#pragma once
// One fluidbed run, as the executable does it: case file and options -> set-up -> time loop -> summary.
// Tests call it too (in process, with options pushed by fb::testing::ScopedOptions).
#include <petscsys.h>

#include <functional>
#include <string>

#include "fluidbed/core/petsc_compat.hpp"
#include "fluidbed/dem/dem_system.hpp"
#include "fluidbed/io/run_output.hpp"

namespace fb {

struct RunHooks {
  // called after every macro step (after output), e.g. by a test that raises a signal at a given step or
  // spoils a particle's state to see the guards work
  std::function<void(const io::RunClock &, DemSystem &)> after_macro_step;
};

struct RunSummary {
  io::RunClock clock;       // where the run stopped
  DemStats dem;             // final statistics
  double wall_seconds = 0;
  double bed_pressure_drop = 0; // [Pa], coupled runs: time average over the second half of the run
  double bed_pressure_drop_se = -1; // [Pa], its standard error from block means (run_average_block); -1: too few
  double bed_weight_per_area = 0; // (N m g - buoyancy) / A [Pa]
  double mean_floor_force = 0;    // [N], time average over the same window as bed_pressure_drop
  double mean_side_wall_z = 0;    // [N], vertical force of the side walls on the particles, same window
  std::string output_dir;
};

// case_file may be empty (all keys as options). Collective over comm.
PetscErrorCode run_simulation(MPI_Comm comm, const std::string &case_file, const RunHooks *hooks = nullptr,
                              RunSummary *summary = nullptr);

} // namespace fb
