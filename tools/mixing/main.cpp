// fluidbed-mixing: 95 % mixing times and porosity PDFs from fluidbed snapshot directories.
//   mpiexec -n 4 fluidbed-mixing -run out/1bar -run out/16bar -mixing_out mixing
// See docs/mixing.md for the method, the options and the output files.
#include "fluidbed/core/cli.hpp"
#include "fluidbed/analysis/mixing.hpp"

#include <petscsys.h>

static const char help[] =
    "fluidbed-mixing: solids mixing analysis of fluidbed runs (Godlieb, Deen & Kuipers 2007, eqs. 4-7).\n"
    "Usage: fluidbed-mixing DIR [DIR2 ...] [options]   or   fluidbed-mixing -run DIR [-run DIR2 ...] [options]\n"
    "Writes OUT/t95_summary.csv and per run OUT/<run>/{mixing_windows,mixing_M_<dir>,porosity_pdf,run_info}.csv,\n"
    "then plots them with tools/plot_mixing.py (matplotlib) when available.\n"
    "Fit solver: TAO with prefix -mixing_fit_ (default -mixing_fit_tao_type brgn).\n\n";

int main(int argc, char **argv) {
  // fb::run_main: a user error is one message and exit status 1 on every rank count (include/fluidbed/core/cli.hpp)
  return fb::run_main(argc, argv, "fluidbed-mixing", help, [&](MPI_Comm comm) -> PetscErrorCode {
    PetscFunctionBeginUser;
    fb::analysis::mixing::Options opt;
    PetscCall(fb::analysis::mixing::options_from_command_line(comm, argc, argv, &opt));
    PetscBool help_only = PETSC_FALSE;
    PetscCall(PetscOptionsHasHelp(nullptr, &help_only));
    if (!help_only) {
      std::vector<fb::analysis::mixing::RunResult> results;
      PetscCall(fb::analysis::mixing::run_tool(comm, opt, &results));
      // the fit's solver options are read at the first fit: one misspelt there did nothing, and the exit status
      // says so (the results are written, with the solver's defaults)
      PetscCall(fb::analysis::mixing::check_unused_options(comm, true));
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  });
}
