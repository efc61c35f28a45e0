#pragma once
// The box and the gas grid: a cell-centred PETSc DMDA over the box. Its ownership is the first
// block -> rank map for the particles too, so the gas and particle partitions coincide by default.
#include <petscdmda.h>

#include <array>
#include <vector>

#include "fluidbed/core/domain_params.hpp"

namespace fb {

struct Box {
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};
  double length(int d) const { return hi[d] - lo[d]; }
  double volume() const { return length(0) * length(1) * length(2); }
};

class Grid {
public:
  Grid() = default;
  ~Grid();
  Grid(const Grid &) = delete;
  Grid &operator=(const Grid &) = delete;

  // The box [0, L] and the cells of D (domain_*, grid_*), as a DMDA. The process grid splits horizontally first
  // (x, then y) because a bed's particles sit in the lower part of the column; -da_processors_x/y/z override.
  PetscErrorCode create(MPI_Comm comm, const DomainParams &D);
  PetscErrorCode create(MPI_Comm comm, const Box &box, std::array<int, 3> cells);

  DM dm() const { return dm_; } // cells, dof 1, box stencil of width 2
  MPI_Comm comm() const { return comm_; }
  const Box &box() const { return box_; }
  std::array<int, 3> n{0, 0, 0};       // cells per direction
  std::array<double, 3> h{0, 0, 0};    // cell size
  std::array<int, 3> procs{1, 1, 1};   // process grid
  std::array<int, 3> lo{0, 0, 0}, hi{0, 0, 0}; // this rank's owned cells [lo, hi)
  // ranges[d][p] = first cell of process column p in direction d; ranges[d][procs[d]] = n[d].
  std::array<std::vector<int>, 3> ranges;
  long n_cells() const { return (long)n[0] * n[1] * n[2]; }
  // Rank that owns cell (i, j, k) in the DMDA (PETSc orders ranks x fastest).
  int owner_of_cell(int i, int j, int k) const;
  int cell_index(int d, double x) const; // cell containing coordinate x along d, clamped to the grid

private:
  MPI_Comm comm_ = MPI_COMM_NULL;
  DM dm_ = nullptr;
  Box box_;
};

// The process grid for P ranks on n cells: fewest splits in z, then the smallest cut surface.
std::array<int, 3> horizontal_first_procs(int P, std::array<int, 3> n);
// The same choice among the layouts whose direction d has given[d] ranks where given[d] > 0 (-da_processors_x/y/z);
// {0, 0, 0} when none fits.
std::array<int, 3> procs_with(int P, std::array<int, 3> n, std::array<int, 3> given);
// Stops with a user error when the grid's largest index space (the face velocities, 3 per face point) does not fit
// PetscInt; Grid::create calls it before any PETSc object is made from n.
PetscErrorCode check_grid_indices(MPI_Comm comm, std::array<int, 3> n);

} // namespace fb
