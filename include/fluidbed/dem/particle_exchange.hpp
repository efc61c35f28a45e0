#pragma once
// Ghost-layer particle exchange between ranks and migration of particles to the owner of their block.
//
// At a rebuild: owned particles whose block belongs to another rank migrate there with their contact history
// (migrate), then every owned particle within one cut-off of a block of another rank is sent there as a ghost
// (exchange_ghosts). Between rebuilds only the ghosts' positions and velocities move (forward), every DEM step,
// point to point with the neighbour ranks of the block map (any map: neighbours come from block adjacency).
#include <mpi.h>

#include <vector>

#include "fluidbed/dem/neighbor_list.hpp"
#include "fluidbed/core/block_map.hpp"

namespace fb::dem {

class ParticleExchange {
public:
  PetscErrorCode setup(MPI_Comm comm, const BlockMap *map, double cutoff);
  // P holds owned particles only (n_local == n_owned). Sends each one whose block has another owner, with its
  // records, and appends the arrivals. Point to point with the neighbour ranks when every destination is one
  // (a rebuild: particles moved less than a block); all-to-all when one is not (a new map, a restart).
  PetscErrorCode migrate(ParticleStore &P, ContactRecords &rec);
  // Appends the ghosts this rank needs after its owned particles and remembers who gets what.
  PetscErrorCode exchange_ghosts(ParticleStore &P);
  // After the store was permuted: send and receive lists follow the particles.
  void renumber(const std::vector<int32_t> &new_of_old);
  // Every step between rebuilds: refreshes ghost positions, velocities and angular velocities.
  PetscErrorCode forward(ParticleStore &P);

  size_t n_ghosts() const { return n_ghosts_; }
  double ghost_vmax() const { return ghost_vmax_; } // largest ghost speed of the last refresh
  const BlockMap *map() const { return map_; }

private:
  MPI_Comm comm_ = MPI_COMM_NULL;
  const BlockMap *map_ = nullptr;
  double cutoff_ = 0;
  int rank_ = 0, size_ = 1;
  std::vector<std::vector<int32_t>> send_idx_, recv_idx_; // per neighbour
  std::vector<std::vector<double>> sbuf_, rbuf_;
  std::vector<MPI_Request> req_;
  size_t n_ghosts_ = 0;
  double ghost_vmax_ = 0;
  // migration scratch
  std::vector<int> dest_, scount_, rcount_, sdispl_, rdispl_, at_, slot_, scnt_, rcnt_;
  std::vector<int32_t> last_;
  std::vector<double> msend_, mrecv_;
};

} // namespace fb::dem
