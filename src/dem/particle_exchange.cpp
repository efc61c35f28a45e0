#include "fluidbed/dem/particle_exchange.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace fb::dem {

namespace {
constexpr int kTagCount = 7101, kTagGhost = 7102, kTagForward = 7103, kTagMigCount = 7104, kTagMigrate = 7105;
constexpr int kFixed = 1 + 3 * 8 + 1; // id, x v w f t f_prev t_prev x_ref, record count (wall springs included)
constexpr int kGhost = 13;                // id, x_ref, x, v, w
constexpr int kForwardWidth = 9;          // x, v, w

inline double as_double(int64_t i) { return std::bit_cast<double>(i); }
inline int64_t as_int(double d) { return std::bit_cast<int64_t>(d); }
} // namespace

PetscErrorCode ParticleExchange::setup(MPI_Comm comm, const BlockMap *map, double cutoff) {
  PetscFunctionBeginUser;
  comm_ = comm;
  map_ = map;
  cutoff_ = cutoff;
  PetscCallMPI(MPI_Comm_rank(comm, &rank_));
  PetscCallMPI(MPI_Comm_size(comm, &size_));
  const size_t nn = map->neighbours.size();
  send_idx_.assign(nn, {});
  recv_idx_.assign(nn, {});
  sbuf_.assign(nn, {});
  rbuf_.assign(nn, {});
  req_.resize(2 * nn);
  scount_.assign(size_, 0);
  rcount_.assign(size_, 0);
  sdispl_.assign(size_, 0);
  rdispl_.assign(size_, 0);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ParticleExchange::migrate(ParticleStore &P, ContactRecords &rec) {
  PetscFunctionBeginUser;
  const size_t n = P.n_owned;
  const int nf = (int)P.fluid.size();
  dest_.resize(n);
  std::fill(scount_.begin(), scount_.end(), 0);
  const auto &nbs = map_->neighbours;
  const size_t nn = nbs.size();
  std::vector<int> &is_nb = slot_; // rank -> 1 for a neighbour rank (exchange_ghosts reuses it)
  is_nb.assign(size_, 0);
  for (int q : nbs) is_nb[q] = 1;
  int far = 0; // a destination that is not a neighbour rank
  for (size_t i = 0; i < n; ++i) {
    int o = map_->owner_of(P.x_ref[0][i], P.x_ref[1][i], P.x_ref[2][i]);
    dest_[i] = o;
    if (o != rank_) scount_[o] += kFixed + nf + 4 * P.rec_count[i], far |= !is_nb[o];
  }
  // Between rebuilds a particle moves less than half a skin, less than a block, so it can only go to the owner
  // of a block next to its old one: a neighbour rank. Then the counts and the payloads go point to point with
  // the neighbours, O(neighbours) per rank; after a new map (or a restart) a particle may go anywhere, and the
  // counts go all-to-all, O(ranks). One reduction of a flag decides, the same on every rank.
  int any_far = far;
  if (size_ > 1) PetscCallMPI(MPI_Allreduce(&far, &any_far, 1, MPI_INT, MPI_MAX, comm_));
  if (any_far) PetscCallMPI(MPI_Alltoall(scount_.data(), 1, MPI_INT, rcount_.data(), 1, MPI_INT, comm_));
  else {
    std::fill(rcount_.begin(), rcount_.end(), 0);
    if (req_.size() < 2 * nn) req_.resize(2 * nn);
    for (size_t q = 0; q < nn; ++q)
      PetscCallMPI(MPI_Irecv(&rcount_[nbs[q]], 1, MPI_INT, nbs[q], kTagMigCount, comm_, &req_[q]));
    for (size_t q = 0; q < nn; ++q)
      PetscCallMPI(MPI_Isend(&scount_[nbs[q]], 1, MPI_INT, nbs[q], kTagMigCount, comm_, &req_[nn + q]));
    PetscCallMPI(MPI_Waitall((int)(2 * nn), req_.data(), MPI_STATUSES_IGNORE));
  }

  int s = 0, r = 0;
  for (int q = 0; q < size_; ++q) sdispl_[q] = s, s += scount_[q], rdispl_[q] = r, r += rcount_[q];
  msend_.resize(s);
  mrecv_.resize(r);
  std::vector<int> &at = at_;
  at.assign(sdispl_.begin(), sdispl_.end());
  for (size_t i = 0; i < n; ++i) {
    if (dest_[i] == rank_) continue;
    double *b = msend_.data() + at[dest_[i]];
    int k = 0;
    b[k++] = as_double(P.id[i]);
    for (auto *a : {&P.x, &P.v, &P.w, &P.f, &P.t, &P.f_prev, &P.t_prev, &P.x_ref})
      for (int c = 0; c < 3; ++c) b[k++] = (*a)[c][i];
    for (int c = 0; c < nf; ++c) b[k++] = P.fluid[c][i];
    b[k++] = as_double(P.rec_count[i]);
    for (int32_t q = P.rec_begin[i]; q < P.rec_begin[i] + P.rec_count[i]; ++q) {
      b[k++] = as_double(rec.partner[q]);
      for (int c = 0; c < 3; ++c) b[k++] = rec.xi[3 * (size_t)q + c];
    }
    at[dest_[i]] += k;
  }
  if (any_far)
    PetscCallMPI(MPI_Alltoallv(msend_.data(), scount_.data(), sdispl_.data(), MPI_DOUBLE, mrecv_.data(),
                               rcount_.data(), rdispl_.data(), MPI_DOUBLE, comm_));
  else { // the arrivals land where Alltoallv puts them: by source rank, increasing (neighbours are sorted)
    for (size_t q = 0; q < nn; ++q)
      PetscCallMPI(MPI_Irecv(mrecv_.data() + rdispl_[nbs[q]], rcount_[nbs[q]], MPI_DOUBLE, nbs[q], kTagMigrate, comm_,
                             &req_[q]));
    for (size_t q = 0; q < nn; ++q)
      PetscCallMPI(MPI_Isend(msend_.data() + sdispl_[nbs[q]], scount_[nbs[q]], MPI_DOUBLE, nbs[q], kTagMigrate, comm_,
                             &req_[nn + q]));
    PetscCallMPI(MPI_Waitall((int)(2 * nn), req_.data(), MPI_STATUSES_IGNORE));
  }
  // keep the stayers in order, then append the arrivals (their order is fixed later by the sort)
  size_t k = 0;
  for (size_t i = 0; i < n; ++i)
    if (dest_[i] == rank_) {
      if (k != i) P.copy(k, i);
      ++k;
    }
  size_t off = 0;
  const size_t total = mrecv_.size();
  while (off < total) {
    const double *b = mrecv_.data() + off;
    P.resize(k + 1);
    int q = 0;
    P.id[k] = as_int(b[q++]);
    for (auto *a : {&P.x, &P.v, &P.w, &P.f, &P.t, &P.f_prev, &P.t_prev, &P.x_ref})
      for (int c = 0; c < 3; ++c) (*a)[c][k] = b[q++];
    for (int c = 0; c < nf; ++c) P.fluid[c][k] = b[q++];
    int32_t nr = (int32_t)as_int(b[q++]);
    P.owned[k] = 1;
    P.rec_begin[k] = (int32_t)rec.size();
    P.rec_count[k] = nr;
    for (int32_t j = 0; j < nr; ++j) {
      rec.push(as_int(b[q]), b + q + 1);
      q += 4;
    }
    off += q;
    ++k;
  }
  P.resize(k);
  P.n_owned = k;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ParticleExchange::exchange_ghosts(ParticleStore &P) {
  PetscFunctionBeginUser;
  const auto &nbs = map_->neighbours;
  const size_t nn = nbs.size();
  const size_t n = P.n_owned;
  const double c2 = cutoff_ * cutoff_;
  std::vector<int> &slot = slot_; // rank -> neighbour slot
  slot.assign(size_, -1);
  for (size_t q = 0; q < nn; ++q) slot[nbs[q]] = (int)q, send_idx_[q].clear();
  std::vector<int32_t> &last = last_;
  last.assign(nn, -1);
  const uint8_t *interior = map_->interior.data(); // set with the owners (BlockMap::compute_neighbours)
  for (size_t i = 0; i < n; ++i) {
    const double p[3] = {P.x_ref[0][i], P.x_ref[1][i], P.x_ref[2][i]};
    const int bi = map_->coord(0, p[0]), bj = map_->coord(1, p[1]), bk = map_->coord(2, p[2]);
    if (interior[map_->index(bi, bj, bk)]) continue;
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          int a = bi + di, b = bj + dj, c = bk + dk;
          if (a < 0 || b < 0 || c < 0 || a >= map_->nb[0] || b >= map_->nb[1] || c >= map_->nb[2]) continue;
          int o = map_->owner[map_->index(a, b, c)];
          if (o == rank_) continue;
          int q = slot[o];
          if (q < 0 || last[q] == (int32_t)i) continue;
          if (map_->dist2_to_block(p, a, b, c) < c2) send_idx_[q].push_back((int32_t)i), last[q] = (int32_t)i;
        }
  }
  // counts, then payloads, point to point with the neighbours
  std::vector<int> &scnt = scnt_, &rcnt = rcnt_;
  scnt.resize(nn), rcnt.resize(nn);
  for (size_t q = 0; q < nn; ++q) scnt[q] = (int)send_idx_[q].size();
  for (size_t q = 0; q < nn; ++q) PetscCallMPI(MPI_Irecv(&rcnt[q], 1, MPI_INT, nbs[q], kTagCount, comm_, &req_[q]));
  for (size_t q = 0; q < nn; ++q)
    PetscCallMPI(MPI_Isend(&scnt[q], 1, MPI_INT, nbs[q], kTagCount, comm_, &req_[nn + q]));
  PetscCallMPI(MPI_Waitall((int)(2 * nn), req_.data(), MPI_STATUSES_IGNORE));
  for (size_t q = 0; q < nn; ++q) {
    rbuf_[q].resize((size_t)rcnt[q] * kGhost);
    PetscCallMPI(MPI_Irecv(rbuf_[q].data(), rcnt[q] * kGhost, MPI_DOUBLE, nbs[q], kTagGhost, comm_, &req_[q]));
  }
  for (size_t q = 0; q < nn; ++q) {
    auto &b = sbuf_[q];
    b.resize(send_idx_[q].size() * kGhost);
    size_t k = 0;
    for (int32_t i : send_idx_[q]) {
      b[k++] = as_double(P.id[i]);
      for (auto *a : {&P.x_ref, &P.x, &P.v, &P.w})
        for (int c = 0; c < 3; ++c) b[k++] = (*a)[c][i];
    }
    PetscCallMPI(MPI_Isend(b.data(), (int)b.size(), MPI_DOUBLE, nbs[q], kTagGhost, comm_, &req_[nn + q]));
  }
  PetscCallMPI(MPI_Waitall((int)(2 * nn), req_.data(), MPI_STATUSES_IGNORE));
  size_t total = 0;
  for (size_t q = 0; q < nn; ++q) total += rcnt[q];
  P.resize(n + total);
  size_t g = n;
  for (size_t q = 0; q < nn; ++q) {
    recv_idx_[q].resize(rcnt[q]);
    const double *b = rbuf_[q].data();
    for (int m = 0; m < rcnt[q]; ++m, ++g) {
      recv_idx_[q][m] = (int32_t)g;
      size_t k = (size_t)m * kGhost;
      P.id[g] = as_int(b[k++]);
      for (auto *a : {&P.x_ref, &P.x, &P.v, &P.w})
        for (int c = 0; c < 3; ++c) (*a)[c][g] = b[k++];
      for (int c = 0; c < 3; ++c) P.f[c][g] = P.t[c][g] = P.f_prev[c][g] = P.t_prev[c][g] = 0.0;
      P.owned[g] = 0;
      P.rec_begin[g] = 0;
      P.rec_count[g] = 0;
    }
  }
  n_ghosts_ = total;
  double v2max = 0;
  for (size_t g = n; g < n + total; ++g)
    v2max = std::max(v2max, P.v[0][g] * P.v[0][g] + P.v[1][g] * P.v[1][g] + P.v[2][g] * P.v[2][g]);
  ghost_vmax_ = std::sqrt(v2max);
  PetscFunctionReturn(PETSC_SUCCESS);
}

void ParticleExchange::renumber(const std::vector<int32_t> &new_of_old) {
  for (auto *lists : {&send_idx_, &recv_idx_})
    for (auto &l : *lists)
      for (auto &i : l) i = new_of_old[i];
}

PetscErrorCode ParticleExchange::forward(ParticleStore &P) {
  PetscFunctionBeginUser;
  const auto &nbs = map_->neighbours;
  const size_t nn = nbs.size();
  for (size_t q = 0; q < nn; ++q) {
    rbuf_[q].resize(recv_idx_[q].size() * kForwardWidth);
    PetscCallMPI(MPI_Irecv(rbuf_[q].data(), (int)rbuf_[q].size(), MPI_DOUBLE, nbs[q], kTagForward, comm_, &req_[q]));
  }
  for (size_t q = 0; q < nn; ++q) {
    auto &b = sbuf_[q];
    b.resize(send_idx_[q].size() * kForwardWidth);
    double *o = b.data();
    for (int32_t i : send_idx_[q]) {
      o[0] = P.x[0][i], o[1] = P.x[1][i], o[2] = P.x[2][i];
      o[3] = P.v[0][i], o[4] = P.v[1][i], o[5] = P.v[2][i];
      o[6] = P.w[0][i], o[7] = P.w[1][i], o[8] = P.w[2][i];
      o += kForwardWidth;
    }
    PetscCallMPI(MPI_Isend(b.data(), (int)b.size(), MPI_DOUBLE, nbs[q], kTagForward, comm_, &req_[nn + q]));
  }
  PetscCallMPI(MPI_Waitall((int)(2 * nn), req_.data(), MPI_STATUSES_IGNORE));
  double v2max = 0;
  for (size_t q = 0; q < nn; ++q) {
    const double *o = rbuf_[q].data();
    for (int32_t g : recv_idx_[q]) {
      P.x[0][g] = o[0], P.x[1][g] = o[1], P.x[2][g] = o[2];
      P.v[0][g] = o[3], P.v[1][g] = o[4], P.v[2][g] = o[5];
      P.w[0][g] = o[6], P.w[1][g] = o[7], P.w[2][g] = o[8];
      const double v2 = o[3] * o[3] + o[4] * o[4] + o[5] * o[5];
      v2max = v2 > v2max ? v2 : v2max;
      o += kForwardWidth;
    }
  }
  ghost_vmax_ = std::sqrt(v2max);
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::dem
