// Distributed median by (coordinate, id) and the fixed-point sums of the mixing analysis.
#include "fluidbed/analysis/mixing.hpp"

#include <algorithm>

namespace fb::analysis::mixing {

using namespace fb::io; // snapshots, h5, the id ranges

namespace {
struct Candidate {
  double x;
  int64_t id;
  int64_t weight;
};
} // namespace

PetscErrorCode median_threshold(MPI_Comm comm, int64_t n_local, const double *x, int stride, const int64_t *id,
                                std::vector<Key> *scratch, Key *threshold) {
  PetscFunctionBeginUser;
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  std::vector<Key> &a = *scratch;
  a.resize(n_local);
  for (int64_t i = 0; i < n_local; ++i) a[i] = Key{x[i * stride], id[i]};
  std::sort(a.begin(), a.end());
  int64_t n_global = 0;
  PetscCallMPI(MPI_Allreduce(&n_local, &n_global, 1, MPI_INT64_T, MPI_SUM, comm));
  PetscCheck(n_global >= 2, comm, PETSC_ERR_ARG_WRONG, "median split needs at least 2 particles, got %lld",
             (long long)n_global);
  const int64_t k = n_global / 2; // the threshold is the key with exactly k keys below it

  // Invariant: the threshold is among the active keys a[lo, hi) of some rank.
  int64_t lo = 0, hi = n_local;
  std::vector<Candidate> all(size);
  MPI_Datatype ctype;
  PetscCallMPI(MPI_Type_contiguous(sizeof(Candidate), MPI_BYTE, &ctype));
  PetscCallMPI(MPI_Type_commit(&ctype));
  for (int round = 0;; ++round) {
    PetscCheck(round < 4096, comm, PETSC_ERR_PLIB, "median split did not converge (duplicate particle ids?)");
    // Each rank proposes the middle of its active keys, weighted by how many it has.
    Candidate mine{0.0, 0, hi - lo};
    if (hi > lo) mine.x = a[lo + (hi - lo) / 2].x, mine.id = a[lo + (hi - lo) / 2].id;
    PetscCallMPI(MPI_Allgather(&mine, 1, ctype, all.data(), 1, ctype, comm));
    std::vector<Candidate> c;
    int64_t active = 0;
    for (const auto &q : all)
      if (q.weight > 0) c.push_back(q), active += q.weight;
    std::sort(c.begin(), c.end(), [](const Candidate &p, const Candidate &q) {
      return Key{p.x, p.id} < Key{q.x, q.id};
    });
    // Weighted median of the proposals: at least a quarter of the active keys lie on each side of it.
    Key pivot;
    int64_t acc = 0;
    for (const auto &q : c) {
      acc += q.weight;
      if (2 * acc >= active) {
        pivot = Key{q.x, q.id};
        break;
      }
    }
    const int64_t below_local = std::lower_bound(a.begin(), a.end(), pivot) - a.begin();
    int64_t below = 0;
    PetscCallMPI(MPI_Allreduce(&below_local, &below, 1, MPI_INT64_T, MPI_SUM, comm));
    if (below == k) {
      *threshold = pivot;
      break;
    }
    if (below < k) { // the threshold lies above the pivot: drop the pivot and everything below it
      lo = std::max(lo, below_local + ((below_local < n_local && a[below_local] == pivot) ? 1 : 0));
    } else { // above: drop the pivot and everything above it
      hi = std::min(hi, below_local);
    }
  }
  PetscCallMPI(MPI_Type_free(&ctype));
  PetscFunctionReturn(PETSC_SUCCESS);
}

FixedPoint fixed_point_for(int64_t n_global) {
  int log2n = 0;
  while (log2n < 62 && (int64_t(1) << log2n) <= n_global) ++log2n;
  // |u| <= 2 per value, N values: N * 2^(bits+1) < 2^62 keeps every partial sum inside int64.
  FixedPoint f;
  f.bits = std::clamp(60 - log2n, 16, 52);
  f.scale = std::ldexp(1.0, f.bits);
  return f;
}

} // namespace fb::analysis::mixing
