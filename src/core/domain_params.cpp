#include "fluidbed/core/domain_params.hpp"

namespace fb {

void DomainParams::declare(Params &P) {
  P.real("domain_lx", "m", "Box width (x)", 0.025, Range::positive());
  P.real("domain_ly", "m", "Box depth (y)", 0.025, Range::positive());
  P.real("domain_lz", "m", "Box height (z, gravity along -z)", 0.1, Range::positive());
  P.real("domain_gravity", "m/s^2", "Gravitational acceleration, along -z, on particles and gas", 9.81,
         Range::nonnegative());
  P.integer("grid_nx", "-", "Gas cells in x (also the particle ownership blocks)", 20, Range::at_least(1));
  P.integer("grid_ny", "-", "Gas cells in y", 20, Range::at_least(1));
  P.integer("grid_nz", "-", "Gas cells in z", 80, Range::at_least(1));
}

PetscErrorCode DomainParams::parse(MPI_Comm, const Params &P, DomainParams *out) {
  PetscFunctionBeginUser;
  DomainParams d;
  d.length = {P.get_real("domain_lx"), P.get_real("domain_ly"), P.get_real("domain_lz")};
  d.gravity = P.get_real("domain_gravity");
  d.cells = {(int)P.get_int("grid_nx"), (int)P.get_int("grid_ny"), (int)P.get_int("grid_nz")};
  *out = d;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb
