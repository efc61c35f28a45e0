#pragma once
// What fluidbed-mixing computes per run besides the mixing numbers (docs/bubbles.md): bubbles in the porosity
// fields (bubbles.hpp), the spectrum of the bed pressure drop (pressure_spectrum.hpp), the paper's slice pictures
// (slice_pictures.hpp), and the glue that runs it from run_tool, writes the summaries over runs and calls the
// plotting scripts. Kept apart from mixing_analysis.cpp, which only calls these functions.
#include "fluidbed/analysis/mixing.hpp"

#include <string>
#include <vector>

namespace fb::analysis::mixing {

struct ExtraResult {
  bubbles::RunBubbles bubbles;
  spectrum::RunSpectrum spectrum;
  pictures::RunPictures pictures;
};

// The analysed period of a run: first window start .. last window end (the porosity PDF's period), within the
// run. Everything here excludes the start-up as the mixing windows do.
void analysed_period(const RunResult &run, double *t0, double *t1);
// Bubbles, pressure spectrum and picture slices of one run (after analyse_run, with its label and windows) and their CSV files.
PetscErrorCode analyse_extras(MPI_Comm comm, const Options &opt, const RunResult &run, ExtraResult *out);
// The summaries over all runs (bubbles_summary.csv, pressure_summary.csv) and, with opt.plot, the charts
// (tools/plot_bubbles.py, tools/plot_pictures.py).
PetscErrorCode finish_extras(MPI_Comm comm, const Options &opt, const std::vector<RunResult> &runs,
                             const std::vector<ExtraResult> &extras);
// Their options (-mixing_bubble*, -mixing_pressure*, -mixing_picture*) are declared with the others in
// mixing_params.hpp.

} // namespace fb::analysis::mixing
