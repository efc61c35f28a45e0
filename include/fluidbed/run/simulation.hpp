#pragma once
// One fluidbed run, as the executable does it: case file and options -> set-up -> time loop -> summary.
// Tests call it too (in process, with options pushed by fb::testing::ScopedOptions).
#include <petscsys.h>

#include <functional>
#include <string>

#include "fluidbed/core/petsc_compat.hpp"
#include "fluidbed/dem/dem_system.hpp"
#include "fluidbed/io/run_output.hpp"

namespace fb::run {

struct RunHooks {
  // called after every macro step (after output), e.g. by a test that raises a signal at a given step or
  // spoils a particle's state to see the guards work
  std::function<void(const io::RunClock &, dem::DemSystem &)> after_macro_step;
};

struct RunSummary {
  io::RunClock clock;       // where the run stopped
  dem::DemStats dem;             // final statistics
  double wall_seconds = 0;
  double bed_pressure_drop = 0; // [Pa], coupled runs: time average over the second half of the run
  double bed_pressure_drop_se = -1; // [Pa], its standard error from block means (run_average_block); -1: too few
  double bed_weight_per_area = 0; // (N m g - buoyancy) / A [Pa]
  double mean_floor_force = 0;    // [N], time average over the same window as bed_pressure_drop
  double mean_side_wall_z = 0;    // [N], vertical force of the side walls on the particles, same window
  std::string output_dir;
  // the rest of what the last lines print, for summary.json (run/run_summary.hpp)
  std::string case_name, case_file, summary_path;
  int ranks = 1, substeps = 1;
  bool coupled = false, finished = false; // finished: reached run_time (not stopped by a signal)
  long steps = 0;                          // DEM steps of this run (a restart's since its checkpoint)
  double t_start = 0, t_end = 0, dem_dt = 0;
  double particle_steps_per_s = 0;         // this run's, total over ranks
  double bed_weight = 0;                   // N m g [N]
  double buoyant_weight = 0;               // N m g (1 - rho_g / rho_p) [N] (coupled), N m g otherwise
  double average_start = 0, average_block = 0; // [s], the window and block length of the time averages
  long average_samples = 0, average_blocks = 0;
  double dp_over_p = 0;                    // (max p - min p) / p over the domain at the last flow step
  bool metis_map = false;
  long rebalances = 0;
  // a restart, and whether it continues its checkpoint's run bit for bit (the line "restart: ... continues bit
  // for bit"; not when a round-off key such as dem_skin or gas_amg_reuse changed, or on another rank count)
  bool restarted = false, restart_bit_for_bit = false;
};

// case_file may be empty (all keys as options). Collective over comm.
PetscErrorCode run_simulation(MPI_Comm comm, const std::string &case_file, const RunHooks *hooks = nullptr,
                              RunSummary *summary = nullptr);

} // namespace fb::run
