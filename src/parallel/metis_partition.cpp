#include "fluidbed/parallel/metis_partition.hpp"

#include <metis.h>

#include <algorithm>
#include <cmath>
#include <tuple>

namespace fb::parallel {

void BlockLoads::reset(const BlockMap &map) {
  nb = map.nb;
  work.assign(map.n_blocks(), 0.0);
  for (auto &f : face) f.assign(map.n_blocks(), 0.0);
}

double BlockLoads::total_work() const {
  double s = 0;
  for (double w : work) s += w;
  return s;
}

void add_particle_load(const BlockMap &map, double cutoff, const double p[3], double w, BlockLoads &L) {
  const int c[3] = {map.coord(0, p[0]), map.coord(1, p[1]), map.coord(2, p[2])};
  const int b = map.index(c[0], c[1], c[2]);
  L.work[b] += w;
  const int stride[3] = {1, map.nb[0], map.nb[0] * map.nb[1]};
  for (int d = 0; d < 3; ++d) {
    const double lo = map.box.lo[d] + c[d] * map.bsize[d];
    const double hi = (c[d] == map.nb[d] - 1) ? map.box.hi[d] : lo + map.bsize[d];
    if (c[d] < map.nb[d] - 1 && hi - p[d] < cutoff) L.face[d][b] += 1.0;           // ghost across the + face
    if (c[d] > 0 && p[d] - lo < cutoff) L.face[d][b - stride[d]] += 1.0;            // ghost across the - face
  }
}

double partition_imbalance(const BlockLoads &L, const std::vector<int> &owner, int nparts) {
  std::vector<double> w(nparts, 0.0);
  for (size_t b = 0; b < owner.size(); ++b) w[owner[b]] += L.work[b];
  double mx = 0, sum = 0;
  for (double x : w) mx = std::max(mx, x), sum += x;
  return sum > 0 ? mx / (sum / nparts) : 1.0;
}

namespace {
// Relabels parts so that the largest work overlaps with the current map keep their rank (greedy, ties by index).
std::vector<int> relabel(const BlockLoads &L, const std::vector<int> &part, const std::vector<int> &current,
                         int nparts) {
  std::vector<std::tuple<long, double>> keyed; // (part * nparts + rank, work)
  keyed.reserve(part.size());
  for (size_t b = 0; b < part.size(); ++b)
    if (current[b] >= 0 && current[b] < nparts) keyed.emplace_back((long)part[b] * nparts + current[b], L.work[b] + 1e-3);
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::tuple<double, int, int>> overlap; // (-work, part, rank)
  for (size_t i = 0; i < keyed.size();) {
    const long key = std::get<0>(keyed[i]);
    double s = 0;
    for (; i < keyed.size() && std::get<0>(keyed[i]) == key; ++i) s += std::get<1>(keyed[i]);
    overlap.emplace_back(-s, (int)(key / nparts), (int)(key % nparts));
  }
  std::sort(overlap.begin(), overlap.end());
  std::vector<int> label(nparts, -1), taken(nparts, 0);
  for (const auto &[negw, p, r] : overlap)
    if (label[p] < 0 && !taken[r]) label[p] = r, taken[r] = 1;
  int next = 0;
  for (int p = 0; p < nparts; ++p)
    if (label[p] < 0) {
      while (taken[next]) ++next;
      label[p] = next, taken[next] = 1;
    }
  std::vector<int> out(part.size());
  for (size_t b = 0; b < part.size(); ++b) out[b] = label[part[b]];
  return out;
}
} // namespace

PetscErrorCode metis_partition_blocks(const BlockLoads &L, int nparts, std::vector<int> &owner,
                                      const std::vector<int> *current, MetisResult *result) {
  PetscFunctionBeginUser;
  const int n = L.n_blocks();
  PetscCheck(nparts >= 1 && nparts <= n, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
             "METIS partition: %d ranks for %d ownership blocks; every rank needs at least one block: use fewer "
             "ranks or more gas cells (grid_nx, grid_ny, grid_nz)",
             nparts, n);
  PetscCheck((int)L.work.size() == n, PETSC_COMM_SELF, PETSC_ERR_ARG_SIZ, "block loads hold %d entries, expected %d",
             (int)L.work.size(), n);
  MetisResult res;
  if (nparts == 1) {
    owner.assign(n, 0);
  } else {
    // vertex weights: 10 per unit of work (a particle) + 1, scaled down if the sum could overflow idx_t
    const double total = L.total_work();
    const double scale = std::min(10.0, 1.0e9 / std::max(1.0, total));
    std::vector<idx_t> vwgt(n), xadj(n + 1), adjncy, adjwgt;
    adjncy.reserve(6 * (size_t)n), adjwgt.reserve(6 * (size_t)n);
    const int nb0 = L.nb[0], nb1 = L.nb[1], nb2 = L.nb[2];
    auto idx = [&](int i, int j, int k) { return i + nb0 * (j + nb1 * k); };
    auto traffic = [](double t) { return (idx_t)std::min(1.0e8, std::round(t) + 1.0); };
    for (int k = 0; k < nb2; ++k)
      for (int j = 0; j < nb1; ++j)
        for (int i = 0; i < nb0; ++i) {
          const int b = idx(i, j, k);
          vwgt[b] = (idx_t)std::llround(scale * std::max(0.0, L.work[b])) + 1;
          xadj[b] = (idx_t)adjncy.size();
          // the six face neighbours in increasing index order; the edge weight is the traffic of their face
          if (k > 0) adjncy.push_back(idx(i, j, k - 1)), adjwgt.push_back(traffic(L.face[2][idx(i, j, k - 1)]));
          if (j > 0) adjncy.push_back(idx(i, j - 1, k)), adjwgt.push_back(traffic(L.face[1][idx(i, j - 1, k)]));
          if (i > 0) adjncy.push_back(idx(i - 1, j, k)), adjwgt.push_back(traffic(L.face[0][idx(i - 1, j, k)]));
          if (i < nb0 - 1) adjncy.push_back(idx(i + 1, j, k)), adjwgt.push_back(traffic(L.face[0][b]));
          if (j < nb1 - 1) adjncy.push_back(idx(i, j + 1, k)), adjwgt.push_back(traffic(L.face[1][b]));
          if (k < nb2 - 1) adjncy.push_back(idx(i, j, k + 1)), adjwgt.push_back(traffic(L.face[2][b]));
        }
    xadj[n] = (idx_t)adjncy.size();
    // Two load tolerances (METIS_OPTION_UFACTOR, in 1/1000), the better map kept (the lower imbalance; at a tie
    // the smaller edge cut): 0.5 % and METIS's k-way default 3 %. The default alone was what limited the balance
    // on 2 ranks of the coupled bench (every map 1.03-1.04 over 4000 blocks of ~7 particles), not the blocks: at
    // 0.5 % those maps come out at 1.01 and the run is faster. Where a block is a large share of a part (64 parts
    // of a small bed) the tight tolerance can make METIS's refinement worse (1.40 against 1.27), so both are
    // tried: a METIS call on the block graph is milliseconds (docs/partition.md, "The load tolerance").
    auto metis = [&](idx_t ufactor, std::vector<idx_t> &part, idx_t *objval) {
      idx_t nv = n, ncon = 1, np = nparts;
      idx_t options[METIS_NOPTIONS];
      int status = METIS_ERROR;
      for (int contig = 1; contig >= 0 && status != METIS_OK; --contig) {
        METIS_SetDefaultOptions(options);
        options[METIS_OPTION_SEED] = 4711; // fixed: the same loads give the same map on every run
        options[METIS_OPTION_NUMBERING] = 0;
        options[METIS_OPTION_CONTIG] = contig; // compact parts; without it only if METIS cannot make them contiguous
        options[METIS_OPTION_MINCONN] = 1;     // fewer neighbour ranks
        options[METIS_OPTION_UFACTOR] = ufactor;
        status = METIS_PartGraphKway(&nv, &ncon, xadj.data(), adjncy.data(), vwgt.data(), nullptr, adjwgt.data(),
                                     &np, nullptr, nullptr, options, objval, part.data());
      }
      return status;
    };
    double best_imbalance = 0;
    bool first = true;
    for (idx_t ufactor : {5, 30}) {
      std::vector<idx_t> part(n, 0);
      idx_t objval = 0;
      const int status = metis(ufactor, part, &objval);
      PetscCheck(status == METIS_OK, PETSC_COMM_SELF, PETSC_ERR_LIB,
                 "METIS_PartGraphKway failed (status %d) on %d blocks into %d parts: %s", status, n, nparts,
                 status == METIS_ERROR_MEMORY ? "out of memory" : "invalid input or an internal METIS error");
      std::vector<int> candidate(part.begin(), part.end());
      const double imb = partition_imbalance(L, candidate, nparts);
      if (first || imb < best_imbalance || (imb == best_imbalance && (long)objval < res.edgecut)) {
        owner = std::move(candidate);
        best_imbalance = imb, res.edgecut = (long)objval, first = false;
      }
    }
  }
  if (current && (int)current->size() == n && nparts > 1) owner = relabel(L, owner, *current, nparts);
  res.imbalance = partition_imbalance(L, owner, nparts);
  std::vector<char> used(nparts, 0);
  for (int o : owner) used[o] = 1;
  res.parts_used = (int)std::count(used.begin(), used.end(), 1);
  if (result) *result = res;
  PetscFunctionReturn(PETSC_SUCCESS);
}

BlockMap block_geometry(const Box &box, std::array<int, 3> n, double cutoff) {
  // the formulas of BlockMap::create_from_grid (tests/mpi/test_metis_partition.cpp checks they agree)
  BlockMap m;
  m.box = box;
  for (int d = 0; d < 3; ++d) {
    const double h = box.length(d) / n[d];
    m.cells[d] = std::max(1, (int)std::ceil(cutoff / h - 1e-12));
    m.nb[d] = std::max(1, n[d] / m.cells[d]);
    m.bsize[d] = h * m.cells[d];
  }
  m.owner.assign(m.n_blocks(), 0);
  return m;
}

std::vector<int> dmda_block_owners(const BlockMap &g, std::array<int, 3> n, int P) {
  const std::array<int, 3> pg = horizontal_first_procs(P, n);
  if (pg[0] * pg[1] * pg[2] != P || pg[0] > n[0] || pg[1] > n[1] || pg[2] > n[2]) return {};
  std::array<std::vector<int>, 3> col; // column of each cell along d
  for (int d = 0; d < 3; ++d) {
    col[d].resize(n[d]);
    int c = 0;
    for (int q = 0; q < pg[d]; ++q) {
      const int len = n[d] / pg[d] + ((n[d] % pg[d]) > q ? 1 : 0);
      for (int i = 0; i < len; ++i) col[d][c++] = q;
    }
  }
  std::vector<int> owner(g.n_blocks());
  for (int k = 0; k < g.nb[2]; ++k)
    for (int j = 0; j < g.nb[1]; ++j)
      for (int i = 0; i < g.nb[0]; ++i)
        owner[g.index(i, j, k)] = col[0][i * g.cells[0]] + pg[0] * (col[1][j * g.cells[1]] + pg[1] * col[2][k * g.cells[2]]);
  return owner;
}

PetscErrorCode metis_block_owners(MPI_Comm comm, const BlockMap &map, double cutoff, const dem::ParticleStore &S,
                                  const std::vector<double> *wpp, std::vector<int> &owners, MetisResult *result) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  BlockLoads L;
  L.reset(map);
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    const double p[3] = {S.x_ref[0][i], S.x_ref[1][i], S.x_ref[2][i]};
    add_particle_load(map, cutoff, p, wpp ? (*wpp)[i] : 1.0, L);
  }
  const int n = map.n_blocks();
  // one reduction of work and the three face traffics; the values are counts (or sums of halves with the cost
  // weight), exact in double, so the reduced loads do not depend on the reduction order
  std::vector<double> buf(4 * (size_t)n), sum(rank == 0 ? 4 * (size_t)n : 0);
  std::copy(L.work.begin(), L.work.end(), buf.begin());
  for (int d = 0; d < 3; ++d) std::copy(L.face[d].begin(), L.face[d].end(), buf.begin() + (size_t)(d + 1) * n);
  PetscCallMPI(MPI_Reduce(buf.data(), rank == 0 ? sum.data() : nullptr, 4 * n, MPI_DOUBLE, MPI_SUM, 0, comm));
  owners.assign(n, 0);
  MetisResult res;
  int status = 0;
  if (rank == 0) {
    std::copy(sum.begin(), sum.begin() + n, L.work.begin());
    for (int d = 0; d < 3; ++d) std::copy(sum.begin() + (size_t)(d + 1) * n, sum.begin() + (size_t)(d + 2) * n, L.face[d].begin());
    PetscErrorCode ierr = metis_partition_blocks(L, size, owners, &map.owner, &res);
    status = (int)ierr;
  }
  PetscCallMPI(MPI_Bcast(&status, 1, MPI_INT, 0, comm));
  PetscCheck(status == 0, comm, PETSC_ERR_LIB,
             "the METIS partition of the ownership blocks failed on rank 0 (error %d, see its message above)", status);
  PetscCallMPI(MPI_Bcast(owners.data(), n, MPI_INT, 0, comm));
  double info[3] = {(double)res.edgecut, res.imbalance, (double)res.parts_used};
  PetscCallMPI(MPI_Bcast(info, 3, MPI_DOUBLE, 0, comm));
  if (result) result->edgecut = (long)info[0], result->imbalance = info[1], result->parts_used = (int)info[2];
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::parallel
