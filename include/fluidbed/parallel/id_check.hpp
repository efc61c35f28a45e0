#pragma once
// Global particle count and id-set check: every id 0..N-1 must be owned by exactly one rank. Distributed: each
// rank checks an id range, so nothing is gathered on one rank. A lost or duplicated particle stops the run.
#include <petscsys.h>

#include <cstdint>

#include "fluidbed/core/petsc_compat.hpp"

namespace fb {

PetscErrorCode check_particle_ids(MPI_Comm comm, int64_t n_global, int64_t n_local, const int64_t *id,
                                  const char *when);

} // namespace fb
