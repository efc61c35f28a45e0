#include "fluidbed/core/block_map.hpp"

#include <algorithm>
#include <cmath>

namespace fb {

PetscErrorCode BlockMap::create_from_grid(const Grid &grid, double cutoff) {
  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(grid.comm(), &rank));
  PetscCallMPI(MPI_Comm_size(grid.comm(), &size));
  box = grid.box();
  for (int d = 0; d < 3; ++d) {
    cells[d] = std::max(1, (int)std::ceil(cutoff / grid.h[d] - 1e-12));
    nb[d] = std::max(1, grid.n[d] / cells[d]);
    bsize[d] = box.length(d) / nb[d];
    // the last block absorbs the remainder cells, so every block is at least cells[d] cells (>= cut-off) wide
  }
  owner.assign(n_blocks(), 0);
  for (int k = 0; k < nb[2]; ++k)
    for (int j = 0; j < nb[1]; ++j)
      for (int i = 0; i < nb[0]; ++i) owner[index(i, j, k)] = grid.owner_of_cell(i * cells[0], j * cells[1], k * cells[2]);
  // When blocks hold more than one cell the edges are not cell edges: use the cell grid's edges for blocks
  // so that a block's extent is exactly its cells' extent.
  for (int d = 0; d < 3; ++d) bsize[d] = grid.h[d] * cells[d];
  compute_neighbours();
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode BlockMap::set_owners(MPI_Comm comm, const std::vector<int> &owners) {
  PetscFunctionBeginUser;
  PetscCheck((int)owners.size() == n_blocks(), comm, PETSC_ERR_ARG_SIZ, "block map has %d entries, expected %d",
             (int)owners.size(), n_blocks());
  owner = owners;
  compute_neighbours();
  PetscFunctionReturn(PETSC_SUCCESS);
}

int BlockMap::coord(int d, double x) const {
  int c = (int)std::floor((x - box.lo[d]) / bsize[d]);
  return std::clamp(c, 0, nb[d] - 1);
}

double BlockMap::dist2_to_block(const double p[3], int i, int j, int k) const {
  const int c[3] = {i, j, k};
  double s = 0;
  for (int d = 0; d < 3; ++d) {
    double lo = box.lo[d] + c[d] * bsize[d];
    double hi = (c[d] == nb[d] - 1) ? box.hi[d] : lo + bsize[d];
    double e = p[d] < lo ? lo - p[d] : (p[d] > hi ? p[d] - hi : 0.0);
    s += e * e;
  }
  return s;
}

void BlockMap::compute_neighbours() {
  std::vector<char> is_nb(size, 0);
  interior.assign(owner.size(), 0);
  for (int k = 0; k < nb[2]; ++k)
    for (int j = 0; j < nb[1]; ++j)
      for (int i = 0; i < nb[0]; ++i) {
        if (owner[index(i, j, k)] != rank) continue;
        bool inside = true;
        for (int dk = -1; dk <= 1; ++dk)
          for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
              int a = i + di, b = j + dj, c = k + dk;
              if (a < 0 || b < 0 || c < 0 || a >= nb[0] || b >= nb[1] || c >= nb[2]) continue;
              int o = owner[index(a, b, c)];
              if (o != rank) is_nb[o] = 1, inside = false;
            }
        interior[index(i, j, k)] = inside;
      }
  neighbours.clear();
  for (int r = 0; r < size; ++r)
    if (is_nb[r]) neighbours.push_back(r);
}

} // namespace fb
