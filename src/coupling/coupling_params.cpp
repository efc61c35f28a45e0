#include "fluidbed/coupling/coupling_params.hpp"

namespace fb::coupling {

void CouplingParams::declare(Params &P) {
  P.flag("gas_enabled", "Solve the gas phase and couple it to the particles (false: a granular scene, no gas work)",
         false);
  P.choice("gas_drag", "Drag closure beta(eps, Re) used by the coupling", {"koch_hill", "gidaspow", "beetstra"},
           "koch_hill");
  P.choice("coupling_mode",
           "two_way: particles and gas act on each other; one_way: the gas moves the particles but does not see "
           "them (porosity 1, no drag on the gas)",
           {"two_way", "one_way"}, std::string("two_way"));
  P.real("coupling_min_porosity", "-",
         "Guard: porosity is raised to this value where the kernel sums more solid than fits (counted, reported)",
         0.2, Range::open(0.0, 1.0));
}

PetscErrorCode CouplingParams::parse(MPI_Comm, const Params &P, CouplingParams *out) {
  PetscFunctionBeginUser;
  CouplingParams c;
  c.gas_enabled = P.get_flag("gas_enabled");
  c.mode = P.get_choice("coupling_mode") == "two_way" ? CouplingMode::TwoWay : CouplingMode::OneWay;
  c.min_porosity = P.get_real("coupling_min_porosity");
  c.drag = drag::parse_law(P.get_choice("gas_drag"));
  *out = c;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::coupling
