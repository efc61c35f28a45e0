#include "fluidbed/core/collective.hpp"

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

} // namespace fb
