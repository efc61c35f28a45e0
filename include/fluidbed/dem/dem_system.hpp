#pragma once
// The parallel DEM of one run: particle store, contact model, neighbour lists, ownership map and ghost exchange.
// A DEM step is four calls, made in this order by the time loop (src/run/simulation.cpp) or by step():
//   kick_drift()         x += dt v + dt^2/2 a, v += dt a (the velocity the forces see), same for w; in the same
//                        pass the largest displacement since the last rebuild, and f = m g, t = 0 for the
//                        coming evaluation
//   update_neighbours()  rebuild (migrate, ghosts, sort, lists) if any particle moved half the skin, else
//                        refresh the ghosts
//   compute_forces()     adds the held fluid force (add_fluid_forces) and the walls and pair contacts
//                        (add_contact_forces): the time loop calls the two itself, to log the first as coupling
//   kick()               v += dt/2 (a_new - a_old): velocity Verlet's v(n+1), same for w
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/dem/bed_insertion.hpp"
#include "fluidbed/dem/contact_forces.hpp"
#include "fluidbed/dem/contact_model.hpp"
#include "fluidbed/dem/neighbor_list.hpp"
#include "fluidbed/parallel/block_map.hpp"
#include "fluidbed/parallel/particle_exchange.hpp"

namespace fb {

struct DemStats {
  int64_t n_global = 0;
  double ke_translational = 0, ke_rotational = 0; // [J]
  double floor_force = 0;                         // normal force on the bottom wall [N]
  double wall_force[6] = {0, 0, 0, 0, 0, 0};
  long pair_contacts = 0, wall_contacts = 0;
  double max_overlap = 0; // relative to d
  double max_speed = 0;
  double z_max = 0;       // highest particle centre
  double mean_velocity[3] = {0, 0, 0}; // of all particles [m/s] (total momentum / total mass)
  double mean_z = 0;      // mean height of the particle centres [m]
  long ghosts = 0;
  long owned_min = 0, owned_max = 0;
  long rebuilds = 0;
};

class DemSystem {
public:
  static void declare(Params &P);
  // flow_step > 0: the DEM is sub-cycled inside a gas step and dt divides it.
  PetscErrorCode setup(MPI_Comm comm, const Params &P, const Grid &grid, double flow_step = 0.0);
  // Every rank passes the same full list (index = id); each keeps the particles its blocks own.
  PetscErrorCode add_particles(const std::vector<ParticleInit> &all);
  // First rebuild and force evaluation, so that the first kick has forces.
  PetscErrorCode initialize();

  void kick_drift();
  PetscErrorCode update_neighbours();
  void compute_forces(); // add_fluid_forces() then add_contact_forces(), onto what kick_drift() set
  void add_fluid_forces();   // the gas's held force, if any (the coupling's share of a DEM step)
  void add_contact_forces(); // walls and pairs
  void kick();
  PetscErrorCode step(); // the four above

  // Sort, migrate, ghost and list rebuild. reset_reference = false keeps x_ref (restart: rebuilds the lists a
  // checkpoint was taken with, so a restarted run continues bit for bit).
  PetscErrorCode rebuild(bool reset_reference = true);
  PetscErrorCode relist(); // the part of a rebuild after the owned particles are known (also after a restart)
  PetscErrorCode check_ids(const char *when) const;
  PetscErrorCode stats(DemStats *s) const; // collective

  ParticleStore &particles() { return P_; }
  const ParticleStore &particles() const { return P_; }
  const ContactModel &model() const { return cm_; }
  ContactModel &model() { return cm_; }
  const BlockMap &map() const { return map_; }
  const NeighborList &neighbor_list() const { return nl_; } // the half list of the last rebuild
  BlockMap &map() { return map_; }
  const Box &box() const { return box_; }
  double dt() const { return dt_; }
  int substeps() const { return n_sub_; }
  double cutoff() const { return cutoff_; }
  double skin() const { return skin_; }
  int64_t n_global() const { return n_global_; }
  long rebuilds() const { return rebuilds_; }
  const ForceTally &tally() const { return tally_; }
  MPI_Comm comm() const { return comm_; }
  bool frozen() const { return frozen_; } // dem_frozen: the time loop skips the DEM
  const double *gravity() const { return gravity_; }
  PetscErrorCode remap(const std::vector<int> &owners); // new block -> rank map; migrates at once

  // Checkpoint state of the owned particles (between steps): per particle a row of state_width() doubles
  // (x, v, w, f, t, x_ref, wall springs, held fluid data) and its contact records (partner id, spring) as seen
  // from it. load_state() takes any such set (e.g. an id range read from a file), sends every particle to its
  // owner and rebuilds the lists from x_ref: the run continues bit for bit on the same rank count.
  int state_width() const { return 27 + (int)P_.fluid.size(); }
  PetscErrorCode save_state(std::vector<int64_t> &ids, std::vector<double> &rows, std::vector<int64_t> &rec_count,
                            std::vector<double> &recs);
  PetscErrorCode load_state(int64_t n_global, int64_t n, const int64_t *ids, const double *rows,
                            const int64_t *rec_count, const double *recs);
  static constexpr int kRecordWidth = 4; // partner id (as a double-width integer), spring[3]

private:
  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0;
  ContactModel cm_;
  Box box_;
  BlockMap map_;
  ParticleExchange exchange_;
  NeighborList nl_;
  ContactRecords records_;
  ParticleStore P_;
  ForceTally tally_;
  std::vector<int32_t> new_of_old_;
  std::vector<int32_t> near_wall_; // owned particles that can touch a wall before the next rebuild (increasing)
  std::vector<double> near_xi_;    // their wall springs, 9 each (the others' are zero: 72 bytes per particle less)
  double dt_ = 0, skin_ = 0, cutoff_ = 0;
  double vmax_ = 1e300; // bound on the speed of every local particle this step (contact filter)
  double disp2_max_ = 0; // largest squared displacement from x_ref after kick_drift() (local particles)
  int disp_bad_ = 0;     // a non-finite position seen by kick_drift()
  void reset_forces();   // f = m g, t = 0 (kick_drift() does it in its pass)
  int n_sub_ = 1;
  double gravity_[3] = {0, 0, 0};
  bool walls_ = true, frozen_ = false;
  int64_t n_global_ = 0;
  long rebuilds_ = 0;
};

} // namespace fb
