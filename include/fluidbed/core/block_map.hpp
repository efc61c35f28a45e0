#pragma once
// Ownership of particles: the box is cut into blocks (groups of gas cells, each at least one interaction
// cut-off wide) and a block -> rank map says who owns the particles in each block. The first map is the
// ownership of the gas DMDA (so both partitions coincide); any other map (METIS) can replace it.
#include <array>
#include <cstdint>
#include <vector>

#include "fluidbed/core/grid.hpp"

namespace fb {

class BlockMap {
public:
  // Blocks of c[d] = ceil(cutoff / h[d]) cells (at least one cell), owner = the DMDA owner of the block's
  // first cell.
  PetscErrorCode create_from_grid(const Grid &grid, double cutoff);
  // Replaces the owners (size n_blocks()); neighbour ranks are recomputed.
  PetscErrorCode set_owners(MPI_Comm comm, const std::vector<int> &owners);

  int rank = 0, size = 1;
  std::array<int, 3> nb{1, 1, 1};     // blocks per direction
  std::array<int, 3> cells{1, 1, 1};  // gas cells per block per direction
  std::array<double, 3> bsize{0, 0, 0};
  Box box;
  std::vector<int> owner;             // block -> rank, replicated on every rank
  std::vector<int> neighbours;        // ranks owning a block adjacent (26-neighbourhood) to one of mine, sorted
  // 1 for a block of mine whose 26 neighbours are all mine too (or outside the box): its particles are nobody's
  // ghosts, and the ghost search skips them (on one rank every block)
  std::vector<uint8_t> interior;

  int n_blocks() const { return nb[0] * nb[1] * nb[2]; }
  int index(int i, int j, int k) const { return i + nb[0] * (j + nb[1] * k); }
  int coord(int d, double x) const; // block coordinate along d, clamped
  int block_of(double x, double y, double z) const { return index(coord(0, x), coord(1, y), coord(2, z)); }
  int owner_of(double x, double y, double z) const { return owner[block_of(x, y, z)]; }
  // Squared distance from point p to block (i,j,k).
  double dist2_to_block(const double p[3], int i, int j, int k) const;

private:
  void compute_neighbours();
};

} // namespace fb
