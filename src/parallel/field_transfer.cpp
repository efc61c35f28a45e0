#include "fluidbed/parallel/field_transfer.hpp"

#include <algorithm>

namespace fb::parallel {

FieldTransfer::~FieldTransfer() {
  if (sf_) PetscSFDestroy(&sf_);
}

PetscErrorCode FieldTransfer::build(const Grid &grid, const BlockMap &map, Kind kind, int margin) {
  PetscFunctionBeginUser;
  if (sf_) PetscCall(PetscSFDestroy(&sf_));
  const bool faces = kind == Kind::Faces;
  dof_ = faces ? 3 : 1;
  // the cells of this rank's blocks (bounding box), widened by the margin, clipped to the grid
  std::array<int, 3> lo{1 << 30, 1 << 30, 1 << 30}, hi{-1, -1, -1};
  bool any = false;
  for (int k = 0; k < map.nb[2]; ++k)
    for (int j = 0; j < map.nb[1]; ++j)
      for (int i = 0; i < map.nb[0]; ++i) {
        if (map.owner[map.index(i, j, k)] != map.rank) continue;
        any = true;
        const int b[3] = {i, j, k};
        for (int d = 0; d < 3; ++d) {
          const int c0 = b[d] * map.cells[d];
          const int c1 = (b[d] == map.nb[d] - 1) ? grid.n[d] : c0 + map.cells[d];
          lo[d] = std::min(lo[d], c0);
          hi[d] = std::max(hi[d], c1);
        }
      }
  const int extra = faces ? 1 : 0; // face points go one further than cells
  for (int d = 0; d < 3; ++d) {
    box_.lo[d] = any ? std::max(0, lo[d] - margin) : 0;
    box_.hi[d] = any ? std::min(grid.n[d] + extra, hi[d] + margin + extra) : 0;
  }
  // roots: the DMDA's PETSc ordering, rank by rank, x fastest within a rank's block of points
  auto column = [&](int d, int c) {
    const auto &r = grid.ranges[d];
    int q = int(std::upper_bound(r.begin(), r.end(), std::min(c, grid.n[d] - 1)) - r.begin()) - 1;
    return q;
  };
  auto extent = [&](int d, int q, int *start) {
    *start = grid.ranges[d][q];
    int m = grid.ranges[d][q + 1] - grid.ranges[d][q];
    if (faces && q == grid.procs[d] - 1) ++m; // the last process of a direction owns the closing face layer
    return m;
  };
  const long nleaves = box_.size() * dof_;
  PetscSFNode *remote;
  PetscCall(PetscMalloc1(nleaves, &remote));
  long l = 0;
  for (int k = box_.lo[2]; k < box_.hi[2]; ++k)
    for (int j = box_.lo[1]; j < box_.hi[1]; ++j)
      for (int i = box_.lo[0]; i < box_.hi[0]; ++i) {
        const int q[3] = {column(0, i), column(1, j), column(2, k)};
        int s[3], m[3];
        for (int d = 0; d < 3; ++d) m[d] = extent(d, q[d], &s[d]);
        const int rank = q[0] + grid.procs[0] * (q[1] + grid.procs[1] * q[2]);
        const long off = (i - s[0]) + (long)m[0] * ((j - s[1]) + (long)m[1] * (k - s[2]));
        for (int c = 0; c < dof_; ++c, ++l) remote[l].rank = rank, remote[l].index = (PetscInt)(off * dof_ + c);
      }
  // local size of the DMDA global vector on this rank
  long nroots = 1;
  for (int d = 0; d < 3; ++d) {
    int s;
    const int q = column(d, grid.lo[d]);
    nroots *= extent(d, q, &s);
  }
  nroots *= dof_;
  PetscCall(PetscSFCreate(grid.comm(), &sf_));
  PetscCall(PetscSFSetGraph(sf_, (PetscInt)nroots, (PetscInt)nleaves, nullptr, PETSC_COPY_VALUES, remote,
                            PETSC_OWN_POINTER));
  PetscCall(PetscSFSetUp(sf_));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode FieldTransfer::bcast(Vec root, std::vector<double> &leaf) const {
  PetscFunctionBeginUser;
  leaf.resize(leaf_size());
  const PetscScalar *r;
  PetscCall(VecGetArrayRead(root, &r));
  PetscCall(PetscSFBcastBegin(sf_, MPIU_SCALAR, r, leaf.data(), MPI_REPLACE));
  PetscCall(PetscSFBcastEnd(sf_, MPIU_SCALAR, r, leaf.data(), MPI_REPLACE));
  PetscCall(VecRestoreArrayRead(root, &r));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode FieldTransfer::reduce(const std::vector<double> &leaf, Vec root) const {
  PetscFunctionBeginUser;
  PetscScalar *r;
  PetscCall(VecGetArray(root, &r));
  PetscCall(PetscSFReduceBegin(sf_, MPIU_SCALAR, leaf.data(), r, MPI_SUM));
  PetscCall(PetscSFReduceEnd(sf_, MPIU_SCALAR, leaf.data(), r, MPI_SUM));
  PetscCall(VecRestoreArray(root, &r));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::parallel
