#pragma once
// fluidbed-mixing's options (-mixing_*), declared and read once here like the solver's case keys (core/params.hpp:
// name, unit, help, default, range; -help lists them, a value out of range or a misspelt option is refused naming
// it and the nearest declared one) and handed to the analysis as its Options struct (mixing.hpp). The run
// directories (-run DIR, or DIRs before the first option) are not options of this kind: they repeat, and
// mixing::options_from_command_line reads them from argv.
#include <petscsys.h>

#include <string>

#include "fluidbed/analysis/mixing.hpp"
#include "fluidbed/core/params.hpp"

namespace fb::analysis {

struct MixingParams {
  // The -mixing_* options with the defaults of a default-constructed mixing::Options, and the TAO prefix
  // -mixing_fit_ passed through to the fit's solver. Every option keeps its name, default and meaning of the
  // PetscOptions* block it replaces.
  static void declare(Params &P);
  // Fills everything in *opt but opt->runs from P (after P.read()); the cross-checks a range cannot say (the
  // directions' and the picture times' lists) name the option.
  static PetscErrorCode parse(MPI_Comm comm, const Params &P, mixing::Options *opt);
};

// Where the plotting scripts are found by default: PREFIX/share/fluidbed/tools of an installed fluidbed-mixing
// (found from the executable's own path), else tools/ of the source tree it was built from.
std::string default_tools_dir();

} // namespace fb::analysis
