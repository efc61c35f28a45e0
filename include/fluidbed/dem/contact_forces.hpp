#pragma once
// Contact forces on the particles: the six walls of the box and the pair contacts of the half list, added in
// this order onto what the step has already put there (gravity from DemSystem::kick_drift, the held gas force
// from the coupling), so that every particle's force is summed in the same order on any number of ranks.
#include "fluidbed/core/grid.hpp"
#include "fluidbed/dem/contact_model.hpp"
#include "fluidbed/dem/neighbor_list.hpp"

namespace fb::dem {

struct ForceTally {
  // the walls in wall_normal's order: 2 axis + (0 low, 1 high); the floor is the low z wall (the distributor)
  enum Wall : int { kWallXLow, kWallXHigh, kWallYLow, kWallYHigh, kFloor, kLid };
  double wall_normal[6] = {0, 0, 0, 0, 0, 0}; // normal force pushing on each Wall [N]
  double side_wall_z = 0; // vertical (z) force the side walls exert on the particles (friction) [N]
  long pair_contacts = 0;
  long wall_contacts = 0;
  double max_overlap = 0; // largest overlap relative to the diameter
  void clear() { *this = ForceTally(); }
};

// Adds the contact forces of the walls of box on the listed particles (those near a wall) and advances their
// wall springs by dt (wall_xi: 9 per listed particle, the spring with the wall pair of each axis x, y, z; a
// particle can touch only one wall of each pair in a box wider than a particle).
// vmax bounds the speed of every particle the rank holds: it limits which gaps can close within the step.
void add_wall_forces(ParticleStore &P, const std::vector<int32_t> &near_wall, double *wall_xi, const Box &box,
                     const ContactModel &cm, double dt, double vmax, ForceTally &tally);
// Adds the pair contact forces of the list and advances the pair springs by dt.
// Two implementations of the same contacts (src/dem/contact_forces.cpp): kBatched (the default) evaluates the
// candidate pairs of consecutive particles in batches, in a loop the compiler vectorises; kScalar one pair at
// a time. Both add the forces in the same order; the run-time switch is for the tests that compare them.
enum class PairKernel { kBatched, kScalar };
void set_pair_kernel(PairKernel k);
PairKernel pair_kernel();
void add_pair_forces(ParticleStore &P, NeighborList &nl, const ContactModel &cm, double dt, double vmax,
                     ForceTally &tally);

} // namespace fb::dem
