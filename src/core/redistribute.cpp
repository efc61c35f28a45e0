#include "fluidbed/core/redistribute.hpp"

#include "fluidbed/core/collective.hpp"

#include <algorithm>
#include <climits>
#include <cstring>

namespace fb {

IdRange id_range(int64_t n_global, int rank, int size) {
  // 128-bit products: rank * n_global overflows int64 only for absurd sizes, but costs nothing to avoid.
  IdRange r;
  r.begin = (int64_t)((__int128)rank * n_global / size);
  r.end = (int64_t)((__int128)(rank + 1) * n_global / size);
  return r;
}

int id_owner(int64_t id, int64_t n_global, int size) {
  int r = (int)((__int128)id * size / n_global); // never above the owner; at most a few below it
  while (r + 1 < size && id_range(n_global, r + 1, size).begin <= id) ++r;
  while (r > 0 && id_range(n_global, r, size).begin > id) --r;
  return r;
}

namespace {

constexpr int64_t kNone = INT64_MAX;

// MPI counts are int: a message larger than that is split by using more ranks, which is what the message says.
PetscErrorCode fits_int(MPI_Comm comm, const std::vector<int64_t> &v, const char *what) {
  PetscFunctionBeginUser;
  int64_t total = 0;
  for (auto c : v) total += c;
  PetscCall(collective_check(comm, total <= INT_MAX,
                             std::string("redistribution by id: one rank would exchange more than 2^31 ") + what +
                                 " in one MPI_Alltoallv; run with more ranks",
                             PETSC_ERR_SUP));
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::vector<int> to_int(const std::vector<int64_t> &v) { return std::vector<int>(v.begin(), v.end()); }

std::vector<int> displacements(const std::vector<int> &c) {
  std::vector<int> d(c.size() + 1, 0);
  for (size_t i = 0; i < c.size(); ++i) d[i + 1] = d[i] + c[i];
  return d;
}

// Core of both public entry points: moves ids (and the payload when present) to the id-range owners and
// reports the id-set check. With rows == nullptr and record_width == 0 only ids travel.
PetscErrorCode exchange(MPI_Comm comm, int64_t n_global, const PayloadIn &in, PayloadOut *out,
                        const std::string &what) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  const bool bad_args = in.n_local < 0 || n_global < 0 || (in.n_local > 0 && !in.id) ||
                        (in.width > 0 && in.n_local > 0 && !in.rows) ||
                        (in.record_width > 0 && in.n_local > 0 && !in.record_count);
  PetscCall(collective_check(
      comm, !bad_args,
      what + ": invalid particle view (negative count, or a null id/row/record pointer with particles present)",
      PETSC_ERR_ARG_NULL));
  int64_t nmin = 0, nmax = 0;
  PetscCallMPI(MPI_Allreduce(&n_global, &nmin, 1, MPI_INT64_T, MPI_MIN, comm));
  PetscCallMPI(MPI_Allreduce(&n_global, &nmax, 1, MPI_INT64_T, MPI_MAX, comm));
  PetscCheck(nmin == nmax, comm, PETSC_ERR_ARG_WRONG, "%s: ranks disagree on the global particle count (%lld .. %lld)",
             what.c_str(), (long long)nmin, (long long)nmax);
  const int w = in.width, rw = in.record_width;
  int widths[2] = {w, rw}, wmax[2], wmin[2];
  PetscCallMPI(MPI_Allreduce(widths, wmax, 2, MPI_INT, MPI_MAX, comm));
  PetscCallMPI(MPI_Allreduce(widths, wmin, 2, MPI_INT, MPI_MIN, comm));
  PetscCheck(wmax[0] == wmin[0] && wmax[1] == wmin[1], comm, PETSC_ERR_ARG_WRONG,
             "%s: ranks disagree on the payload width (%d..%d doubles) or record width (%d..%d)", what.c_str(),
             wmin[0], wmax[0], wmin[1], wmax[1]);

  // Destination of each particle; out-of-range ids stay home and are reported below.
  const int64_t n = in.n_local;
  std::vector<int> dest(n);
  std::vector<int64_t> scount(size, 0);
  int64_t bad_id = kNone, n_bad = 0;
  for (int64_t i = 0; i < n; ++i) {
    int64_t id = in.id[i];
    if (id < 0 || id >= n_global) {
      dest[i] = -1;
      if (n_bad++ == 0) bad_id = id;
      continue;
    }
    dest[i] = id_owner(id, n_global, size);
    ++scount[dest[i]];
  }
  PetscCall(fits_int(comm, scount, "particles"));

  // Counting sort by destination (stable, so the exchange is deterministic).
  std::vector<int> sc = to_int(scount), sd = displacements(sc);
  std::vector<int64_t> order(sd[size]);
  {
    std::vector<int> pos(sd.begin(), sd.end() - 1);
    for (int64_t i = 0; i < n; ++i)
      if (dest[i] >= 0) order[pos[dest[i]]++] = i;
  }
  std::vector<int> rc(size);
  PetscCallMPI(MPI_Alltoall(sc.data(), 1, MPI_INT, rc.data(), 1, MPI_INT, comm));
  std::vector<int64_t> rc64(rc.begin(), rc.end());
  PetscCall(fits_int(comm, rc64, "particles"));
  std::vector<int> rd = displacements(rc);
  const int64_t n_recv = rd[size];

  std::vector<int64_t> sbuf_id(order.size()), rbuf_id(n_recv);
  for (size_t k = 0; k < order.size(); ++k) sbuf_id[k] = in.id[order[k]];
  PetscCallMPI(MPI_Alltoallv(sbuf_id.data(), sc.data(), sd.data(), MPI_INT64_T, rbuf_id.data(), rc.data(),
                             rd.data(), MPI_INT64_T, comm));

  const IdRange range = id_range(n_global, rank, size);
  out->range = range;
  out->width = w;
  out->record_width = rw;
  const int64_t n_own = range.size();

  // Place ids (and check): slot = id - begin. seen[] counts arrivals per slot.
  std::vector<int> seen(n_own, 0);
  for (int64_t j = 0; j < n_recv; ++j) ++seen[rbuf_id[j] - range.begin];

  if (w > 0) {
    MPI_Datatype row;
    PetscCallMPI(MPI_Type_contiguous(w, MPI_DOUBLE, &row));
    PetscCallMPI(MPI_Type_commit(&row));
    std::vector<double> sbuf((size_t)order.size() * w), rbuf((size_t)n_recv * w);
    for (size_t k = 0; k < order.size(); ++k)
      std::memcpy(&sbuf[k * w], in.rows + (size_t)order[k] * w, sizeof(double) * w);
    PetscCallMPI(
        MPI_Alltoallv(sbuf.data(), sc.data(), sd.data(), row, rbuf.data(), rc.data(), rd.data(), row, comm));
    PetscCallMPI(MPI_Type_free(&row));
    out->rows.assign((size_t)n_own * w, 0.0);
    for (int64_t j = 0; j < n_recv; ++j)
      std::memcpy(&out->rows[(size_t)(rbuf_id[j] - range.begin) * w], &rbuf[(size_t)j * w], sizeof(double) * w);
  } else {
    out->rows.clear();
  }

  if (rw > 0) {
    // Counts first (one per particle), then the flattened records, sent in the same particle order.
    std::vector<int64_t> in_off(n + 1, 0);
    for (int64_t i = 0; i < n; ++i) in_off[i + 1] = in_off[i] + in.record_count[i];
    std::vector<int64_t> sbuf_c(order.size()), rbuf_c(n_recv), srec(size, 0);
    for (int p = 0; p < size; ++p)
      for (int k = sd[p]; k < sd[p + 1]; ++k) sbuf_c[k] = in.record_count[order[k]], srec[p] += sbuf_c[k];
    PetscCallMPI(MPI_Alltoallv(sbuf_c.data(), sc.data(), sd.data(), MPI_INT64_T, rbuf_c.data(), rc.data(),
                               rd.data(), MPI_INT64_T, comm));
    PetscCall(fits_int(comm, srec, "records"));
    std::vector<int> src = to_int(srec), srd = displacements(src), rrc(size);
    PetscCallMPI(MPI_Alltoall(src.data(), 1, MPI_INT, rrc.data(), 1, MPI_INT, comm));
    std::vector<int64_t> rrc64(rrc.begin(), rrc.end());
    PetscCall(fits_int(comm, rrc64, "records"));
    std::vector<int> rrd = displacements(rrc);
    MPI_Datatype rec;
    PetscCallMPI(MPI_Type_contiguous(rw, MPI_DOUBLE, &rec));
    PetscCallMPI(MPI_Type_commit(&rec));
    std::vector<double> sbuf((size_t)srd[size] * rw), rbuf((size_t)rrd[size] * rw);
    size_t at = 0;
    for (size_t k = 0; k < order.size(); ++k) {
      const int64_t i = order[k], c = in.record_count[i];
      if (c) std::memcpy(&sbuf[at], in.records + (size_t)in_off[i] * rw, sizeof(double) * c * rw);
      at += (size_t)c * rw;
    }
    PetscCallMPI(
        MPI_Alltoallv(sbuf.data(), src.data(), srd.data(), rec, rbuf.data(), rrc.data(), rrd.data(), rec, comm));
    PetscCallMPI(MPI_Type_free(&rec));
    out->record_count.assign(n_own, 0);
    for (int64_t j = 0; j < n_recv; ++j) out->record_count[rbuf_id[j] - range.begin] = rbuf_c[j];
    out->record_offset.assign(n_own + 1, 0);
    for (int64_t k = 0; k < n_own; ++k) out->record_offset[k + 1] = out->record_offset[k] + out->record_count[k];
    out->records.assign((size_t)out->record_offset[n_own] * rw, 0.0);
    size_t from = 0;
    for (int64_t j = 0; j < n_recv; ++j) {
      const int64_t slot = rbuf_id[j] - range.begin, c = rbuf_c[j];
      // With a duplicated id the two copies may differ in length; keep the first that fits (we stop anyway).
      if (c && c == out->record_count[slot])
        std::memcpy(&out->records[(size_t)out->record_offset[slot] * rw], &rbuf[from], sizeof(double) * c * rw);
      from += (size_t)c * rw;
    }
  } else {
    out->record_count.clear();
    out->record_offset.assign(1, 0);
    out->records.clear();
  }

  // The id-set verdict: totals, first missing, first duplicated, first out-of-range.
  int64_t first_missing = kNone, first_dup = kNone, dup_times = 0;
  for (int64_t k = 0; k < n_own; ++k) {
    if (seen[k] == 0 && first_missing == kNone) first_missing = range.begin + k;
    if (seen[k] > 1 && first_dup == kNone) first_dup = range.begin + k, dup_times = seen[k];
  }
  int64_t mins[3] = {first_missing, first_dup, bad_id}, gmin[3];
  PetscCallMPI(MPI_Allreduce(mins, gmin, 3, MPI_INT64_T, MPI_MIN, comm));
  int64_t sums[2] = {n, n_bad}, gsum[2];
  PetscCallMPI(MPI_Allreduce(sums, gsum, 2, MPI_INT64_T, MPI_SUM, comm));
  if (gmin[0] == kNone && gmin[1] == kNone && gmin[2] == kNone && gsum[0] == n_global)
    PetscFunctionReturn(PETSC_SUCCESS);
  // The duplicate count belongs to the rank owning the first duplicated id.
  int64_t times = (first_dup == gmin[1] && first_dup != kNone) ? dup_times : 0, gtimes = 0;
  PetscCallMPI(MPI_Allreduce(&times, &gtimes, 1, MPI_INT64_T, MPI_MAX, comm));
  std::string msg = what + ": the particle ids are not exactly 0.." + std::to_string(n_global - 1) +
                    " once each (n_global = " + std::to_string(n_global) + ", the ranks hold " +
                    std::to_string(gsum[0]) + " particles)";
  if (gmin[0] != kNone) msg += "; first missing id " + std::to_string(gmin[0]);
  if (gmin[1] != kNone)
    msg += "; first duplicated id " + std::to_string(gmin[1]) + " (held " + std::to_string(gtimes) + " times)";
  if (gmin[2] != kNone)
    msg += "; " + std::to_string(gsum[1]) + " ids outside 0.." + std::to_string(n_global - 1) + ", e.g. " +
           std::to_string(gmin[2]);
  msg += ". A particle was lost or copied (migration, ghost exchange or insertion bug?)";
  SETERRQ(comm, PETSC_ERR_PLIB, "%s", msg.c_str());
}

} // namespace

PetscErrorCode check_particle_ids(MPI_Comm comm, int64_t n_global, int64_t n_local, const int64_t *id,
                                  const std::string &what) {
  PetscFunctionBeginUser;
  PayloadIn in;
  in.n_local = n_local;
  in.id = id;
  PayloadOut out;
  PetscCall(exchange(comm, n_global, in, &out, what));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode redistribute_by_id(MPI_Comm comm, int64_t n_global, const PayloadIn &in, PayloadOut *out,
                                  const std::string &what) {
  PetscFunctionBeginUser;
  PetscCall(exchange(comm, n_global, in, out, what));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb
