// fluidbed: CFD-DEM of dense gas-fluidized beds.   mpiexec -n 2 fluidbed -case cases/demo.yaml [-key value ...]
// The run itself is fb::run_simulation (src/run/simulation.cpp); this file only reads the command line's shape
// and leaves the error path to fb::run_main (include/fluidbed/core/cli.hpp).
#include <petscsys.h>

#include <cctype>
#include <cstring>
#include <map>
#include <string>

#include "fluidbed/core/cli.hpp"
#include "fluidbed/run/simulation.hpp"

static const char kHelp[] =
    "fluidbed: soft-sphere CFD-DEM of dense gas-fluidized beds.\n"
    "usage: mpiexec -n N fluidbed -case CASE.yaml [-key value ...]   (or: fluidbed CASE.yaml ...)\n"
    "Every case key is also an option (-dem_e_n 0.9 overrides dem: e_n: in the file). -help lists them all.\n";

namespace {

// An option's name on the command line: "-x..." where x is a letter ("-0.5" is a value).
bool is_option(const char *a) { return a[0] == '-' && std::isalpha((unsigned char)a[1]); }

// The case file (-case PATH, or a first positional argument); a second case file is refused.
PetscErrorCode command_line(MPI_Comm comm, int argc, char **argv, std::string *case_file) {
  PetscFunctionBeginUser;
  std::map<std::string, std::string> seen;
  std::string positional;
  for (int i = 1; i < argc; ++i) {
    if (!is_option(argv[i])) {
      PetscCheck(i == 1, comm, PETSC_ERR_USER_INPUT,
                 "unexpected argument '%s' (after '%s'): options are -key value pairs; a case file is given once, "
                 "as the first argument or with -case PATH",
                 argv[i], argv[i - 1]);
      PetscCheck(argv[i][0] != '\0', comm, PETSC_ERR_USER_INPUT,
                 "the first argument, the case file, is empty: give a YAML case file (fluidbed CASE.yaml, or -case "
                 "PATH)");
      positional = argv[i];
      continue;
    }
    const std::string name = argv[i];
    const bool has_value = i + 1 < argc && !is_option(argv[i + 1]); // (an empty one too: -case '')
    const std::string value = has_value ? argv[i + 1] : "";
    // (other options repeated keep PETSc's rule, the last one wins: scripts append overrides to a base scene)
    PetscCheck(name != "-case" || !seen.count(name), comm, PETSC_ERR_USER_INPUT,
               "option -case is given twice on the command line ('%s' and '%s'): one case file per run (a key of "
               "another file can be given as an option)",
               seen[name].c_str(), value.c_str());
    seen[name] = value;
    if (has_value) ++i;
  }
  if (seen.count("-case")) {
    PetscCheck(positional.empty(), comm, PETSC_ERR_USER_INPUT,
               "two case files: '%s' (first argument) and -case '%s': give one", positional.c_str(),
               seen["-case"].c_str());
    PetscCheck(!seen["-case"].empty(), comm, PETSC_ERR_USER_INPUT, "-case needs a file: -case PATH.yaml");
    *case_file = seen["-case"];
    // -case is read here, from argv, never from PETSc's database: mark it used there, or the traceback of any
    // internal error lists PETSc's "Option left: name:-case", as if the case file had been ignored
    PetscBool has;
    PetscCall(PetscOptionsHasName(nullptr, nullptr, "-case", &has));
  } else *case_file = positional;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

int main(int argc, char **argv) {
  return fb::run_main(argc, argv, "fluidbed", kHelp, [&](MPI_Comm comm) -> PetscErrorCode {
    PetscFunctionBeginUser;
    std::string case_file;
    PetscCall(command_line(comm, argc, argv, &case_file));
    PetscCall(fb::run::run_simulation(comm, case_file));
    PetscFunctionReturn(PETSC_SUCCESS);
  });
}
