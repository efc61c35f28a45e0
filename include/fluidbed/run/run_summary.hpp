#pragma once
// The run's results as data: OUT/summary.json (format "fluidbed-run-summary-1"), written by rank 0 at the end of
// every run (also when it stops on a signal, with "finished": false), atomically (a temporary name, then a rename),
// so a reader never sees half a file. It holds what the run's last lines print; the tools (tools/sweep,
// tools/umf-sweep, tools/stability-chart, jobscripts/collect.py) read it instead of the log. The keys are listed
// in docs/output.md; a key is added, never renamed, within one format version.
#include <petscsys.h>

#include <string>
#include <vector>

#include "fluidbed/core/json.hpp"
#include "fluidbed/run/simulation.hpp"

namespace fb::run {

inline constexpr const char *kRunSummaryFormat = "fluidbed-run-summary-1";
inline constexpr const char *kRunSummaryFile = "summary.json";

// Wall time of one -log_view stage over the ranks [s].
struct StageTime {
  std::string name;
  double avg = 0, max = 0;
};

// The time of every stage used so far (Main Stage, DEM, Gas, Coupling, Output, ...), from PETSc's own stage log:
// the numbers -log_view prints in its "Summary of Stages" (avg over ranks) and the largest rank's. Empty when
// PETSc keeps no stage times. *total: the largest rank's sum over its stages, which is -log_view's "Time (sec)"
// up to the moment of the call (0 when empty). Collective.
PetscErrorCode log_stage_times(MPI_Comm comm, std::vector<StageTime> *stages, double *total);

// The document (pure: no I/O, no MPI). stages_total: log_stage_times' *total; log_view: the run has -log_view.
json::Value run_summary_json(const RunSummary &s, const std::vector<StageTime> &stages, double stages_total,
                             bool log_view);

// Writes DIR/summary.json from rank 0 (DIR = s.output_dir) and returns its path. Collective; a failure to write is
// an error on every rank that names the directory.
PetscErrorCode write_run_summary(MPI_Comm comm, const RunSummary &s, std::string *path);

} // namespace fb::run
