#pragma once
// The particle partition of a run: which block -> rank map the particles start with (partition_map: the gas
// DMDA's own ownership, or METIS) and when it is redone (partition_rebalance_threshold). Every
// partition_check_interval macro steps the imbalance, max/mean of the work per rank (owned particles, or the cost
// model of partition_weight), is measured with one allgather; above the threshold a METIS map of the current loads
// (metis_partition.hpp) replaces the map, the particles migrate with their contact history (DemSystem::remap) and
// the caller's after_remap runs (a coupled run rebuilds its gas-particle transfers there,
// GasParticleCoupling::rebuild_transfers; the balancer does not know the coupling). Only at a macro-step boundary,
// and one log line each time: step, imbalance before -> after, particles migrated, neighbour ranks.
//
// The DEM's sums do not depend on the decomposition (docs/dem.md), so a METIS-mapped or rebalanced granular run
// is bitwise the run on the DMDA map and on one rank; a coupled run agrees to the pressure solver's tolerance (the
// deposits reach a gas cell from other ranks in another order).
#include <functional>
#include <string>
#include <vector>

#include "fluidbed/dem/dem_system.hpp"
#include "fluidbed/parallel/metis_partition.hpp"
#include "fluidbed/parallel/partition_params.hpp"

namespace fb::h5 {
class File;
}

namespace fb::parallel {

class PartitionBalancer {
public:
  struct Event {
    long step = 0;            // macro step after which the map changed (0: at set-up)
    double before = 1, after = 1; // measured imbalance, max/mean work per rank
    double predicted = 1;     // METIS's map on the block loads
    long migrated = 0;        // particles that changed rank
    int max_neighbours = 0;   // largest neighbour-rank count after
    long edgecut = 0;
    double seconds = 0;
    bool applied = false;     // false: METIS would not have improved the balance, map kept
    double kept_at = 0;       // the imbalance a map was kept at, after this decision (0: none)
  };
  // What a checkpoint holds of the partition: load() reads it, io's converter of fluidbed-checkpoint-1 makes one
  // from the partition_history.bin of those runs.
  struct Saved {
    bool present = false;
    int n_ranks = 0;         // the run's rank count
    std::vector<int> owners; // the block -> rank map in force
    long map_step = -1;      // the step that map was made (-1: the DMDA map of set-up)
    double kept_at = 0;      // as Event::kept_at, now
    std::vector<Event> history; // every decision of the run up to the checkpoint (what was not kept: NaN)
    std::string source = "the checkpoint"; // where it was read, for the restart's line
  };

  // After the particles exist (new bed or restart). partition_map: metis makes the first METIS map at once.
  // after_remap: called (collectively) each time the particles moved to a new map, before the imbalance after it is
  // measured; empty in a granular scene. Collective. step: the macro step the run starts at (a restart's).
  // On a restart (load() or resume_from() before this) the map in force at the checkpoint, with the state of the
  // rebalancing decisions, comes back when the checkpoint was written on this rank count, so that a METIS-mapped
  // coupled run continues bit for bit (the deposits' summation order depends on the map); else a new METIS map is
  // made.
  PetscErrorCode setup(const PartitionParams &p, dem::DemSystem &dem, std::function<PetscErrorCode()> after_remap = {},
                       long step = 0);
  // At the end of a macro step: the check on its schedule, a rebalance when the imbalance passed the threshold.
  PetscErrorCode after_macro_step(long step);
  // A METIS map now (force: even if it does not improve the balance). Collective.
  PetscErrorCode rebalance(long step, bool force);
  // max/mean over ranks of the work this rank owns (collective).
  PetscErrorCode imbalance(double *value);

  bool metis_map() const { return metis_; }
  bool is_set_up() const { return dem_ != nullptr; }
  double threshold() const { return threshold_; }
  const std::vector<Event> &events() const { return events_; }
  long rebalances() const; // applied events after set-up

  // The checkpoint's group (docs/output.md): owner (int64[n_blocks], the map in force), attributes n_ranks,
  // map_step, kept_at, and history/ with one dataset per Event field over the decisions so far. Collective.
  PetscErrorCode save(const h5::File &f, const std::string &group) const;
  // Reads such a group, for setup() (the checkpoint is read before the balancer is set up). Collective.
  PetscErrorCode load(const h5::File &f, const std::string &group);
  void resume_from(Saved s) { saved_ = std::move(s); }
  // The decisions of the whole run (a restart's checkpoint's, then this run's events()).
  std::vector<Event> history() const;

private:
  PetscErrorCode particle_work(std::vector<double> *w, double *mine); // per store slot (owned) and the rank's sum
  PetscErrorCode restore(long step, bool *restored);
  Saved saved_;               // a restart's checkpoint (load(), resume_from())
  std::vector<Event> past_;   // the decisions before this run (the checkpoint's history)
  long map_step_ = -1;        // the step the map in force was made (-1: the DMDA map)
  dem::DemSystem *dem_ = nullptr;
  std::function<PetscErrorCode()> after_remap_;
  MPI_Comm comm_ = MPI_COMM_NULL;
  bool metis_ = false, cost_ = false;
  double threshold_ = 0;
  double kept_at_ = 0; // imbalance at which the last METIS map was not worth applying (0: none)
  bool kept_said_ = false; // a kept map was reported once (rebalance())
  long kept_unsaid_ = 0;   // kept maps since the last line
  long interval_ = 100;
  std::vector<Event> events_;
  std::vector<double> work_;
};

} // namespace fb::parallel
