#pragma once
// METIS partition of the particle ownership blocks (docs/design.md §3, docs/partition.md). In a fluidized bed the
// particles fill the lower part of the column, so the gas DMDA's ownership (balanced by cells) can leave ranks with
// few particles while the DEM is most of the work. Here the blocks are the vertices of a graph:
//   vertex weight  the block's work: its particles, or a cost model (particles + listed pairs, see
//                  PartitionWeight), plus a tenth of a particle so that empty blocks still count a little and
//                  METIS keeps parts compact through the freeboard;
//   edges          face-adjacent blocks, weighted by the ghost traffic across the shared face (the particles of
//                  both blocks within one cut-off of it) + 1, so a cut through empty space is cheap but not free.
// METIS_PartGraphKway cuts it into the rank count with a fixed seed, contiguous parts and minimised subdomain
// connectivity; the parts are then relabelled to keep as much work as possible on its current rank (fewest
// migrations). Everything here is serial and deterministic, so the report tool can partition for 1024 ranks on
// one process; metis_block_owners() is the collective wrapper the solver uses (rank 0 partitions, broadcasts).
#include <mpi.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/dem/particles.hpp"
#include "fluidbed/core/block_map.hpp"

namespace fb::parallel {

// Work and ghost traffic of the block graph, from particle positions (accumulate with add_particle_loads).
struct BlockLoads {
  std::array<int, 3> nb{1, 1, 1};
  std::vector<double> work;               // per block
  std::array<std::vector<double>, 3> face; // face[d][b]: traffic across the face between b and its +d neighbour
  void reset(const BlockMap &map);
  int n_blocks() const { return nb[0] * nb[1] * nb[2]; }
  double total_work() const;
};

// Counts particle i (position p, work w) in its block and in the traffic of every face it is within `cutoff` of.
void add_particle_load(const BlockMap &map, double cutoff, const double p[3], double w, BlockLoads &loads);

struct MetisResult {
  long edgecut = 0;          // METIS objective (sum of cut edge weights)
  double imbalance = 1;      // max/mean work per part, from the loads
  int parts_used = 0;        // parts that received at least one block
};

// owner[b] in [0, nparts) for every block. `current` (optional, size n_blocks): the map in force; the parts are
// relabelled so that the largest overlaps of work keep their rank. Deterministic for given inputs.
PetscErrorCode metis_partition_blocks(const BlockLoads &loads, int nparts, std::vector<int> &owner,
                                      const std::vector<int> *current = nullptr, MetisResult *result = nullptr);

// max/mean of the work per part under `owner` (1 for no work).
double partition_imbalance(const BlockLoads &loads, const std::vector<int> &owner, int nparts);

// The block geometry of BlockMap::create_from_grid for a box of n cells and a cut-off, without a DMDA (the report
// tool builds maps for rank counts it does not run), and the DMDA map for P ranks: fb::horizontal_first_procs and
// PETSc's default ownership ranges (n/p cells each, the first n%p one more).
BlockMap block_geometry(const Box &box, std::array<int, 3> n_cells, double cutoff);
std::vector<int> dmda_block_owners(const BlockMap &geometry, std::array<int, 3> n_cells, int P);

// Collective: the loads of every rank's owned particles (work_per_particle[i] for owned particle i of the store,
// or 1 each when null) reduced to rank 0, METIS there, the map broadcast. The result is identical on all ranks.
PetscErrorCode metis_block_owners(MPI_Comm comm, const BlockMap &map, double cutoff, const dem::ParticleStore &S,
                                  const std::vector<double> *work_per_particle, std::vector<int> &owners,
                                  MetisResult *result = nullptr);

} // namespace fb::parallel
