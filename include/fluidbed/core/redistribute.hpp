#pragma once
// Moving per-particle data to the "id-range owner" of each particle, and checking the id set on the way.
//
// The DEM keeps particles wherever their block lives, in any order. Output (snapshots, checkpoints) and
// analysis want them by id: rank r of P owns ids [r*N/P, (r+1)*N/P). One MPI_Alltoallv per payload moves every
// particle there; the receiver places it in slot id - begin, which both sorts by id and detects an id that
// arrives twice or never. Nothing passes through rank 0.
#include <petscsys.h>

#include "fluidbed/core/petsc_compat.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace fb {

// The ids [begin, end) that a rank owns in the id-range partition of n_global ids over `size` ranks.
struct IdRange {
  int64_t begin = 0, end = 0;
  int64_t size() const { return end - begin; }
};
IdRange id_range(int64_t n_global, int rank, int size);
// The rank owning id (0 <= id < n_global) in that partition.
int id_owner(int64_t id, int64_t n_global, int size);

// Checks that the ids held over all ranks are exactly 0 .. n_global-1, each once. On failure it stops (on every
// rank) with a message giving the totals and the first missing, duplicated and out-of-range ids. Collective;
// cost: one all-to-all of the ids. `what` prefixes the message (e.g. "snapshot output at step 1200").
PetscErrorCode check_particle_ids(MPI_Comm comm, int64_t n_global, int64_t n_local, const int64_t *id,
                                  const std::string &what = "particle id check");

// Per-particle payload in the caller's storage order: fixed-width rows of doubles, plus optional
// variable-length records (record_count[i] records of record_width doubles for particle i, flattened in
// particle order in `records`: e.g. the contact history of each particle).
struct PayloadIn {
  int64_t n_local = 0;
  const int64_t *id = nullptr;
  int width = 0; // doubles per particle (0: none)
  const double *rows = nullptr;
  int record_width = 0; // doubles per record (0: no records)
  const int64_t *record_count = nullptr;
  const double *records = nullptr;
};

// The same payload on the id-range owner, in id order: slot k holds id range.begin + k.
struct PayloadOut {
  IdRange range;
  int width = 0, record_width = 0;
  std::vector<double> rows;           // range.size() x width
  std::vector<int64_t> record_count;  // range.size()
  std::vector<int64_t> record_offset; // range.size() + 1, in records; slot k's records start at record_offset[k]
  std::vector<double> records;        // record_offset.back() x record_width
};

// Moves the payload to the id-range owners and checks the id set (as check_particle_ids). Collective.
// The output buffers are reused across calls (keep one PayloadOut per stream to avoid reallocations).
PetscErrorCode redistribute_by_id(MPI_Comm comm, int64_t n_global, const PayloadIn &in, PayloadOut *out,
                                  const std::string &what = "redistribution by id");

} // namespace fb
