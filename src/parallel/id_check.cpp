#include "fluidbed/parallel/id_check.hpp"

#include <vector>

namespace fb {

PetscErrorCode check_particle_ids(MPI_Comm comm, int64_t n_global, int64_t n_local, const int64_t *id,
                                  const char *when) {
  PetscFunctionBeginUser;
  PetscMPIInt size, rank;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  int64_t total = 0;
  PetscCallMPI(MPI_Allreduce(&n_local, &total, 1, MPI_INT64_T, MPI_SUM, comm));
  auto range_owner = [&](int64_t i) { return (int)((__int128)i * size / (n_global > 0 ? n_global : 1)); };
  std::vector<int> scount(size, 0), rcount(size), sd(size), rd(size);
  int64_t invalid = INT64_MAX; // an id outside 0..N-1
  for (int64_t i = 0; i < n_local; ++i) {
    if (id[i] < 0 || id[i] >= n_global) {
      invalid = id[i];
      continue;
    }
    ++scount[range_owner(id[i])];
  }
  PetscCallMPI(MPI_Alltoall(scount.data(), 1, MPI_INT, rcount.data(), 1, MPI_INT, comm));
  int s = 0, r = 0;
  for (int q = 0; q < size; ++q) sd[q] = s, s += scount[q], rd[q] = r, r += rcount[q];
  std::vector<int64_t> sbuf(s), rbuf(r);
  std::vector<int> at(sd);
  for (int64_t i = 0; i < n_local; ++i)
    if (id[i] >= 0 && id[i] < n_global) sbuf[at[range_owner(id[i])]++] = id[i];
  PetscCallMPI(MPI_Alltoallv(sbuf.data(), scount.data(), sd.data(), MPI_INT64_T, rbuf.data(), rcount.data(), rd.data(),
                             MPI_INT64_T, comm));
  // ids i with floor(i size / N) == rank: [ceil(rank N / size), ceil((rank + 1) N / size))
  const int64_t first = (int64_t)(((__int128)n_global * rank + size - 1) / size);
  const int64_t last = (int64_t)(((__int128)n_global * (rank + 1) + size - 1) / size);
  std::vector<uint8_t> seen(last - first, 0);
  int64_t dup = -1, missing = -1;
  for (int64_t v : rbuf)
    if (seen[v - first]++ && dup < 0) dup = v;
  for (int64_t i = first; i < last; ++i)
    if (!seen[i - first] && missing < 0) missing = i;
  int64_t local[3] = {dup >= 0 ? dup : INT64_MAX, missing >= 0 ? missing : INT64_MAX, invalid};
  int64_t glob[3];
  PetscCallMPI(MPI_Allreduce(local, glob, 3, MPI_INT64_T, MPI_MIN, comm));
  PetscCheck(total == n_global && glob[0] == INT64_MAX && glob[1] == INT64_MAX && glob[2] == INT64_MAX, comm,
             PETSC_ERR_PLIB,
             "particle bookkeeping failed %s: %lld particles are owned, %lld expected; first duplicated id %lld, first "
             "missing id %lld, invalid id %lld (-1 means none). This is a bug in the exchange layer; rerun with the same "
             "ranks and options and report it.",
             when, (long long)total, (long long)n_global, (long long)(glob[0] == INT64_MAX ? -1 : glob[0]),
             (long long)(glob[1] == INT64_MAX ? -1 : glob[1]), (long long)(glob[2] == INT64_MAX ? -1 : glob[2]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb
