#include "fluidbed/core/collective.hpp"

#include <algorithm>
#include <cstdarg>
#include <cstdint>
#include <cstdio>

namespace fb {

PetscErrorCode collective_check(MPI_Comm comm, bool ok, const std::string &message, PetscErrorCode code) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  // one reduction in the common case (nobody failed); the text travels only when someone did
  int mine = ok ? size : rank, first = size;
  PetscCallMPI(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm));
  if (first == size) PetscFunctionReturn(PETSC_SUCCESS);
  int len = rank == first ? (int)message.size() : 0;
  PetscCallMPI(MPI_Bcast(&len, 1, MPI_INT, first, comm));
  std::string text(len, '\0');
  if (rank == first) text = message;
  if (len) PetscCallMPI(MPI_Bcast(text.data(), len, MPI_CHAR, first, comm));
  SETERRQ(comm, code, "%s", text.c_str());
}

PetscErrorCode collective_check(MPI_Comm comm, bool ok, int64_t key, const std::string &message, PetscErrorCode code) {
  PetscFunctionBeginUser;
  // the smallest key among the failing ranks (INT64_MAX: nobody failed), then the lowest failing rank holding it
  const int64_t k = ok ? INT64_MAX : std::min<int64_t>(key, INT64_MAX - 1);
  int64_t first = INT64_MAX;
  PetscCallMPI(MPI_Allreduce(&k, &first, 1, MPI_INT64_T, MPI_MIN, comm));
  if (first == INT64_MAX) PetscFunctionReturn(PETSC_SUCCESS);
  // that rank's text to everyone, and the same error on every rank (the unkeyed check picks the lowest rank)
  PetscCall(collective_check(comm, k != first, message, code));
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::string format_message(const char *fmt, ...) {
  char buf[1024];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  return buf;
}

} // namespace fb
