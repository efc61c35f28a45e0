#pragma once
// Forces on the particles: body forces (gravity, and the gas's held fluid force when coupled), the six walls
// of the box, and the pair contacts of the half list. Called in this order, so that every particle's force is
// summed in the same order on any number of ranks.
#include "fluidbed/core/grid.hpp"
#include "fluidbed/dem/contact_model.hpp"
#include "fluidbed/dem/neighbor_list.hpp"

namespace fb {

struct ForceTally {
  double wall_normal[6] = {0, 0, 0, 0, 0, 0}; // normal force pushing on walls x-, x+, y-, y+, z-, z+ [N]
  double side_wall_z = 0; // vertical (z) force the side walls exert on the particles (friction) [N]
  long pair_contacts = 0;
  long wall_contacts = 0;
  double max_overlap = 0; // largest overlap relative to the diameter
  void clear() { *this = ForceTally(); }
};

// f = m g + fluid force (if held), t = 0, for every local particle.
void set_body_forces(ParticleStore &P, const ContactModel &cm, const double gravity[3]);
// f += the held fluid force (-V grad p and the drag at the particle's current velocity), if any.
void add_fluid_forces(ParticleStore &P);
// Adds the contact forces of the walls of box on the listed particles (those near a wall) and advances their
// wall springs by dt (wall_xi: 9 per listed particle, the spring with the wall pair of each axis x, y, z; a
// particle can touch only one wall of each pair in a box wider than a particle).
// vmax bounds the speed of every particle the rank holds: it limits which gaps can close within the step.
void add_wall_forces(ParticleStore &P, const std::vector<int32_t> &near_wall, double *wall_xi, const Box &box,
                     const ContactModel &cm, double dt, double vmax, ForceTally &tally);
// Adds the pair contact forces of the list and advances the pair springs by dt.
void add_pair_forces(ParticleStore &P, NeighborList &nl, const ContactModel &cm, double dt, double vmax,
                     ForceTally &tally);

} // namespace fb
