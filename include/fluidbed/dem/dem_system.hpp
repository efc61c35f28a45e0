#pragma once
// The parallel DEM of one run: particle store, contact model, neighbour lists, ownership map and ghost exchange.
// A DEM step is four calls, made in this order by the time loop (src/run/simulation.cpp) or by step():
//   kick_drift()         x += dt v + dt^2/2 a, v += dt a (the velocity the forces see), same for w; in the same
//                        pass the largest displacement since the last rebuild, and f = m g, t = 0 for the
//                        coming evaluation
//   update_neighbours()  rebuild (migrate, ghosts, sort, lists) if any particle moved half the skin, else
//                        refresh the ghosts
//   add_contact_forces() adds the walls and pair contacts; in a coupled sub-step the coupling adds the held gas
//                        force before it (GasParticleCoupling::add_particle_forces), so the order is the same
//   kick()               v += dt/2 (a_new - a_old): velocity Verlet's v(n+1), same for w
// Steps in a row (the coupled sub-steps, steps()) join one step's kick() and the next one's kick_drift() into one
// pass, kick_and_kick_drift(): the same arithmetic, one stream over the particle arrays fewer per step.
#include <string>
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/dem/bed_insertion.hpp"
#include "fluidbed/dem/contact_forces.hpp"
#include "fluidbed/dem/contact_model.hpp"
#include "fluidbed/dem/neighbor_list.hpp"
#include "fluidbed/core/block_map.hpp"
#include "fluidbed/dem/particle_exchange.hpp"

namespace fb::h5 {
class File;
}

namespace fb::dem {

struct DemStats {
  int64_t n_global = 0;
  double ke_translational = 0, ke_rotational = 0; // [J]
  double floor_force = 0;                         // normal force on the bottom wall [N]
  double wall_force[6] = {0, 0, 0, 0, 0, 0};    // on each ForceTally::Wall [N]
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
  // p: the dem_* keys (DemParams::parse). The values the DEM shares, given by the code that owns the loop:
  // gravity [m/s^2] (domain_gravity, along -z), floor [m] the particles' floor above the bottom of the box
  // (p.floor(gas_enabled, ...)), and flow_step > 0 when the DEM is sub-cycled inside a gas step (dt divides it).
  PetscErrorCode setup(MPI_Comm comm, const DemParams &p, const Grid &grid, double gravity, double floor,
                       double flow_step = 0.0);
  // Every rank passes the same full list (index = id); each keeps the particles its blocks own.
  PetscErrorCode add_particles(const std::vector<ParticleInit> &all);
  // First rebuild and force evaluation, so that the first kick has forces.
  PetscErrorCode initialize();

  void kick_drift();
  // A coupled run's held gas pass writes f = m g + F_gas for every local particle before the contacts
  // (GasParticleCoupling::add_particle_forces): kick_drift() then leaves f to it instead of writing m g that the
  // pass would read back (one stream fewer in each pass, the same bits).
  void set_weight_written_by_gas(bool on) { weight_by_gas_ = on; }
  PetscErrorCode update_neighbours();
  void add_contact_forces(); // walls and pairs, onto what kick_drift() set (a coupled step adds the gas's first)
  void kick();
  // kick() and then the next step's kick_drift() in one pass over the particles, with the same results bit for
  // bit: for steps in a row with nothing between them that reads v, w or the forces (the coupled sub-steps)
  void kick_and_kick_drift();
  PetscErrorCode step(); // the four above: a granular step (the coupled sub-step is in run/simulation.cpp)
  // n granular steps in a row (kick_and_kick_drift() between them); pair_contacts: the sum over the steps of
  // tally().pair_contacts
  PetscErrorCode steps(long n, long *pair_contacts = nullptr);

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

  // The checkpoint's particle group (format fluidbed-checkpoint-2, docs/output.md): rows in save_state()'s layout
  // for the ids [row0, row0 + n) of n_global (every rank its own range, in id order), written as one named
  // dataset per quantity (position, velocity, ..., held_gas/...) and the contacts as ragged records (count,
  // offset, partner, spring). Collective. The row layout stays the DEM's own: the file names every column.
  PetscErrorCode save(const h5::File &f, const std::string &group, int64_t n_global, int64_t row0, int64_t n,
                      const double *rows, const int64_t *rec_count, const double *recs) const;
  // The rows [row0, row0 + n) of such a group, as rows of this run's state_width(): a file without held gas data
  // (a granular run's, starting a coupled one) gives zeros there (*had_held_gas false), a file with it read by a
  // granular run drops it. Refuses a group whose datasets are missing or of another shape, naming them.
  PetscErrorCode load(const h5::File &f, const std::string &group, int64_t row0, int64_t n,
                      std::vector<double> *rows, std::vector<int64_t> *rec_count, std::vector<double> *recs,
                      bool *had_held_gas) const;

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
  void first_half(bool with_kick); // kick_drift(), after kick() when with_kick: one pass
  int n_sub_ = 1;
  double gravity_[3] = {0, 0, 0};
  bool weight_by_gas_ = false; // set_weight_written_by_gas()
  bool walls_ = true, frozen_ = false;
  int64_t n_global_ = 0;
  long rebuilds_ = 0;
};

} // namespace fb::dem
