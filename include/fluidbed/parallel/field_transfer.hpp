#pragma once
// Moves grid fields between the gas partition (the DMDAs) and the particle partition (the block map).
//
// Each rank's particles need the grid around them: a box of cells (or face points) covering its blocks plus a
// margin for the kernel and for particles up to half a skin outside their blocks. A PetscSF connects the box
// entries (leaves, a dense local array) with the entries of the DMDA global vector that own them (roots):
// bcast fills a box from the gas fields, reduce adds a box's particle sums into the gas fields. It is built
// once per map; with the DMDA's own map the box is the DMDA's ghosted region and the SF only talks to the
// DMDA neighbours, so nothing is paid for the generality until another map (METIS) is used.
#include <petscsf.h>

#include <array>
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/core/block_map.hpp"

namespace fb::parallel {

struct GridBox {
  std::array<int, 3> lo{0, 0, 0}, hi{0, 0, 0}; // [lo, hi) in points
  long size() const { return (long)(hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]); }
  long index(int i, int j, int k) const {
    return (i - lo[0]) + (long)(hi[0] - lo[0]) * ((j - lo[1]) + (long)(hi[1] - lo[1]) * (k - lo[2]));
  }
  bool empty() const { return hi[0] <= lo[0] || hi[1] <= lo[1] || hi[2] <= lo[2]; }
};

class FieldTransfer {
public:
  enum class Kind { Cells, Faces }; // cell DMDA (dof 1) or face DMDA ((n+1)^3 points, dof 3)
  ~FieldTransfer();
  // margin: cells around the blocks of this rank that the box includes.
  PetscErrorCode build(const Grid &grid, const BlockMap &map, Kind kind, int margin);
  // leaf[box entries * dof] <- root (global Vec of the DMDA)
  PetscErrorCode bcast(Vec root, std::vector<double> &leaf) const;
  // root += sum of leaves (root is not zeroed here)
  PetscErrorCode reduce(const std::vector<double> &leaf, Vec root) const;
  const GridBox &box() const { return box_; }
  int dof() const { return dof_; }
  long leaf_size() const { return box_.size() * dof_; }

private:
  PetscSF sf_ = nullptr;
  GridBox box_;
  int dof_ = 1;
};

} // namespace fb::parallel
