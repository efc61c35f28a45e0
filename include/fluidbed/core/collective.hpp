#pragma once
// Errors found on some ranks only, raised on all of them: every module that checks rank-local data (a field
// value, a file a rank opened, a row it read) agrees through this one call, so that every rank reaches the same
// return with the same message and a run never hangs in a collective that a failing rank skipped.
#include <petscsys.h>

#include <cstdint>
#include <string>

#include "fluidbed/core/petsc_compat.hpp"

namespace fb {

// Collective over comm. When ok is false on any rank, raises `code` on every rank with the message of the
// lowest failing rank (so the text is the same wherever it is read); otherwise returns PETSC_SUCCESS. Only the
// failing ranks' messages matter: the others may pass "".
PetscErrorCode collective_check(MPI_Comm comm, bool ok, const std::string &message, PetscErrorCode code);
// The same, where "first" means something other than the lowest rank: of the failing ranks, the one with the
// smallest key (the first bad file, row or particle it found; ties to the lower rank) gives the message.
PetscErrorCode collective_check(MPI_Comm comm, bool ok, int64_t key, const std::string &message, PetscErrorCode code);

// printf into a string, for the messages above (the failing rank formats its own: values only it knows). Longer
// than 1023 characters is cut.
std::string format_message(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

} // namespace fb
